"""Side by side in one process: a training step with SSIM's 3x3 box filter as `avg_pool2d` (before) and as a depthwise
`conv2d` with weights 1/9 (`photometric._box3`, now), on the same networks and batches, the two taking turns in rounds.

    .venv/bin/python benchmarks/box_filter_ab.py --height 96 --width 320 --rounds 5 --out results/benchmarks/box_filter_ab_320.json

Per preset and kind of step (an alternating preset: depth and pose steps), the median step time of each filter and
their ratio (conv / pool), the ratio also paired by round (mean and 95 % interval over the rounds). Writes --out (JSON)
and a Markdown table beside it.
"""
import argparse, json, statistics
from pathlib import Path
import torch
import torch.nn.functional as F

from depthpose_nb import photometric, training, study
from depthpose_nb.measure import Preset, batches, this_command, command_markdown


def box_pool(x):
    "The box filter as it was: avg_pool2d over the reflection-padded image."
    return F.avg_pool2d(F.pad(x, (1, 1, 1, 1), mode='reflect'), kernel_size=3, stride=1)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--height', type=int, default=96); ap.add_argument('--width', type=int, default=320)
    ap.add_argument('--presets', nargs='+', default=['baseline', 'full']); ap.add_argument('--rounds', type=int, default=5)
    ap.add_argument('--steps', type=int, default=2, help='timed steps per kind, filter and round')
    ap.add_argument('--data-path', default='data/synthetic'); ap.add_argument('--out', default='runs/bench/box_filter_ab.json')
    a = ap.parse_args(argv)
    cfg0 = training.validate(dict(height=a.height, width=a.width, batch_size=4, data_path=a.data_path, device='cpu',
                                  progress=False, tensorboard=False))
    training.prepare_data(cfg0)
    data = batches(cfg0, 8)
    conv = photometric._box3
    filters = dict(pool=box_pool, conv=conv)
    presets = [Preset(n, {}, cfg0, data) for n in a.presets]
    for p in presets:
        for k in p.kinds(): p.step(k); p.step(k)
    times = {(p.name, k, f): [[] for _ in range(a.rounds)] for p in presets for k in p.kinds() for f in filters}
    try:
        for r in range(a.rounds):
            for f in (list(filters) if r % 2 == 0 else list(filters)[::-1]):
                photometric._box3 = filters[f]
                for p in presets:
                    for _ in range(a.steps):
                        for k in p.kinds(): times[p.name, k, f][r].append(p.step(k))
            print(f'round {r + 1}/{a.rounds}', flush=True)
    finally: photometric._box3 = conv
    rows = []
    for p in presets:
        for k in p.kinds():
            med = {f: statistics.median([t for rr in times[p.name, k, f] for t in rr]) for f in filters}
            per = [statistics.median(c) / statistics.median(b) for c, b in zip(times[p.name, k, 'conv'], times[p.name, k, 'pool'])]
            rows.append(dict(preset=p.name, step=k, pool_s=med['pool'], conv_s=med['conv'], ratio=med['conv'] / med['pool'],
                             ratio_per_round=study.mean_ci(per)))
            print(rows[-1], flush=True)
    res = dict(settings=vars(a), command=this_command('benchmarks/box_filter_ab.py'), torch=torch.__version__,
               threads=torch.get_num_threads(), rows=rows)
    out = Path(a.out); out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1) + '\n')
    md = [f"Written by {command_markdown(res['command'])} (torch {res['torch']}, {res['threads']} threads), at "
          f"{a.width}x{a.height}, batch 4: median seconds of a training step with each box filter, the two taking turns in "
          f"{a.rounds} rounds.", '', '| preset | step | avg_pool2d (s) | depthwise conv2d (s) | conv / pool | paired by round |',
          '|---|---|---|---|---|---|']
    md += [f"| {r['preset']} | {r['step']} | {r['pool_s']:.3f} | {r['conv_s']:.3f} | {r['ratio']:.3f} | "
           f"{study.per_round_text(r['ratio_per_round'])} |" for r in rows]
    out.with_suffix('.md').write_text('\n'.join(md) + '\n')
    print(f"wrote {out} and {out.with_suffix('.md')}")


if __name__ == '__main__':
    main()
