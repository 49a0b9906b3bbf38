"""Each convolution of a training step, timed in the step and alone: does the step run its convolutions at the rate the
library reaches for their shapes on this machine, and how far is that from the matmul peak?

    .venv/bin/python benchmarks/conv_rates.py --height 192 --width 640 --presets baseline full --account results/benchmarks/step_account_640.json --out results/benchmarks/conv_rates_640.json

Per preset and kind of step (`measure.Preset`: fresh networks, real augmented batches of the embedded benchmark, the run's
`training.train_step`), after --warmup untimed steps, one step runs inside `op_rates.ConvCalls`, which times every
`aten.convolution` and `aten.convolution_backward` call where it runs; each configuration (operator, tensor sizes, strides,
dtype, arguments) is then called alone on fresh tensors (`op_rates.time_alone`: median of --reps after one untimed call)
and its GFLOP counted (`op_rates.call_gflop`). A 2048x2048 `torch.mm` before and after gives the matmul peak (median).
With --account (a step account of benchmarks/step_account.py at the same size and batch), each step's bound with its
convolutions at their seconds alone and the account's other op families at their FLOP or bytes (`op_rates.conv_bound`).
Writes --out (JSON) and a Markdown page beside it (.md) that names the command and commit.
"""
import argparse, json, statistics
from pathlib import Path
import torch

from depthpose_nb.study import cpu_name
from depthpose_nb import training
from depthpose_nb.measure import parse_run, this_command, Preset, batches, matmul_rate
from depthpose_nb.op_rates import ConvCalls, conv_rows, conv_totals, conv_markdown, account_bounds


def read_account(path: str, a) -> dict:
    "The step account at `path`, checked against this run's size and batch before anything is measured."
    p = Path(path)
    if not p.is_file(): raise SystemExit(f"--account {path}: no such file; write one with benchmarks/step_account.py")
    acc = json.loads(p.read_text())
    got = tuple(acc['settings'][k] for k in ('height', 'width', 'batch_size'))
    if got != (a.height, a.width, a.batch_size):
        raise SystemExit(f"--account {path} measured height, width, batch {got}; this run is {(a.height, a.width, a.batch_size)}: "
                         "give the account of the same size and batch")
    return acc


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--height', type=int, default=192); ap.add_argument('--width', type=int, default=640)
    ap.add_argument('--batch-size', type=int, default=4); ap.add_argument('--presets', nargs='+', default=['baseline', 'full'])
    ap.add_argument('--warmup', type=int, default=2, help='untimed steps per kind before the measured one')
    ap.add_argument('--reps', type=int, default=3, help='timed calls of each configuration alone')
    ap.add_argument('--data-path', default='data/synthetic'); ap.add_argument('--out', default='runs/bench/conv_rates.json')
    ap.add_argument('--account', help="a step account's JSON (benchmarks/step_account.py) at the same size and batch: adds the bound")
    a = ap.parse_args(argv)
    account = read_account(a.account, a) if a.account else None
    cfg0 = training.validate(dict(height=a.height, width=a.width, batch_size=a.batch_size, data_path=a.data_path, device='cpu',
                                  progress=False, tensorboard=False))
    training.prepare_data(training.validate({**training.asdict(cfg0), 'progress': True}))    # renders the benchmark if missing
    data = batches(cfg0, 4)
    peaks, steps = [matmul_rate()], []
    for name in a.presets:
        p = Preset(name, parse_run(name)[1], cfg0, data)
        for k in p.kinds():
            for _ in range(a.warmup): p.step(k)
            with ConvCalls() as cc: p.step(k)
            rows = conv_rows(cc.calls, a.reps)
            steps.append(dict(preset=name, step=k, rows=rows))
            print(f"{name:10s} {k:6s} {len(rows)} configurations, {sum(r['count'] for r in rows)} calls", flush=True)
    peaks.append(matmul_rate()); peak = statistics.median(peaks)
    for s in steps:
        s['totals'] = conv_totals(s['rows'], peak); t = s['totals']
        print(f"{s['preset']:10s} {s['step']:6s} {t['gflop']:7.1f} GFLOP: {t['step_s']:.3f} s in the step, {t['alone_s']:.3f} s alone "
              f"({100 * t['step_share_of_peak']:.0f} % / {100 * t['alone_share_of_peak']:.0f} % of the peak)", flush=True)
    bounds = account_bounds(steps, account, peak) if account else []
    res = dict(settings=vars(a), account=a.account, bounds=bounds, command=this_command('benchmarks/conv_rates.py'),
               torch=torch.__version__, threads=torch.get_num_threads(), cpu=cpu_name(), matmul_peaks_gflop_per_s=peaks, peak_gflop_per_s=peak, steps=steps)
    out = Path(a.out); out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1) + '\n'); out.with_suffix('.md').write_text(conv_markdown(res))
    print(f"wrote {out} and {out.with_suffix('.md')}")


if __name__ == '__main__':
    main()
