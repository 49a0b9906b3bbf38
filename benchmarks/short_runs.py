"""Does a preset learn? Short training runs on the synthetic benchmark, each measured against the untrained networks.

    .venv/bin/python benchmarks/short_runs.py --steps 200 --runs baseline baseline_alt full full:source_depth_grad=False
    # take-off rate over seeds at the main job's budget (5 epochs x 110 steps), also evaluated after 200 steps:
    .venv/bin/python benchmarks/short_runs.py --runs baseline full --seeds 0 1 2 3 4 --epochs 5 --steps 110 --also-at 200 \
        --out runs/bench/takeoff.json

Each run is `training.train(dict(ablation=NAME, epochs=--epochs, steps_per_epoch=--steps, eval_frames=--eval-frames, ...))` in its
own folder under --out-dir (fresh: resume=False), at the default 320x96, batch 4, on the CPU or GPU `--device` picks. A run
is written `NAME` or `NAME:field=value,field=value` for TrainConfig overrides (values are read as Python literals).
Prints and writes (--out, JSON + a Markdown table next to it) AbsRel, delta<1.25 and the 5-frame snippet ATE of the test
sequences 09 and 10 (mean) before and after, the wall time and the median predicted depth of the test frames (a collapse
to the ends of the 0.1-100 m range shows there). One run at a time: parallel torch jobs on few cores slow each other down
far more than they share.

`--seeds K ...` runs every spec once per seed (`NAME:seed=K`). `--also-at N` also evaluates each run after its first N
steps (it stops there, evaluates the checkpoint, and resumes: the same run, not a shorter schedule). A run *takes off*
when its test AbsRel ends below `--takeoff` (default 0.75) times the untrained networks' AbsRel; the take-off table
(`.md` and JSON, `takeoff` key) gives, per spec, how many of its seeds did, at N steps and at the end; rows of one spec
at different budgets are counted apart.

`--stop-at N` stops each run after the first N steps of its --epochs x --steps schedule and evaluates that checkpoint
(the learning-rate schedule and the epoch order are those of the full schedule).

`--append` keeps the rows of an existing --out file that this call does not re-run (same `run` spec) and adds its own; the
file lists every command that wrote it (JSON `commands`: records of `command` and `commit`), and each row names its
command (`cmd`, 1-based).
"""
import argparse, time
from pathlib import Path
import torch

from depthpose_nb import training
from depthpose_nb.measure import parse_run, with_seed, this_command
from depthpose_nb.short_runs import evaluate_checkpoint, median_test_depth, previous_results, write_results


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--runs', nargs='+', default=['baseline', 'baseline_alt', 'full', 'full:source_depth_grad=False'])
    p.add_argument('--steps', type=int, default=200, help='steps per epoch'); p.add_argument('--eval-frames', type=int, default=60)
    p.add_argument('--epochs', type=int, default=1); p.add_argument('--seeds', type=int, nargs='*', default=[])
    p.add_argument('--also-at', type=int, default=0, help='also evaluate each run after this many steps')
    p.add_argument('--takeoff', type=float, default=0.75, help='take-off: AbsRel after < this x AbsRel untrained')
    p.add_argument('--threads', type=int, default=0, help='torch threads (0 = torch default)')
    p.add_argument('--device', default='auto'); p.add_argument('--data-path', default='data/synthetic')
    p.add_argument('--out-dir', default='runs/short'); p.add_argument('--out', default='runs/bench/short_runs.json')
    p.add_argument('--stop-at', type=int, default=0, help='stop each run after this many steps of its schedule and evaluate')
    p.add_argument('--append', action='store_true', help='keep the rows of an existing --out file that this call does not re-run')
    a = p.parse_args(argv)
    if a.stop_at and a.also_at: raise SystemExit('--stop-at and --also-at exclude each other')
    if a.threads: torch.set_num_threads(a.threads)
    keys = ('abs_rel', 'a1', 'ate5_mean')
    specs = [with_seed(s, k) for k in a.seeds for s in a.runs] if a.seeds else a.runs
    commands, rows = previous_results(Path(a.out), specs) if a.append else ([], [])
    commands.append(this_command()); cmd = len(commands)
    for spec in specs:
        name, over = parse_run(spec)
        folder = Path(a.out_dir) / spec.replace(':', '__').replace(',', '_').replace('=', '-')
        cfg = dict(ablation=name, epochs=a.epochs, steps_per_epoch=a.steps, eval_frames=a.eval_frames, device=a.device,
                   data_path=a.data_path, out_dir=str(folder), resume=False, ckpt_every_steps=0, progress=False, **over)
        t, mid = time.time(), None
        if a.also_at:
            training.train(cfg, max_steps=a.also_at)
            mid = dict(step=a.also_at, **{k: v for k, v in evaluate_checkpoint(cfg, folder, a.eval_frames).items() if k in keys})
            print(f"{spec:40s} after {a.also_at} steps: AbsRel {mid['abs_rel']:.3f}  ATE5 {mid['ate5_mean']:.3f} m", flush=True)
        if a.stop_at:                      # the first --stop-at steps of the --epochs x --steps schedule, then its checkpoint
            res = training.train(cfg, max_steps=a.stop_at)
            after = evaluate_checkpoint(cfg, folder, a.eval_frames)
        else:
            res = training.train({**cfg, 'resume': bool(a.also_at)})
            after = res['final']['mean']
        wall = time.time() - t
        before = res['history'][0]['test']['mean']
        row = dict(run=spec, seed=training.validate(cfg).seed, steps=a.stop_at or a.epochs * a.steps, wall_s=wall,
                   before={k: before[k] for k in keys}, after={k: after[k] for k in keys},
                   median_depth_m=median_test_depth(cfg, folder, a.eval_frames), folder=str(folder))
        if mid: row['mid'] = mid
        if a.append: row['cmd'] = cmd
        rows.append(row)
        out = write_results(a, rows, keys, commands)
        print(f"{spec:40s} AbsRel {before['abs_rel']:.3f} -> {after['abs_rel']:.3f}  a1 {before['a1']:.3f} -> {after['a1']:.3f}  "
              f"ATE5 {before['ate5_mean']:.3f} -> {after['ate5_mean']:.3f} m  median depth {row['median_depth_m']:.2f} m  "
              f"({wall:.0f} s)", flush=True)
    print(f"wrote {out} and {out.with_suffix('.md')}")


if __name__ == '__main__':
    main()
