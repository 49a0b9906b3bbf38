#!/usr/bin/env python
"""What the README's commands cost on this machine: wall time and disk, measured, into results/benchmarks/command_times.{json,md}.

    .venv/bin/python benchmarks/command_times.py --targets setup-run setup render "test DOCS_OUT=_docs" report
    .venv/bin/python benchmarks/command_times.py --ledger --readme                # make train, from the study's records

`--targets`: each `make TARGET` (`render`: the benchmark's rendering, which the first `make train` does) runs, in the
order given, in one fresh `git clone` of the repository's HEAD (a temporary folder), so `setup` installs from nothing
as a new user's first command does; its wall time, the 1-minute load average before and after (a load above the core
count means something else ran: the time is then not a quiet figure, and the table says so), and the disk the command
added (`.venv`, `data`, `runs`, `_docs`) are recorded.
`--ledger`: `make train` is the main job, which every run of the study's primary arm repeats at one seed (the same
settings: `results/plan.json`); its wall time is read from the committed records (`results/records/main/`), median and
range per row, and its disk from one finished run folder (`--run-folder`). Entries are merged into the JSON by name;
the markdown is rendered from the whole JSON. tests/test_readme.py checks the README's cost table against the JSON.
"""
import argparse, json, sys
from pathlib import Path

from depthpose_nb.command_times import time_targets, ledger_train, to_markdown, update_readme
from depthpose_nb.ledger import BENCH_TABLES, RESULTS

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / BENCH_TABLES / 'command_times.json'


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--targets', nargs='*', default=[], help='make targets to time, in order, in one fresh clone')
    p.add_argument('--ledger', action='store_true', help="make train's cost from the study's committed records")
    p.add_argument('--run-folder', type=Path, default=None, help='a finished main-job run folder, for its disk size')
    p.add_argument('--out', type=Path, default=OUT)
    p.add_argument('--log-dir', type=Path, default=None, help="keep each timed command's output there")
    p.add_argument('--readme', action='store_true', help="also rewrite README.md's cost table from the JSON")
    a = p.parse_args(argv)
    entries = json.loads(a.out.read_text()) if a.out.exists() else {}
    if a.ledger: entries.update(ledger_train(ROOT / RESULTS / 'records' / 'main', a.run_folder, ROOT))
    if a.targets: entries.update(time_targets(a.targets, ROOT, log_dir=a.log_dir))
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(entries, indent=1) + '\n')
    a.out.with_suffix('.md').write_text(to_markdown(entries))
    print(to_markdown(entries))
    if a.readme and update_readme(ROOT / 'README.md', entries): print('README.md: cost table rewritten')
    return 0


if __name__ == '__main__':
    sys.exit(main())
