#!/usr/bin/env python
"""Where a study cell's wall time goes, from the committed records: results/benchmarks/cell_time.{json,md}.

    .venv/bin/python benchmarks/cell_time.py --since 459a634

Reads every record under results/records/main/ that carries `timing` (`ledger.cell_timing`: the training steps, the
loading and loop around them, the per-epoch tests and checkpoints, the final whole test, the preparation) and writes,
per row, the median share of each part in the cell's own wall time and the overhead (all but the steps: median and
range); with `--since COMMIT`, separately for the records made before that commit and from it on
(`command_times.cell_parts`). Nothing is run: the cells were timed as the study made them.
"""
import argparse, json, shlex, sys
from pathlib import Path

from depthpose_nb.command_times import cell_parts, cell_parts_markdown
from depthpose_nb.ledger import BENCH_TABLES, RESULTS

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / BENCH_TABLES / 'cell_time.json'


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--since', default=None, help='a commit: split the records into those made before it and from it on')
    p.add_argument('--out', type=Path, default=OUT)
    a = p.parse_args(argv)
    parts = cell_parts(ROOT / RESULTS / 'records' / 'main', ROOT, a.since)
    command = ' '.join(['.venv/bin/python benchmarks/cell_time.py'] + (['--since', shlex.quote(a.since)] if a.since else []))
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(dict(command=command, parts=parts), indent=1) + '\n')
    md = cell_parts_markdown(parts, command)
    a.out.with_suffix('.md').write_text(md)
    print(md)
    return 0


if __name__ == '__main__':
    sys.exit(main())
