"""Where a training step's time goes: counted GFLOP, achieved GFLOP/s, the share of the machine's matmul peak measured in the
same run, and a torch.profiler breakdown by op family, per preset and network step.

    .venv/bin/python benchmarks/step_account.py --height 192 --width 640 --presets baseline full --rounds 3 --out results/benchmarks/step_account_640.json

Each preset trains from fresh networks (`training.build_models`, the run's settings: channels-last, fp32) on real batches
of the embedded benchmark (sequence 00, augmented as in training) through `training.train_step`, its own objective from
the first step. An alternating preset's depth and pose steps are separate kinds of step; a joint preset has one. Per kind:
- GFLOP: `torch.utils.flop_counter.FlopCounterMode` around one step (convolutions and matrix products, forward and backward:
  what the counter knows; elementwise work is not counted);
- seconds: the median over the rounds of each kind's steps (after --warmup untimed steps per kind), the presets taking turns
  within each round; and in every round a 2048x2048 `torch.mm` (median of 5) gives the machine's matmul rate *now*, so the
  share of the peak is read beside a peak measured under the same conditions;
- profile: `torch.profiler` over one step, self CPU time summed by op family (`FAMILIES`: the first pattern that matches an
  op's name);
- roofline per family: its time (its profile share x the median step), its counted GFLOP (the counter's per-op totals) and
  the bytes its ops touch at least (`op_bytes`: every input tensor read once and an output the size of the largest input
  written once, 4 bytes an element), hence its GFLOP/s beside the matmul peak and its GB/s beside a memory probe measured in
  the same rounds (`memory_rate`: `torch.add(a, b, out=c)` on float32 tensors of --probe-mib MiB each, 3 x that size
  moved): a family far below both is held by per-op overhead, not by the machine;
- the bound per probe (`attainable`): each family at the slower of its GFLOP at the peak and its bytes at the probe's rate,
  summed: no step of these ops, one after the other, is faster, so its share of the peak is the most they allow.
Writes --out (JSON) and a Markdown table beside it (.md) that names the command and commit. `--render X.json` writes X.md
again from a measured X.json (nothing is measured; the tables are the library's of today, the numbers the JSON's).
"""
import argparse, json, statistics
from pathlib import Path
import torch

from depthpose_nb.study import cpu_name
from depthpose_nb import training
from depthpose_nb.measure import (parse_run, this_command, Preset, batches, matmul_rate, memory_rate, account_row,
                                  account_markdown)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--height', type=int, default=192); ap.add_argument('--width', type=int, default=640)
    ap.add_argument('--batch-size', type=int, default=4); ap.add_argument('--presets', nargs='+', default=['baseline', 'full'])
    ap.add_argument('--rounds', type=int, default=3); ap.add_argument('--steps', type=int, default=2, help='timed steps per kind and round')
    ap.add_argument('--warmup', type=int, default=2, help='untimed steps per kind before the rounds')
    ap.add_argument('--probe-mib', type=float, nargs='+', default=[4., 64.], help='sizes of the memory probe')
    ap.add_argument('--data-path', default='data/synthetic'); ap.add_argument('--out', default='runs/bench/step_account.json')
    ap.add_argument('--render', metavar='JSON', help='write the .md beside this measured JSON again, measuring nothing')
    a = ap.parse_args(argv)
    if a.render:
        src = Path(a.render)
        if not src.is_file(): ap.error(f"--render {src}: no such file; give a JSON this script wrote (results/benchmarks/step_account_*.json)")
        src.with_suffix('.md').write_text(account_markdown(json.loads(src.read_text())))
        print(f"wrote {src.with_suffix('.md')} from {src}"); return
    cfg0 = training.validate(dict(height=a.height, width=a.width, batch_size=a.batch_size, data_path=a.data_path, device='cpu',
                                  progress=False, tensorboard=False))
    training.prepare_data(training.validate({**training.asdict(cfg0), 'progress': True}))    # renders the benchmark if missing
    data = batches(cfg0, 8)
    presets = [Preset(n, parse_run(n)[1], cfg0, data) for n in a.presets]
    for p in presets:
        for k in p.kinds():
            for _ in range(a.warmup): p.step(k)
    times = {(p.name, k): [] for p in presets for k in p.kinds()}
    peaks, mem = [], {m: [] for m in a.probe_mib}
    for r in range(a.rounds):
        peaks.append(matmul_rate())
        for m in a.probe_mib: mem[m].append(memory_rate(m))
        for p in (presets if r % 2 == 0 else presets[::-1]):
            for _ in range(a.steps):
                for k in p.kinds(): times[p.name, k].append(p.step(k))
        print(f"round {r + 1}/{a.rounds}: matmul {peaks[-1]:.0f} GFLOP/s", flush=True)
    peaks.append(matmul_rate())
    for m in a.probe_mib: mem[m].append(memory_rate(m))
    peak, bandwidth = statistics.median(peaks), {m: statistics.median(v) for m, v in mem.items()}
    rows = []
    for p in presets:
        for k in p.kinds():
            rows.append(account_row(p, k, times[p.name, k], peak)); g, s = rows[-1]['gflop'], rows[-1]['median_s']
            print(f"{p.name:10s} {k:6s} {g:7.1f} GFLOP {s:6.3f} s {g / s:6.1f} GFLOP/s {100 * g / s / peak:5.1f} % of peak", flush=True)
    res = dict(settings=vars(a), command=this_command('benchmarks/step_account.py'), torch=torch.__version__,
               threads=torch.get_num_threads(), cpu=cpu_name(), matmul_peaks_gflop_per_s=peaks, peak_gflop_per_s=peak,
               memory_probe_gbytes_per_s={str(m): v for m, v in mem.items()},
               bandwidth_gbytes_per_s={str(m): v for m, v in bandwidth.items()}, rows=rows)
    out = Path(a.out); out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1) + '\n'); out.with_suffix('.md').write_text(account_markdown(res))
    print(f"wrote {out} and {out.with_suffix('.md')}")


if __name__ == '__main__':
    main()
