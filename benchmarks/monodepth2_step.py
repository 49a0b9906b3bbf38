"""Our training step beside monodepth2's own, in one process on the same torch, the two taking turns in rounds.

    git clone https://github.com/nianticlabs/monodepth2 /tmp/monodepth2      # measured at b676244e5a1ca55564eb5d16ab521a48f823af31
    .venv/bin/pip download torchvision==0.28.0 --no-deps -d /tmp/tv && .venv/bin/pip install --no-deps --target /tmp/tvlib /tmp/tv/torchvision-*.whl
    .venv/bin/python benchmarks/monodepth2_step.py --monodepth2 /tmp/monodepth2 --torchvision /tmp/tvlib --out benchmarks/monodepth2_step.json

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
import argparse, json, platform, statistics, sys, tempfile, time, types
from pathlib import Path
import numpy as np
import torch
import torch.nn.functional as F

from depthpose_nb import training

sys.path.insert(0, str(Path(__file__).resolve().parent))
from short_runs import parse_run, this_command, command_markdown
from step_time import rounds_and_call_steps, round_order, rounds_of, summarise, ratio_per_round, timing_configs

MONODEPTH2 = 'monodepth2'


def import_monodepth2(repo: Path, torchvision_path: str | None):
    "monodepth2's trainer module (its `Trainer`, `networks`, `layers`, `MonodepthOptions`), imported from the checkout `repo`."
    if not (repo / 'trainer.py').is_file():
        sys.exit(f"--monodepth2 {repo}: no trainer.py there; give a checkout of https://github.com/nianticlabs/monodepth2")
    if torchvision_path: sys.path.insert(0, torchvision_path)
    lib = torch.library.Library('torchvision', 'DEF')        # see the module docstring
    for op in ('nms', 'qnms'): lib.define(f'{op}(Tensor dets, Tensor scores, float iou_threshold) -> Tensor')
    import_monodepth2.lib = lib                               # kept alive: dropping it removes the definitions
    try: import tensorboardX                                  # noqa: F401
    except ImportError: sys.modules['tensorboardX'] = types.SimpleNamespace(SummaryWriter=None)
    sys.path.insert(0, str(repo))
    import trainer, options
    return trainer, options


def monodepth2_trainer(trainer, options, height: int, width: int, batch_size: int, device):
    """A monodepth2 `Trainer` holding what `process_batch` and the optimiser step use, set up as its `__init__` does for
    its default options (monocular, frame ids 0 -1 1, scales 0-3, ResNet-18 from random weights, separate pose ResNet)."""
    opt = options.MonodepthOptions().parser.parse_args(
        ['--height', str(height), '--width', str(width), '--batch_size', str(batch_size), '--weights_init', 'scratch',
         '--data_path', '/nonexistent', '--log_dir', '/nonexistent'] + (['--no_cuda'] if device.type == 'cpu' else []))
    nets, lay = trainer.networks, trainer
    t = trainer.Trainer.__new__(trainer.Trainer)
    t.opt, t.device, t.num_scales = opt, device, len(opt.scales)
    t.num_input_frames, t.num_pose_frames, t.use_pose_net = len(opt.frame_ids), 2, True
    t.models = dict(encoder=nets.ResnetEncoder(opt.num_layers, False))
    t.models['depth'] = nets.DepthDecoder(t.models['encoder'].num_ch_enc, opt.scales)
    t.models['pose_encoder'] = nets.ResnetEncoder(opt.num_layers, False, num_input_images=2)
    t.models['pose'] = nets.PoseDecoder(t.models['pose_encoder'].num_ch_enc, num_input_features=1,
                                        num_frames_to_predict_for=2)
    for m in t.models.values(): m.to(device).train()
    t.parameters_to_train = [p for m in t.models.values() for p in m.parameters()]
    t.model_optimizer = torch.optim.Adam(t.parameters_to_train, opt.learning_rate)
    t.ssim = lay.SSIM().to(device)
    t.backproject_depth = {s: lay.BackprojectDepth(batch_size, height // 2 ** s, width // 2 ** s).to(device) for s in opt.scales}
    t.project_3d = {s: lay.Project3D(batch_size, height // 2 ** s, width // 2 ** s).to(device) for s in opt.scales}
    return t


def monodepth2_inputs(batch: dict, frame_ids=(0, -1, 1), scales=(0, 1, 2, 3)) -> dict:
    """Our batch (`images` and `images_aug` (B, F, 3, H, W) in [0, 1], in `frame_ids` order; `K` (B, 3, 3) in pixels) as
    monodepth2's loader gives it: colour and augmented colour per frame id and scale (area-resized by 2^-s), 4x4 K and
    inv K per scale (K's first two rows scaled by 2^-s, as its loader does)."""
    B, _, _, H, W = batch['images'].shape
    out = {}
    for key, name in (('images', 'color'), ('images_aug', 'color_aug')):
        for j, i in enumerate(frame_ids):
            for s in scales:
                img = batch[key][:, j].float()
                if s: img = F.interpolate(img, size=(H // 2 ** s, W // 2 ** s), mode='area')
                out[(name, i, s)] = img.contiguous()
    for s in scales:
        K4 = torch.eye(4).repeat(B, 1, 1); K4[:, :3, :3] = batch['K']; K4[:, :2] /= 2 ** s
        out[('K', s)], out[('inv_K', s)] = K4, torch.linalg.inv(K4)
    return out


def monodepth2_steps(t, inputs: dict, n: int) -> list:
    "`n` steps of monodepth2's `run_epoch` body on `inputs`: one record per step, `seconds` and `loss`, as our log.jsonl."
    recs = []
    for _ in range(n):
        t0 = time.perf_counter()
        outputs, losses = t.process_batch(dict(inputs))
        t.model_optimizer.zero_grad()
        losses['loss'].backward()
        t.model_optimizer.step()
        recs.append(dict(seconds=time.perf_counter() - t0, trained='joint', loss=float(losses['loss'])))
    return recs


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
    res = dict(machine=dict(platform=platform.platform(), processor=platform.processor(), torch=torch.__version__,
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
    out.with_suffix('.md').write_text(markdown(res, res['command']))
    print(f"wrote {out} and {out.with_suffix('.md')}")


def markdown(res: dict, command: str) -> str:
    "The table: each entry's median step time and its ratio to monodepth2's, with the machine and the command."
    from depthpose_nb import study
    m = res['machine']
    f = lambda v: f'{v:.3f}' if isinstance(v, (int, float)) else '-'
    lines = [f"Written by {command} ({m['device']}, torch {m['torch']}, {m['threads']} threads, "
             f"{m['processor'] or m['platform']}; monodepth2 at {res['settings'].get('monodepth2_commit', 'unknown')}). Median seconds per training step, monodepth2's own step and our presets "
             "taking turns in rounds (A B C, C B A, ...); an alternating preset: the mean of its median depth and pose step. "
             "x monodepth2: the ratio of the medians; per round: the mean of each round's ratio ± its 95 % half-width over "
             "the rounds (Student's t). Read with: an alternating preset's step trains one network, monodepth2's both, so "
             "`full` per update of both networks is its depth step + pose step against one monodepth2 step; `baseline` has "
             "the paper's pose CNN, and `baseline:pose_net=resnet` is the like-for-like architecture (monodepth2's separate "
             "ResNet-18 pose encoder); our runs are channels-last (TrainConfig.channels_last), monodepth2's NCHW as its code "
             "is; with few rounds the per-round intervals are wide.", '',
             '| step | s/step | depth step | pose step | x monodepth2 | x monodepth2 per round |', '|---|---|---|---|---|---|']
    for name, r in res['entries'].items():
        lines.append(f"| `{name}` | {f(r['median_s'])} | {f(r.get('median_depth_step_s'))} | {f(r.get('median_pose_step_s'))} | "
                     f"{f(r['relative_to_monodepth2'])} | {study.per_round_text(r['ratio_per_round'])} |")
    return '\n'.join(lines) + '\n'


if __name__ == '__main__':
    main()
