"""Our training step beside monodepth2's own, in one process on the same torch, the two taking turns in rounds.

    git clone https://github.com/nianticlabs/monodepth2 /tmp/monodepth2      # measured at b676244e5a1ca55564eb5d16ab521a48f823af31
    .venv/bin/pip download torchvision==0.28.0 --no-deps -d /tmp/tv && .venv/bin/pip install --no-deps --target /tmp/tvlib /tmp/tv/torchvision-*.whl
    .venv/bin/python benchmarks/monodepth2_step.py --monodepth2 /tmp/monodepth2 --torchvision /tmp/tvlib --out results/benchmarks/monodepth2_step.json

monodepth2's step is its `Trainer.process_batch` (its ResNet-18 depth encoder and decoder, its separate ResNet-18 pose
encoder and decoder on frame pairs, its warping, SSIM, auto-mask, minimum reprojection and smoothness at four scales),
then `zero_grad`, `backward` and `Adam.step`: the body of its `run_epoch`, timed per step. Its Trainer is built without its
`__init__` (which reads the KITTI split lists and opens TensorBoard writers); every attribute that `process_batch` reads is
set as `__init__` sets it, from monodepth2's own option parser and classes. Its inputs are the first batch of our synthetic
benchmark (sequence 00), as its KITTI loader would give them: `("color", i, s)` / `("color_aug", i, s)` at the four
scales and the 4x4 `("K", s)`, `("inv_K", s)`.

Our presets run as in benchmarks/step_time.py: each a run of `training.train` on the same sequence, resumed for
--warmup + --round-steps steps per round, its per-step `train_step` time from log.jsonl. In each round monodepth2 and the
presets take turns (A B C, C B A, ...), so a change of the machine's speed weighs on all alike; each call's first --warmup
steps are not counted. x monodepth2: the ratio of the medians, and per round the mean ± 95 % half-width of each round's
ratio.

torchvision: monodepth2's encoders are torchvision's ResNets. PyPI's torchvision wheels for Linux are CUDA builds whose
compiled operators do not load beside a CPU torch; only torchvision's Python model code is used here, so the two
detection operators its import registers fake kernels for (`nms`, `qnms`) are declared first (`--torchvision` is put
first on sys.path). Its TensorBoard import (tensorboardX, which `process_batch` never uses) is stubbed when missing.
"""
import argparse, json, platform, sys, tempfile
from pathlib import Path
import numpy as np
import torch

from depthpose_nb.study import cpu_name
from depthpose_nb import training
from depthpose_nb.measure import (parse_run, this_command, command_markdown, rounds_and_call_steps, round_order, rounds_of,
                                  summarise, ratio_per_round, timing_configs, MONODEPTH2, import_monodepth2,
                                  monodepth2_trainer, monodepth2_inputs, monodepth2_steps, monodepth2_markdown)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--monodepth2', required=True, type=Path, help='a checkout of nianticlabs/monodepth2')
    p.add_argument('--torchvision', help='a folder holding torchvision (pip install --no-deps --target FOLDER)')
    p.add_argument('--height', type=int, default=192); p.add_argument('--width', type=int, default=640)
    p.add_argument('--batch-size', type=int, default=4)
    p.add_argument('--steps', type=int, default=6, help='counted steps per entry')
    p.add_argument('--round-steps', type=int, default=2); p.add_argument('--warmup', type=int, default=2)
    p.add_argument('--presets', nargs='*', default=['baseline', 'baseline:pose_net=resnet', 'full'])
    p.add_argument('--data-path', default='data/synthetic'); p.add_argument('--out', default='runs/bench/monodepth2_step.json')
    p.add_argument('--monodepth2-commit', help="the checkout's commit, when it is not a git folder (default: git rev-parse HEAD there)")
    a = p.parse_args(argv)
    specs = {name: parse_run(name) for name in a.presets}
    if not a.monodepth2_commit:
        import subprocess
        a.monodepth2_commit = subprocess.run(['git', '-C', str(a.monodepth2), 'rev-parse', 'HEAD'], capture_output=True,
                                             text=True).stdout.strip() or 'unknown'
    trainer, options = import_monodepth2(a.monodepth2.resolve(), a.torchvision)
    dev = torch.device('cpu')
    cfg0 = training.validate(dict(ablation='baseline', height=a.height, width=a.width, batch_size=a.batch_size,
                                  data_path=a.data_path, train_sequences=('00',), progress=False, device='cpu'))
    train_ds, _ = training.prepare_data(cfg0)
    batch = torch.utils.data.default_collate([train_ds[i] for i in range(a.batch_size)])
    torch.manual_seed(0)
    m2, m2_inputs = monodepth2_trainer(trainer, options, a.height, a.width, a.batch_size, dev), monodepth2_inputs(batch)
    rounds, per_call = rounds_and_call_steps(a.steps, a.round_steps, a.warmup)
    names = [MONODEPTH2, *specs]
    logs = {MONODEPTH2: []}
    with tempfile.TemporaryDirectory(prefix='m2_step_') as root:
        cfgs = timing_configs(cfg0, specs, root, rounds * per_call)
        for r, order in enumerate(round_order(names, rounds)):
            for name in order:
                print(f"round {r + 1}/{rounds}: {name}", flush=True)
                if name == MONODEPTH2: logs[name] += monodepth2_steps(m2, m2_inputs, per_call)
                else: training.train(cfgs[name], max_steps=per_call)
        for name, c in cfgs.items():
            logs[name] = [json.loads(l) for l in (Path(c.out_dir) / 'log.jsonl').read_text().splitlines()]
    losses = [r['loss'] for r in logs[MONODEPTH2]]
    if not all(np.isfinite(losses)): sys.exit(f"monodepth2's loss is not finite: {losses}")
    res = dict(machine=dict(platform=platform.platform(), processor=cpu_name(), torch=torch.__version__,
                            threads=torch.get_num_threads(), device=str(dev)),
               settings={k: str(v) for k, v in vars(a).items()}, monodepth2_loss=losses, entries={})
    for name in names:
        cfg = cfgs.get(name, cfg0)
        per_round = rounds_of(logs[name], per_call, a.warmup)
        rec = res['entries'][name] = summarise([x for rr in per_round for x in rr], cfg)
        rec['per_round_s'] = [summarise(rr, cfg)['median_s'] for rr in per_round]
        print(f"{name:28s} {rec['median_s']:7.3f} s/step", flush=True)
    base = res['entries'][MONODEPTH2]
    for name, v in res['entries'].items():
        v['relative_to_monodepth2'] = v['median_s'] / base['median_s']
        v['ratio_per_round'] = ratio_per_round(v['per_round_s'], base['per_round_s'])
    res['command'] = command_markdown(this_command('benchmarks/monodepth2_step.py'))
    out = Path(a.out); out.parent.mkdir(parents=True, exist_ok=True); out.write_text(json.dumps(res, indent=1))
    out.with_suffix('.md').write_text(monodepth2_markdown(res, res['command']))
    print(f"wrote {out} and {out.with_suffix('.md')}")


if __name__ == '__main__':
    main()
