#!/usr/bin/env python
"""What the README's commands cost on this machine: wall time and disk, measured, into results/command_times.{json,md}.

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
import argparse, json, os, statistics, subprocess, sys, tempfile, time
from pathlib import Path

from depthpose_nb.files import format_bytes          # the package's one byte formatter (decimal units)

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / 'results' / 'command_times.json'
CREATED = ('.venv', 'data', 'runs', '_docs')
# not make targets: what `make train` does on its first use (render the benchmark: datasets.benchmark_settings' defaults)
COMMANDS = {'render': ['.venv/bin/python', 'data_scripts/make_synthetic.py', '--root', 'data/synthetic']}


def du(path: Path) -> int:
    "Bytes under `path` (files only, symlinks not followed), 0 if absent."
    if not path.exists(): return 0
    if path.is_file(): return path.stat().st_size
    return sum(p.lstat().st_size for p in path.rglob('*') if p.is_file() and not p.is_symlink())


def git(*args, cwd=ROOT) -> str:
    return subprocess.run(['git', *args], cwd=cwd, capture_output=True, text=True, check=True).stdout.strip()


def time_targets(targets: list, log=print, log_dir: Path | None = None) -> dict:
    "`make TARGET` for each target in one fresh clone of HEAD: {target: entry}; each command's output into `log_dir`."
    out, commit = {}, git('rev-parse', '--short', 'HEAD')
    with tempfile.TemporaryDirectory(prefix='command_times_') as d:
        clone = Path(d) / 'clone'
        subprocess.run(['git', 'clone', '-q', str(ROOT), str(clone)], check=True)
        for t in targets:
            before = {c: du(clone / c) for c in CREATED}
            load0, t0 = os.getloadavg()[0], time.perf_counter()
            log(f"{' '.join(COMMANDS.get(t, ['make', *t.split()]))} (in {clone}) ...")
            cmd = COMMANDS.get(t, ['make', *t.split()])
            r = subprocess.run(cmd, cwd=clone, capture_output=True, text=True)
            wall = time.perf_counter() - t0
            if log_dir: Path(log_dir).mkdir(parents=True, exist_ok=True); (Path(log_dir) / f"{t.replace(' ', '_')}.log").write_text(r.stdout + r.stderr)
            if r.returncode != 0: raise SystemExit(f'{" ".join(cmd)} failed ({r.returncode}):\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}')
            added = {c: du(clone / c) - before[c] for c in CREATED}
            out[t] = dict(command=' '.join(cmd), how='fresh clone, in order ' + ' -> '.join(targets), commit=commit,
                          wall_s=round(wall, 1), load_before=round(load0, 2), load_after=round(os.getloadavg()[0], 2),
                          cpus=os.cpu_count(), disk_bytes={k: v for k, v in added.items() if v > 0},
                          date=time.strftime('%Y-%m-%d'))
            log(f'  {wall:.0f} s')
    return out


def ledger_train(records_dir: Path, run_folder: Path | None) -> dict:
    "`make train` (= the primary arm's cell at one seed) from the committed records: wall time per row."
    rows = {}
    for f in sorted(records_dir.glob('*.json')):
        r = json.loads(f.read_text())
        if r.get('cell', {}).get('setting') == 'main' and r.get('wall_s'): rows.setdefault(r['cell']['row'], []).append(r['wall_s'])
    out = {}
    for row in ('full', 'baseline'):
        w = rows.get(row, [])
        if not w: continue
        out[f'train_{row}'] = dict(command='make train' + ('' if row == 'full' else f' ABLATION={row}'),
                                   how=f'{len(w)} records of the study ({records_dir.relative_to(ROOT)}), each one run of the main job',
                                   n=len(w), wall_s=round(statistics.median(w), 1), wall_min_s=round(min(w), 1),
                                   wall_max_s=round(max(w), 1), cpus=2, date=time.strftime('%Y-%m-%d'),
                                   disk_bytes={'runs': du(run_folder)} if run_folder else {})
    return out


def fmt_time(s: float) -> str:
    return f'{s:.0f} s' if s < 120 else f'{s / 60:.0f} min'


def to_markdown(entries: dict) -> str:
    lines = ['Written by `benchmarks/command_times.py` (its docstring gives the commands); one entry per command.', '',
             '| command | wall time | disk it adds | how measured | load (1 min) before / after | commit, date |', '|---|---|---|---|---|---|']
    for e in entries.values():
        wall = fmt_time(e['wall_s']) + (f" (median; {fmt_time(e['wall_min_s'])} to {fmt_time(e['wall_max_s'])})" if 'n' in e else '')
        disk = ', '.join(f'`{k}` {format_bytes(v)}' for k, v in e.get('disk_bytes', {}).items()) or '-'
        load = f"{e['load_before']} / {e['load_after']} on {e['cpus']} cores" if 'load_before' in e else '-'
        lines.append(f"| `{e['command']}` | {wall} | {disk} | {e['how']} | {load} | {e.get('commit', '-')}, {e['date']} |")
    return '\n'.join(lines) + '\n'


README_ORDER = ('setup-run', 'setup', 'render', 'train_full', 'train_baseline', 'test DOCS_OUT=_docs', 'test', 'report')
README_WHAT = {'setup-run': "install what `make train` needs (its first step)", 'setup': 'install the rest for `make test`',
               'test DOCS_OUT=_docs': 'the tests, and the offline site from their run (CI)'}
README_WHAT.update(render="the benchmark, rendered by the first `make train`", train_full='the main job, 550 steps',
                   train_baseline='its baseline, 550 steps', test='the tests', report="the study's report, from the ledger")


def readme_table(entries: dict) -> str:
    "The README's cost table: one row per measured command, in README_ORDER."
    lines = ['| command | what | time | disk |', '|---|---|---|---|']
    for k in README_ORDER:
        if k not in entries: continue
        e = entries[k]
        wall = fmt_time(e['wall_s']) + (f" (median of {e['n']} runs)" if 'n' in e else '')
        disk = ', '.join(f'{format_bytes(v)} in `{d}`' for d, v in e.get('disk_bytes', {}).items()) or '-'
        lines.append(f"| `{e['command']}` | {README_WHAT[k]} | {wall} | {disk} |")
    return '\n'.join(lines)


def update_readme(readme: Path, entries: dict) -> bool:
    "Replace the README's cost table (the block that starts with readme_table's header) by `readme_table(entries)`."
    text = readme.read_text()
    head = readme_table({}).splitlines()[0]
    i = text.index(head)
    j = text.find('\n\n', i)
    new = text[:i] + readme_table(entries) + text[j:]
    if new != text: readme.write_text(new)
    return new != text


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
    if a.ledger: entries.update(ledger_train(ROOT / 'results' / 'records' / 'main', a.run_folder))
    if a.targets: entries.update(time_targets(a.targets, log_dir=a.log_dir))
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(entries, indent=1) + '\n')
    a.out.with_suffix('.md').write_text(to_markdown(entries))
    print(to_markdown(entries))
    if a.readme and update_readme(ROOT / 'README.md', entries): print('README.md: cost table rewritten')
    return 0


if __name__ == '__main__':
    sys.exit(main())
