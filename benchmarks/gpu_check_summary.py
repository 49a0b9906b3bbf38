#!/usr/bin/env python
"""The summary of `benchmarks/gpu_check.sh`: OUT_DIR/gpu_check.json and gpu_check.md from what its parts left in OUT_DIR.

    python benchmarks/gpu_check_summary.py OUT_DIR --command "bash benchmarks/gpu_check.sh OUT_DIR"   # the script's last step

Each part NAME left NAME.status.json ({"rc", "seconds"}; rc -1: skipped, DEADLINE_S reached), NAME.log, and, for the
step-time parts, step_time.py's NAME.json; the smoke runs left their run folders (smoke_run/, ddp_smoke_run/). The JSON holds
per part: ok, rc, seconds, the log's tail, and its numbers (median seconds per step, full / baseline, the same ratio paired
by round, compiled / eager, the smoke run's final test metrics and process record). The Markdown names the command, the
commit and the GPU (gpu.txt: nvidia-smi's name, memory, driver), then one row per part, in the order they ran.
Standard library only.
"""
import argparse, json, subprocess
from pathlib import Path

SMOKE_RUNS = {'smoke_train': 'smoke_run', 'ddp_smoke_train': 'ddp_smoke_run'}


def part_record(out: Path, name: str) -> dict:
    "The record of part `name` from its files in `out`."
    s = json.loads((out / f'{name}.status.json').read_text())
    log = out / f'{name}.log'
    rec = dict(ok=s['rc'] == 0, rc=s['rc'], seconds=s['seconds'],
               log_tail=log.read_text(errors='replace')[-1500:] if log.exists() else '')
    num = out / f'{name}.json'
    if num.exists():
        t = json.loads(num.read_text()); p = t.get('presets', {})
        rec['machine'] = t.get('machine')
        rec['median_s'] = {k: v['median_s'] for k, v in p.items()}
        if 'baseline' in p and 'full' in p:                 # step_time.py's own ratios of full to baseline
            rec['full_over_baseline'] = p['full']['relative_to_baseline']
            rec['full_over_baseline_per_round'] = p['full'].get('ratio_per_round')
        compiled = {k: p[f'{k}:compile=inductor']['median_s'] / v['median_s'] for k, v in p.items()
                    if f'{k}:compile=inductor' in p}
        if compiled: rec['compiled_over_eager'] = compiled
    run = out / SMOKE_RUNS[name] if name in SMOKE_RUNS else None
    if run is not None and (run / 'metrics.json').exists():
        rec['final_mean'] = json.loads((run / 'metrics.json').read_text())['final']['mean']
    if run is not None and (run / 'config.json').exists():
        rec['processes'] = json.loads((run / 'config.json').read_text()).get('processes')
    return rec


def result_text(name: str, rec: dict) -> str:
    "The 'result' cell of part `name`'s row."
    if rec['rc'] == -1: return 'skipped: DEADLINE_S reached'
    bits = []
    if rec.get('median_s'): bits.append(', '.join(f'`{k}` {v:.4f} s/step' for k, v in rec['median_s'].items()))
    if 'full_over_baseline' in rec:
        r = rec.get('full_over_baseline_per_round') or {}
        paired = (f" (paired by round {r['mean']:.3f} ± {r['half']:.3f}, {r['n']} rounds)"
                  if r.get('mean') is not None and r.get('half') is not None else '')
        bits.append(f"full / baseline **{rec['full_over_baseline']:.3f}**{paired}")
    if rec.get('compiled_over_eager'):
        bits.append('compiled / eager: ' + ', '.join(f'`{k}` {v:.3f}' for k, v in rec['compiled_over_eager'].items()))
    if rec.get('final_mean'):
        m = rec['final_mean']
        bits.append(f"final AbsRel {m['abs_rel']:.3f}, δ<1.25 {m['a1']:.3f}, ATE-5 {m['ate5_mean']:.4f}")
    if rec.get('processes'): bits.append(f"{rec['processes'].get('world_size')} process(es)")
    if not rec['ok']: bits.append(f"**failed** (rc {rec['rc']}{', the part timed out' if rec['rc'] == 124 else ''}): `{name}.log`")
    return '; '.join(bits) or '-'


def git_commit() -> str:
    "The short commit of this checkout, '' outside one (a copy of the tree without .git)."
    try: return subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], capture_output=True, text=True,
                               cwd=Path(__file__).parent).stdout.strip()
    except OSError: return ''


def summarise(out: Path, command: str, commit: str | None = None) -> dict:
    "Write out/gpu_check.json and out/gpu_check.md; return the JSON's record."
    gpu = (out / 'gpu.txt').read_text().strip() if (out / 'gpu.txt').exists() else ''
    commit = git_commit() if commit is None else commit
    parts = {st.name[:-len('.status.json')]: part_record(out, st.name[:-len('.status.json')])
             for st in sorted(out.glob('*.status.json'), key=lambda f: (f.stat().st_mtime_ns, f.name))}   # as run
    res = dict(command=command, commit=commit, gpu=gpu, parts=parts)
    (out / 'gpu_check.json').write_text(json.dumps(res, indent=1))
    torch = next((r['machine'].get('torch') for r in parts.values() if r.get('machine')), None)
    head = (f"Written by `{command}`" + (f" at commit `{commit}`" if commit else '') + f" (GPU: {gpu or 'none found'}"
            + (f"; torch {torch}" if torch else '') + "). Seconds per train_step are step_time.py's medians (its "
            "NAME.md beside the JSON has the whole table); a part's log is OUT_DIR/NAME.log.")
    rows = [f"| `{n}` | {'yes' if r['ok'] else 'no'} | {r['seconds']} | {result_text(n, r)} |" for n, r in parts.items()]
    (out / 'gpu_check.md').write_text('\n'.join([head, '', '| part | ok | s | result |', '|---|---|---|---|', *rows, '']))
    return res


if __name__ == '__main__':
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('out', type=Path, help="gpu_check.sh's OUT_DIR")
    ap.add_argument('--command', default='bash benchmarks/gpu_check.sh', help='the command that ran the check')
    ap.add_argument('--commit', default=None, help="the commit it ran (default: this checkout's HEAD)")
    a = ap.parse_args()
    summarise(a.out, a.command, a.commit)
    print((a.out / 'gpu_check.md').read_text())
    print(f"wrote {a.out / 'gpu_check.json'} and {a.out / 'gpu_check.md'}")
