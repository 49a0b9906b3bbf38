"""Training speed of 1 process with batch G against N processes with batch G/N each (the same global batch), side by side.

    .venv/bin/python benchmarks/ddp_speed.py --nproc 2 --global-batch 4 --steps 12 --presets baseline full --out results/benchmarks/ddp_speed.json

Each run is `training.train` on sequence 00 of the embedded benchmark at the main job's size (320x96), fresh networks,
the preset's objective from the first step, for --warmup + --steps global steps: one process (batch G, all CPU threads)
and N processes started with torchrun (batch G/N each; torchrun gives each process one thread unless OMP_NUM_THREADS is
set). Reported: the wall time of the timed steps (from the per-step `seconds` of log.jsonl, which under several processes
is their mean) and the ratio N processes / 1 process; --out (JSON) and a Markdown table beside it (.md) name the command
and the commit. On a 2-core CPU both use the same cores, so the ratio measures DDP's overhead (collectives, global
BatchNorm), not a speed-up; on GPUs each process has its own device.
"""
import argparse, json, platform, statistics, tempfile
from pathlib import Path
import torch

from depthpose_nb.study import cpu_name
from depthpose_nb import training
from depthpose_nb.measure import this_command, command_markdown


def run(preset: str, nproc: int, global_batch: int, steps: int, warmup: int, data_path: str, height: int, width: int) -> dict:
    "Seconds of the last `steps` logged steps of one run, and their per-step values."
    with tempfile.TemporaryDirectory(prefix='ddp_speed_') as d:
        cfg = dict(ablation=preset, height=height, width=width, data_path=data_path, train_sequences=('00',), progress=False,
                   out_dir=d, resume=False, epochs=1, steps_per_epoch=warmup + steps, log_every=1, eval_untrained=False,
                   ckpt_every_steps=0, warmup_steps=0, automask_warmup_steps=0, tensorboard=False,
                   batch_size=global_batch // nproc, nproc=nproc)
        training.train(cfg, max_steps=warmup + steps)
        log = [json.loads(l) for l in (Path(d) / 'log.jsonl').read_text().splitlines()][warmup:]
    ts = [r['seconds'] for r in log]
    return dict(seconds=sum(ts), median_step_s=statistics.median(ts), steps=len(ts))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--nproc', type=int, default=2); p.add_argument('--global-batch', type=int, default=4)
    p.add_argument('--steps', type=int, default=12); p.add_argument('--warmup', type=int, default=2)
    p.add_argument('--height', type=int, default=96); p.add_argument('--width', type=int, default=320)
    p.add_argument('--presets', nargs='*', default=['baseline', 'full'])
    p.add_argument('--data-path', default='data/synthetic'); p.add_argument('--out', default='runs/bench/ddp_speed.json')
    a = p.parse_args(argv)
    if a.global_batch % a.nproc: p.error(f"--global-batch {a.global_batch} is not a multiple of --nproc {a.nproc}")
    training.prepare_data(training.validate(dict(data_path=a.data_path, progress=False)))     # render the benchmark once
    res = dict(machine=dict(platform=platform.platform(), processor=cpu_name(), torch=torch.__version__,
                            threads=torch.get_num_threads()), settings=vars(a), presets={})
    for name in a.presets:
        one = run(name, 1, a.global_batch, a.steps, a.warmup, a.data_path, a.height, a.width)
        many = run(name, a.nproc, a.global_batch, a.steps, a.warmup, a.data_path, a.height, a.width)
        res['presets'][name] = dict(one=one, many=many, ratio=many['seconds'] / one['seconds'])
        print(f"{name:12s} 1 process {one['seconds']:.1f} s, {a.nproc} processes {many['seconds']:.1f} s, "
              f"ratio {res['presets'][name]['ratio']:.2f}", flush=True)
    out = Path(a.out); out.parent.mkdir(parents=True, exist_ok=True); out.write_text(json.dumps(res, indent=1))
    m = res['machine']
    lines = [f"Written by {command_markdown(this_command('benchmarks/ddp_speed.py'))} (CPU, torch {m['torch']}, {m['threads']} threads, "
             f"{m['processor'] or m['platform']}). Seconds of {a.steps} training steps with a global batch of {a.global_batch} "
             f"at {a.width}x{a.height}: one process against {a.nproc} processes (torchrun, gloo), run one after the other.", '',
             f'| preset | 1 process (s) | {a.nproc} processes (s) | ratio |', '|---|---|---|---|']
    for name, r in res['presets'].items():
        lines.append(f"| `{name}` | {r['one']['seconds']:.1f} | {r['many']['seconds']:.1f} | {r['ratio']:.2f} |")
    out.with_suffix('.md').write_text('\n'.join(lines) + '\n')
    print(f"wrote {out} and {out.with_suffix('.md')}")


if __name__ == '__main__':
    main()
