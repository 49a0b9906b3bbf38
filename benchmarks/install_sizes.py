#!/usr/bin/env python3
"""The installed size of each dependency set of settings.ini, measured: one fresh venv under --root, torch installed as
`make setup` installs it, then the package with each set in turn (core, +notebooks, +export, +docs, +video, +dev), the
venv's size read after each step (`du`), and the distributions each step added (`pip list`). Each row is the size of a
fresh venv holding that set and the ones above it (pip keeps what is installed and adds what the set lacks). Writes
--out (markdown) and its .json beside it, then removes the venv (--keep keeps it).

    python3 benchmarks/install_sizes.py --out results/benchmarks/install_sizes.md      (make install-sizes)
"""
import argparse, json, platform, shutil, subprocess, sys, tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# (label, extra of setup.py or None for the core set, what the row is: the make target that installs it)
STEPS = [('core', None, 'the package alone: train, evaluate, predict, report from the command line'),
         ('+ notebooks', 'notebooks', '`make train` / `make study` / `make report` (stamp .installed-run)'),
         ('+ export', 'export', 'depthpose-export to ONNX'),
         ('+ docs', 'docs', '`make docs` (notebook tooling, nbconvert, MathJax)'),
         ('+ video', 'video', 'H.264 depth videos (PyAV)'),
         ('+ dev', 'dev', '`make setup` / `make test` / CI (JupyterLab, pytest)')]


def du_bytes(path: Path) -> int:
    "Helper: the disk usage of `path` as `du -sk` counts it (allocated blocks, hard links once), in bytes."
    return int(subprocess.run(['du', '-sk', str(path)], capture_output=True, text=True, check=True).stdout.split()[0]) * 1024


def dists(py: Path) -> dict:
    "Helper: {name: version} of the distributions installed in the venv of `py`."
    out = subprocess.run([str(py), '-m', 'pip', 'list', '--format', 'json'], capture_output=True, text=True, check=True).stdout
    return {d['name'].lower(): d['version'] for d in json.loads(out)}


def pip(py: Path, *args):
    "Helper: pip of the venv of `py`, quiet; raises with pip's last words when it fails."
    r = subprocess.run([str(py), '-m', 'pip', 'install', '-q', *args], capture_output=True, text=True)
    if r.returncode != 0: raise SystemExit(f"pip install {' '.join(args)} failed:\n{r.stderr[-3000:]}")


def measure(root: Path, torch_spec: str, repo: Path = ROOT) -> dict:
    "Helper: the measurements (one fresh venv under `root`, the steps of STEPS) as a dict."
    venv = root / 'venv'
    if venv.exists(): shutil.rmtree(venv)
    subprocess.run([sys.executable, '-m', 'venv', str(venv)], check=True)
    py = venv / 'bin' / 'python'
    rows, before = [], dists(py)
    bare = du_bytes(venv)
    rows.append(dict(set='bare venv', extra=None, note='python -m venv: pip (and setuptools where the Python has it)',
                     bytes=bare, added=sorted(before)))
    pip(py, torch_spec)
    now = dists(py); rows.append(dict(set='torch', extra=None, note=f'`pip install {torch_spec}`, as `make setup`',
                                      bytes=du_bytes(venv), added=sorted(set(now) - set(before)), torch=now.get('torch')))
    before = now
    for label, extra, note in STEPS:
        pip(py, f"{repo}[{extra}]" if extra else str(repo))
        now = dists(py)
        rows.append(dict(set=label, extra=extra, note=note, bytes=du_bytes(venv), added=sorted(set(now) - set(before))))
        before = now
    big = {}
    site = next((venv / 'lib').glob('python*/site-packages'))
    for p in site.iterdir():
        if p.is_dir() and not p.name.endswith(('.dist-info', '.egg-info')) and p.name != '__pycache__': big[p.name] = du_bytes(p)
    return dict(torch_spec=torch_spec, python=platform.python_version(), machine=platform.machine(), rows=rows,
                largest={k: v for k, v in sorted(big.items(), key=lambda kv: -kv[1])[:12]})


def mb(b: int) -> str: return f'{b / 2**20:,.0f}'


def to_markdown(res: dict, command: str, commit: str) -> str:
    "The measurements as the markdown page: one row per step, cumulative size and what the step added."
    lines = [f"Written by `{command}` at commit `{commit}` (Python {res['python']}, {res['machine']}; torch "
             f"{res['rows'][1].get('torch')} from `pip install {res['torch_spec']}`). One fresh venv, the sets installed in "
             "turn; `venv MB`: `du -sk` of the whole venv after the step (so each row is a fresh venv holding that set and "
             "those above it), `step MB`: what the step added.", '',
             '| set | for | venv MB | step MB | distributions the step added |', '| --- | --- | --- | --- | --- |']
    prev = 0
    for r in res['rows']:
        added = ', '.join(r['added']) if len(r['added']) <= 40 else ', '.join(r['added'][:40]) + f", ... ({len(r['added'])} in all)"
        lines.append(f"| {r['set']} | {r['note']} | {mb(r['bytes'])} | {mb(r['bytes'] - prev) if prev else ''} | "
                     f"{len(r['added'])}: {added} |")
        prev = r['bytes']
    lines += ['', 'Largest folders of site-packages in the last venv (MB): ' +
              ', '.join(f'`{k}` {mb(v)}' for k, v in res['largest'].items()) + '.', '']
    return '\n'.join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--out', type=Path, default=ROOT / 'results' / 'benchmarks' / 'install_sizes.md')   # ledger.BENCH_TABLES (standard library only here)
    p.add_argument('--root', type=Path, default=None, help='where the venv is made (default: a new temporary folder)')
    p.add_argument('--torch', default='torch==2.13.0', help="torch's requirement, as the Makefile's TORCH")
    p.add_argument('--keep', action='store_true', help='keep the venv')
    a = p.parse_args(argv)
    root = a.root or Path(tempfile.mkdtemp(prefix='depthpose_sizes_'))
    root.mkdir(parents=True, exist_ok=True)
    try: res = measure(root, a.torch)
    finally:
        if not a.keep: shutil.rmtree(root / 'venv', ignore_errors=True)
    commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], capture_output=True, text=True, cwd=ROOT).stdout.strip()
    dirty = subprocess.run(['git', 'diff', '--quiet', 'HEAD', '--', 'settings.ini', 'setup.py'], cwd=ROOT).returncode != 0
    command = 'python3 benchmarks/install_sizes.py' + (f' --torch {a.torch}' if a.torch != 'torch==2.13.0' else '')
    a.out.write_text(to_markdown(res, command, commit + (' with uncommitted settings.ini/setup.py' if dirty else '')))
    a.out.with_suffix('.json').write_text(json.dumps(res, indent=1) + '\n')
    print(f'wrote {a.out}')
    for r in res['rows']: print(f"{r['set']:>12}: {mb(r['bytes'])} MB")
    return 0


if __name__ == '__main__':
    sys.exit(main())
