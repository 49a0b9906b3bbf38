"""Train-step time of every Table III preset relative to `baseline`, and the cost of the ICP search and of Eq. (13).

    .venv/bin/python benchmarks/step_time.py --height 192 --width 640 --batch-size 4 --steps 6 --out runs/bench/step_time.json

A preset may carry TrainConfig overrides, as in benchmarks/short_runs.py: `--presets baseline full full:source_depth_grad=False`
times what Eq. (6)'s gradient through the source depths costs. Each preset is a run of `training.train` (the run's own
loop) from fresh networks on sequence 00 of the synthetic benchmark (--data-path), with its own objective from the first
step (no warm-up). The presets take turns: in each of ceil(--steps / --round-steps) rounds, every preset resumes its run
for --warmup + --round-steps steps, in the order of the list in even rounds and reversed in odd ones (A B, B A, A B, ...),
so that a change of the machine's speed during the benchmark (these are shared machines) weighs on every preset alike
(--sequential: one round, each preset's steps in one call, one preset after the other). Presets with `compile=...` take
their turns after all eager calls, among themselves (no eager step runs after compiled code in the process); each
of their calls compiles afresh, so give them a --warmup that covers the compiling steps (4).
A call builds its networks afresh, so its first --warmup steps are slower and are not counted; the median time of the
counted `train_step` calls (logged per step, data loading excluded) is reported, in --out (JSON) and a Markdown table
beside it (.md) that names the command and commit, with its ratio to baseline's, and the ratio paired by round (each
round's median step over baseline's in that round: mean and 95 % interval over the rounds, which shows how much of a
ratio is the noise of the machine). The default benchmark is rendered if missing. Alternating
presets alternate depth and pose steps, whose times differ by ~2x: the median of such a two-peaked sample is not a typical
step, so their `median_s` is the mean of the median depth step and the median pose step (with even --warmup and
--round-steps each round counts one of each per pair; both medians are recorded too). Numbers depend on the machine: the
JSON records it.
"""
import argparse, json, platform
from pathlib import Path
import torch

from depthpose_nb.study import cpu_name
from depthpose_nb import training, icp, epipolar, geometry
from depthpose_nb.measure import (parse_run, this_command, command_markdown, timed, rounds_and_call_steps, interleaved_logs,
                                  rounds_of, measured, ratio_per_round, summarise, step_time_markdown)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--height', type=int, default=192); p.add_argument('--width', type=int, default=640)
    p.add_argument('--batch-size', type=int, default=4)
    p.add_argument('--steps', type=int, default=6, help='counted steps per preset')
    p.add_argument('--round-steps', type=int, default=2, help='counted steps per preset and round')
    p.add_argument('--warmup', type=int, default=2, help='steps per call that are not counted')
    p.add_argument('--sequential', action='store_true', help='one round: each preset runs all its steps, one preset after '
                   'the other')
    p.add_argument('--device', default='auto')
    p.add_argument('--precision', default='fp32', choices=training.PRECISIONS, help='TrainConfig.precision of every preset')
    p.add_argument('--presets', nargs='*', default=list(training.ABLATIONS))
    p.add_argument('--data-path', default='data/synthetic'); p.add_argument('--out', default='runs/bench/step_time.json')
    a = p.parse_args(argv)
    specs = {name: parse_run(name) for name in a.presets}       # a bad preset fails now, before any work
    if a.steps < 1 or a.round_steps < 1 or a.warmup < 0:
        p.error(f'--steps and --round-steps must be >= 1 and --warmup >= 0; got {a.steps}, {a.round_steps}, {a.warmup}')
    dev = training.resolve_device(a.device)
    cfg0 = training.validate(dict(ablation='baseline', height=a.height, width=a.width, batch_size=a.batch_size,
                                  data_path=a.data_path, train_sequences=('00',), progress=False, precision=a.precision,
                                  device=a.device))
    train_ds, _ = training.prepare_data(cfg0)
    batch = torch.utils.data.default_collate([train_ds[i] for i in range(a.batch_size)])
    batch = {k: v.to(dev) if torch.is_tensor(v) else v for k, v in batch.items()}
    sync = torch.cuda.synchronize if dev.type == 'cuda' else (lambda: None)
    res = dict(machine=dict(platform=platform.platform(), processor=cpu_name(), torch=torch.__version__,
                            threads=torch.get_num_threads(), device=str(dev)),
               settings=vars(a), presets={})
    # the run's own loop (training.train), each preset's objective from the first step; each step's train_step time is
    # in log.jsonl (`seconds`), data loading excluded
    rounds, per_call = rounds_and_call_steps(a.steps, a.round_steps, a.warmup, a.sequential)
    logs, cfgs, _ = interleaved_logs(cfg0, specs, rounds, per_call)
    res['compiled_presets'] = [n for n in a.presets if cfgs[n].compile != 'off']
    for name in a.presets:
        rec = res['presets'][name] = summarise(measured(logs[name], per_call, a.warmup), cfgs[name])
        rec['per_round_s'] = [summarise(recs, cfgs[name])['median_s'] for recs in rounds_of(logs[name], per_call, a.warmup)]
        print(f"{name:20s} {rec['median_s']:7.3f} s/step", flush=True)
    base = res['presets'].get('baseline')
    if base:
        for name, v in res['presets'].items():
            v['relative_to_baseline'] = v['median_s'] / base['median_s']
            if name not in res['compiled_presets']:       # the compiled ones' rounds come after baseline's: not paired
                v['ratio_per_round'] = ratio_per_round(v['per_round_s'], base['per_round_s'])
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
    out.with_suffix('.md').write_text(step_time_markdown(res, command_markdown(this_command('benchmarks/step_time.py'))))
    print(f"wrote {out} and {out.with_suffix('.md')}")


if __name__ == '__main__':
    main()
