#!/usr/bin/env python
"""Does this machine repeat what the ledger's records measured elsewhere? results/benchmarks/machine_repro.{json,md}.

    .venv/bin/python benchmarks/machine_repro.py --seed 7 --rows baseline l3d --out results/benchmarks/machine_repro.json

Against the committed main records of --seed (results/records/main):
1. the benchmark as a run renders it here (--data, rendered if missing) against one rendered here by a subprocess with
   numpy's AVX-512 code paths turned off (NPY_DISABLE_CPU_FEATURES: its AVX-512 dispatch targets found on this CPU;
   none: one benchmark only): the files that differ, the image pixels that differ and by how many grey levels, the
   largest difference of the pose files;
2. the test of the seed's untrained networks (the main setting's, as a cell builds them) on each benchmark, and which
   records' step-0 values it gives to the last digit;
3. for each of --rows, the cell's first epoch (the main setting's first 110 steps) trained here on the benchmark whose
   untrained test gives that record's step 0, its test against the record's curve at that step.
The CPU (`study.cpu_name`) is written beside every number. Nothing is committed but the two result files.
"""
import argparse, json, os, shutil, subprocess, sys, tempfile
from dataclasses import replace
from pathlib import Path

import cv2, numpy as np, torch

from depthpose_nb import ledger, study_arms, training
from depthpose_nb.distributed import ProcessInfo
from depthpose_nb.measure import this_command, command_markdown
from depthpose_nb.study import cpu_name

ROOT = Path(__file__).resolve().parents[1]
RENDER = ("import sys, dataclasses; from depthpose_nb import ledger, training; "      # the benchmark as a run prepares it
          "cfg = ledger.cell_config(ledger.read_plan(sys.argv[2]), dict(setting='main', row='baseline', seed=0), sys.argv[1]); "
          "training.prepare_data(dataclasses.replace(cfg, data_path=sys.argv[1], progress=False))")


def avx512_features() -> list:
    "numpy's dispatch targets of AVX-512 (and the x86-64-v4 level) that it found on this CPU: what it runs here, not elsewhere."
    from numpy._core._multiarray_umath import __cpu_features__ as found, __cpu_dispatch__ as targets
    return sorted(k for k in targets if found.get(k) and ('AVX512' in k or k == 'X86_V4'))


def render(root: Path, plan: Path, env: dict | None = None):
    "The main setting's benchmark rendered into `root` by a fresh process (with `env` on top of this one's)."
    subprocess.run([sys.executable, '-c', RENDER, str(root), str(plan)], check=True, env={**os.environ, **(env or {})})


def compare_files(a: Path, b: Path) -> dict:
    "Files of benchmark `a` that differ in `b`; of the images, pixels and grey levels; of the pose files, the largest gap."
    diff = [f for f in sorted(a.rglob('*')) if f.is_file() and f.read_bytes() != (b / f.relative_to(a)).read_bytes()]
    imgs = [(cv2.imread(str(f), cv2.IMREAD_UNCHANGED).astype(int), cv2.imread(str(b / f.relative_to(a)), cv2.IMREAD_UNCHANGED).astype(int))
            for f in diff if f.suffix == '.png']
    poses = [np.abs(np.loadtxt(f) - np.loadtxt(b / f.relative_to(a))).max() for f in diff if f.parent.name == 'poses']
    return dict(files=sum(f.is_file() for f in a.rglob('*')), differ=len(diff),
                images_differ=len(imgs), pixels_differ=sum(int((x != y).sum()) for x, y in imgs),
                max_grey_levels=max((int(np.abs(x - y).max()) for x, y in imgs), default=0),
                pose_files_differ=len(poses), max_pose_diff=max(poses, default=0.))


def untrained_test(cfg) -> dict:
    "The test of the cell's untrained networks (seeded as `training.train` builds them) on `cfg.data_path`."
    run = training._new_run(cfg, torch.device('cpu'), Path(cfg.out_dir), ProcessInfo())
    return ledger.pick(training.evaluate(run.depth_net, run.pose_net, run.tests, cfg, torch.device('cpu'), cfg.eval_frames)['mean'])


def gap(test: dict, rec: dict, step: int) -> float:
    "The largest difference (`study_arms.curve_differences`) between a test's curve metrics and `rec`'s point at `step`."
    return max((d for *_, d in study_arms.curve_differences(dict(curve=[dict(test, step=step)]), rec, [step])), default=0.)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--seed', type=int, default=7); p.add_argument('--rows', nargs='+', default=['baseline', 'l3d'])
    p.add_argument('--data', type=Path, default=ROOT / 'data' / 'synthetic'); p.add_argument('--plan', type=Path, default=ROOT / ledger.RESULTS / 'plan.json')
    p.add_argument('--out', type=Path, default=ROOT / ledger.BENCH_TABLES / 'machine_repro.json')
    a = p.parse_args(argv)
    plan, work = ledger.read_plan(a.plan), Path(tempfile.mkdtemp(prefix='machine_repro_'))
    cell = lambda row: ledger.cell_config(plan, dict(setting='main', row=row, seed=a.seed), str(work / row))
    records = {r['cell']['row']: r for r in ledger.read_ledger(ROOT / ledger.RESULTS)
               if r['cell']['setting'] == 'main' and r['cell']['seed'] == a.seed and not r.get('imported')}
    if not (a.data / 'manifest.json').is_file(): render(a.data, a.plan)
    off = avx512_features()
    benches = {'as rendered here': a.data}
    if off:
        benches['numpy AVX-512 off'] = work / 'synthetic_avx512_off'
        render(benches['numpy AVX-512 off'], a.plan, dict(NPY_DISABLE_CPU_FEATURES=','.join(off)))
    out = dict(command=this_command('benchmarks/machine_repro.py'), cpu=cpu_name(), torch=torch.__version__, numpy=np.__version__, seed=a.seed, avx512_off=off,
               files=compare_files(a.data, benches['numpy AVX-512 off']) if off else None, untrained={}, first_epoch=[])
    for name, root in benches.items():
        got = untrained_test(replace(cell('baseline'), data_path=str(root)))
        out['untrained'][name] = dict(test=got, records_matched=sorted(r for r, rec in records.items() if gap(got, rec, 0) == 0),
                                      largest_gap=max(gap(got, rec, 0) for rec in records.values()))
    for row in a.rows:
        rec = records[row]
        root = next((benches[n] for n, u in out['untrained'].items() if row in u['records_matched']), a.data)
        res = training.train(replace(cell(row), data_path=str(root), epochs=1, ckpt_every_steps=0, progress=False, resume=False))
        got, step = ledger.pick(res['history'][-1]['test']['mean']), res['history'][-1]['step']
        want = next(c for c in rec['curve'] if c['step'] == step)
        out['first_epoch'].append(dict(row=row, record_cpu=rec.get('cpu'), record_commit=rec['commit'], step=step,
                                       benchmark=next(n for n, r in benches.items() if r == root), largest_gap=gap(got, rec, step),
                                       abs_rel=got['abs_rel'], record_abs_rel=want['abs_rel']))
    shutil.rmtree(work, ignore_errors=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(out, indent=1) + '\n')
    a.out.with_suffix('.md').write_text(markdown(out))
    print(markdown(out))
    return 0


def markdown(o: dict) -> str:
    f = o['files']
    lines = [f"Written by {command_markdown(o['command'])} on {o['cpu']} (torch {o['torch']}, numpy {o['numpy']}), against the committed main "
             f"records of seed {o['seed']}.", '']
    lines.append(f"Benchmark as rendered here against one rendered with numpy's {', '.join(o['avx512_off'])} turned off: "
                 f"{f['differ']} of {f['files']} files differ: {f['images_differ']} images ({f['pixels_differ']} pixel values, at most "
                 f"{f['max_grey_levels']} grey level(s)), {f['pose_files_differ']} pose files (at most {f['max_pose_diff']:.1e})."
                 if f else "numpy takes no AVX-512 code paths on this CPU: one benchmark.")
    lines += ['', '| benchmark | untrained test: AbsRel | ATE5 (m) | records whose step 0 it gives to the last digit | largest gap to the seed\'s records |',
              '|---|---|---|---|---|']
    lines += [f"| {n} | {u['test']['abs_rel']:.10f} | {u['test']['ate5_mean']:.10f} | {', '.join(u['records_matched']) or '-'} | "
              f"{u['largest_gap']:.2g} |" for n, u in o['untrained'].items()]
    lines += ['', '| first epoch of | its record: CPU, commit | trained here on | step | AbsRel here | in the record | largest gap |',
              '|---|---|---|---|---|---|---|']
    lines += [f"| {e['row']} | {e['record_cpu'] or 'not recorded'}, {e['record_commit']} | {e['benchmark']} | {e['step']} | "
              f"{e['abs_rel']:.5f} | {e['record_abs_rel']:.5f} | {e['largest_gap']:.2g} |" for e in o['first_epoch']]
    return '\n'.join(lines) + '\n'


if __name__ == '__main__':
    sys.exit(main())
