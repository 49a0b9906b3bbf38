"""Train-step time of every Table III preset relative to `baseline`, and the cost of the ICP search and of Eq. (13).

    .venv/bin/python benchmarks/step_time.py --height 192 --width 640 --batch-size 4 --steps 6 --out runs/bench/step_time.json

A preset may carry TrainConfig overrides, as in benchmarks/short_runs.py: `--presets baseline full full:source_depth_grad=False`
times what Eq. (6)'s gradient through the source depths costs. Each preset runs `training.train` (the run's own loop) from
fresh networks on sequence 00 of the synthetic benchmark (--data-path), with its own objective from the first step (no
warm-up), for --warmup + --steps steps; the median time of the last --steps `train_step` calls (logged per step,
data loading excluded) is reported, in --out (JSON) and a Markdown table beside it (.md) that names the command and commit. The default benchmark is rendered if missing. Alternating
presets alternate depth and pose steps, whose times differ by ~2x: the median of such a two-peaked sample is not a typical
step, so their `median_s` is the mean of the median depth step and the median pose step (the kinds alternate 1:1; both
medians are recorded too). Numbers depend on the machine: the JSON records it.
"""
import argparse, json, os, platform, statistics, sys, tempfile, time
from pathlib import Path
import torch

from depthpose_nb import training, networks, icp, epipolar, geometry, photometric

sys.path.insert(0, str(Path(__file__).resolve().parent))
from short_runs import parse_run, command_and_commit     # 'NAME' or 'NAME:field=value,...'; the command line


def timed(fn, n):
    ts = []
    for _ in range(n):
        t = time.perf_counter(); fn(); ts.append(time.perf_counter() - t)
    return statistics.median(ts), ts


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--height', type=int, default=192); p.add_argument('--width', type=int, default=640)
    p.add_argument('--batch-size', type=int, default=4); p.add_argument('--steps', type=int, default=6)
    p.add_argument('--warmup', type=int, default=2); p.add_argument('--device', default='auto')
    p.add_argument('--precision', default='fp32', choices=training.PRECISIONS, help='TrainConfig.precision of every preset')
    p.add_argument('--presets', nargs='*', default=list(training.ABLATIONS))
    p.add_argument('--data-path', default='data/synthetic'); p.add_argument('--out', default='runs/bench/step_time.json')
    a = p.parse_args(argv)
    specs = {name: parse_run(name) for name in a.presets}       # a bad preset fails now, before any work
    dev = training.resolve_device(a.device)
    cfg0 = training.validate(dict(ablation='baseline', height=a.height, width=a.width, batch_size=a.batch_size,
                                  data_path=a.data_path, train_sequences=('00',), progress=False, precision=a.precision,
                                  device=a.device))
    train_ds, _ = training.prepare_data(cfg0)
    batch = torch.utils.data.default_collate([train_ds[i] for i in range(a.batch_size)])
    batch = {k: v.to(dev) if torch.is_tensor(v) else v for k, v in batch.items()}
    sync = torch.cuda.synchronize if dev.type == 'cuda' else (lambda: None)
    res = dict(machine=dict(platform=platform.platform(), processor=platform.processor(), torch=torch.__version__,
                            threads=torch.get_num_threads(), device=str(dev)),
               settings=vars(a), presets={})
    n = a.warmup + a.steps
    for name in a.presets:
        preset, over = specs[name]
        # the run's own loop (training.train), one epoch of n steps from fresh networks, the preset's objective from the
        # first step; each step's train_step time is in log.jsonl (`seconds`), data loading excluded
        with tempfile.TemporaryDirectory(prefix='step_time_') as d:
            cfg = training.validate({**training.asdict(cfg0), 'ablation': preset, 'out_dir': d, 'resume': False,
                                     'epochs': 2, 'steps_per_epoch': n, 'log_every': 1, 'eval_untrained': False,
                                     'ckpt_every_steps': 0, 'warmup_steps': 0, 'automask_warmup_steps': 0, **over})
            training.train(cfg, max_steps=n)
            log = [json.loads(l) for l in (Path(d) / 'log.jsonl').read_text().splitlines()][a.warmup:]
        ts, kinds = [r['seconds'] for r in log], [r['trained'] for r in log]
        rec = dict(median_s=statistics.median(ts), times_s=ts)
        if training.policy_of(cfg) == 'alternate':
            by = {k: statistics.median([t for t, kk in zip(ts, kinds) if kk == k]) for k in ('depth', 'pose') if k in kinds}
            rec.update({f'median_{k}_step_s': v for k, v in by.items()}, median_s=statistics.mean(by.values()))
        res['presets'][name] = rec
        print(f"{name:20s} {rec['median_s']:7.3f} s/step", flush=True)
    base = res['presets'].get('baseline', {}).get('median_s')
    if base:
        for v in res['presets'].values(): v['relative_to_baseline'] = v['median_s'] / base
    # The two costly parts in isolation, on the batch's GT-free network depth (random init is fine for timing).
    B, S, H, W = a.batch_size, 2, a.height, a.width
    with torch.no_grad():
        depth = torch.rand(B * S, 1, H, W, device=dev) * 30 + 2
        K = batch['K'][:1].expand(B * S, 3, 3).contiguous(); iK = batch['inv_K'][:1].expand(B * S, 3, 3).contiguous()
        T = geometry.pose_vec_to_mat(torch.tensor([[0., 0.01, 0., 0., 0., 1.]], device=dev).expand(B * S, 6))
        c = training.TrainConfig()
        med, _ = timed(lambda: (icp.icp_correspondences(depth, depth, T, K, iK, iters=c.icp_iters, radius=c.icp_radius,
                                                              subsample=c.icp_subsample), sync()), 3)
        res['icp_per_step_s'] = med
        grid = geometry.pixel_grid(H, W, device=dev).expand(B * S, 2, H, W)
        pix, z = geometry.reproject(depth, T, K, iK)
        ok = geometry.in_image_mask(pix, H, W)
        E = epipolar.epipolar_matrix(grid, pix, ok, num_samples=c.lowrank_samples)
        res['eq13_per_step_s'], _ = timed(lambda: (epipolar.subspace_loss(E, lam=c.sub_lambda), sync()), 20)
        E1 = E[:1].double()
        res['eq13_direct_NxN_one_pair_s'], _ = timed(lambda: epipolar.subspace_loss_direct(E1, lam=c.sub_lambda), 3)
        res['eq13_9x9_one_pair_s'], _ = timed(lambda: epipolar.subspace_loss(E1, lam=c.sub_lambda), 20)
    print(json.dumps({k: v for k, v in res.items() if k != 'presets'}, indent=1, default=str))
    out = Path(a.out); out.parent.mkdir(parents=True, exist_ok=True); out.write_text(json.dumps(res, indent=1, default=str))
    out.with_suffix('.md').write_text(markdown(res, this_command()))
    print(f"wrote {out} and {out.with_suffix('.md')}")


def this_command() -> str:
    "The command line and the commit of the code it ran."
    cmd, rev = command_and_commit('benchmarks/step_time.py')
    return f"`{cmd}`" + (f" at commit `{rev}`" if rev else '')


def markdown(res: dict, command: str) -> str:
    "The table of a result: each preset's median step time (s) and its ratio to baseline, with the machine and the command."
    m = res['machine']
    lines = [f"Written by {command} ({m['device']}, torch {m['torch']}, {m['threads']} threads, {m['processor'] or m['platform']}). "
             "Median seconds per train_step; an alternating preset: the mean of its median depth and pose step.", '',
             '| preset | s/step | depth step | pose step | x baseline |', '|---|---|---|---|---|']
    f = lambda v: f'{v:.3f}' if isinstance(v, (int, float)) else '-'
    for name, r in res['presets'].items():
        lines.append(f"| `{name}` | {f(r['median_s'])} | {f(r.get('median_depth_step_s'))} | {f(r.get('median_pose_step_s'))} | "
                     f"{f(r.get('relative_to_baseline'))} |")
    lines += ['', f"ICP per step {f(res.get('icp_per_step_s'))} s; Eq. (13) per step {f(res.get('eq13_per_step_s'))} s."]
    return '\n'.join(lines) + '\n'


if __name__ == '__main__':
    main()
