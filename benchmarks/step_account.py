"""Where a training step's time goes: counted GFLOP, achieved GFLOP/s, the share of the machine's matmul peak measured in the
same run, and a torch.profiler breakdown by op family, per preset and network step.

    .venv/bin/python benchmarks/step_account.py --height 192 --width 640 --presets baseline full --rounds 3 --out benchmarks/step_account_640.json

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
  the same rounds (`memory_rate`: `torch.add(a, b, out=c)` on float32 tensors of --probe-mb MiB each, 3 x that size
  moved): a family far below both is held by per-op overhead, not by the machine.
Writes --out (JSON) and a Markdown table beside it (.md) that names the command and commit.
"""
import argparse, json, math, re, statistics, sys, time
from pathlib import Path
import torch
from torch.utils.flop_counter import FlopCounterMode

from depthpose_nb import training
from depthpose_nb.data import OdometrySnippets

sys.path.insert(0, str(Path(__file__).resolve().parent))
from short_runs import parse_run, this_command, command_markdown

FAMILIES = [   # (family, regex on the aten op name), first match wins
    ('convolution', r'conv|mkldnn_convolution|_slow_conv'),
    ('matmul', r'^aten::(mm|bmm|addmm|matmul|linalg_|_linalg|svd|inv|cholesky)'),
    ('grid_sample', r'grid_sampler'),
    ('pooling (SSIM)', r'pool'),
    ('interpolation', r'upsample|interpolate'),
    ('padding', r'pad'),
    ('batch norm', r'batch_norm'),
    ('optimizer', r'_foreach|adam|lerp|addcdiv|addcmul'),
    ('copies and layout', r'copy_|contiguous|clone|cat|stack|to_copy|_to|empty|zeros|ones|fill_|index|gather|scatter|expand|permute|view|reshape|narrow|slice|select|split|unbind|flip|cumsum|where'),
    ('reductions', r'sum|mean|min|max|norm|sort|topk|quantile|median|argm|std|var'),
    ('elementwise', r'add|sub|mul|div|abs|exp|log|sqrt|rsqrt|pow|clamp|elu|sigmoid|relu|neg|sign|sin|cos|atan|acos|tanh|reciprocal|maximum|minimum|lt|gt|le|ge|eq|ne|logical|threshold|randn|rand|bernoulli|masked'),
]


def family(name: str) -> str:
    for fam, pat in FAMILIES:
        if re.search(pat, name): return fam
    return 'other'


def memory_rate(mib: float, reps: int = 5) -> float:
    "GB/s of `torch.add(a, b, out=c)` on float32 tensors of `mib` MiB each (3 tensors moved; median of `reps`, after one call)."
    n = int(mib * 2 ** 20 / 4)
    a, b, c = torch.rand(n), torch.rand(n), torch.empty(n)
    torch.add(a, b, out=c); ts = []
    for _ in range(reps):
        t = time.perf_counter(); torch.add(a, b, out=c); ts.append(time.perf_counter() - t)
    return 3 * 4 * n / statistics.median(ts) / 1e9


VIEWS = r'^aten::(view|_unsafe_view|reshape|expand|expand_as|permute|select|slice|narrow|split|split_with_sizes|unbind|chunk|as_strided|t|transpose|squeeze|unsqueeze|detach|alias|lift_fresh|empty|empty_like|empty_strided|resolve_conj|resolve_neg|unfold|to|contiguous|clone|resize_|flatten)$'


def op_bytes(name: str, shapes) -> int:
    """The least bytes an op `name` with these input shapes (the profiler's `input_shapes`: a list per argument, [] for a
    scalar) moves at 4 bytes an element: each tensor input read once, one output as large as its largest input written
    once; 0 for the ops that only make a view or allocate, or hand the work to an op counted on its own (`VIEWS`:
    `contiguous` and `clone` call `copy_`, `to` calls `_to_copy`). A list of tensors (`cat`'s) counts each."""
    if re.search(VIEWS, name): return 0
    flat = [t for s in shapes for t in (s if s and isinstance(s[0], (list, tuple)) else [s])] if shapes else []
    sizes = [math.prod(s) for s in flat if isinstance(s, (list, tuple)) and s and all(isinstance(d, int) for d in s)]
    return 4 * (sum(sizes) + max(sizes, default=0))


def matmul_rate(n: int = 2048, reps: int = 5) -> float:
    "GFLOP/s of an n x n float32 torch.mm (median of `reps`, after one untimed call)."
    a, b = torch.randn(n, n), torch.randn(n, n)
    torch.mm(a, b); ts = []
    for _ in range(reps):
        t = time.perf_counter(); torch.mm(a, b); ts.append(time.perf_counter() - t)
    return 2 * n ** 3 / statistics.median(ts) / 1e9


class Preset:
    "One preset's networks, optimisers, generator and step plan, trained step by step on real batches."
    def __init__(self, name, over, cfg0, data):
        self.name = name
        self.cfg = training.validate({**training.asdict(cfg0), 'ablation': parse_run(name)[0], **over, 'warmup_steps': 0,
                                      'automask_warmup_steps': 0, 'lr_warmup_steps': 0})
        torch.manual_seed(0)
        self.dn, self.pn = training.build_models(self.cfg, 'cpu')
        self.opts = dict(depth=torch.optim.Adam(self.dn.parameters(), self.cfg.lr), pose=torch.optim.Adam(self.pn.parameters(), self.cfg.lr))
        self.gen = torch.Generator().manual_seed(0)
        self.data, self.step_no, self.i = data, 0, 0

    def kinds(self):
        return ['joint'] if training.policy_of(self.cfg) == 'joint' else ['depth', 'pose']

    def step(self, kind):
        "One step of `kind`, on the next batch; returns its seconds."
        which = ('depth', 'pose') if kind == 'joint' else (kind,)
        batch = self.data[self.i % len(self.data)]; self.i += 1
        t = time.perf_counter()
        training.train_step(batch, self.dn, self.pn, self.opts, self.cfg, which, self.gen)
        return time.perf_counter() - t


def batches(cfg, n):
    ds = OdometrySnippets(Path(cfg.data_path), ['00'], cfg.height, cfg.width, frame_ids=cfg.frame_ids, augment=True, seed=0)
    loader = torch.utils.data.DataLoader(ds, batch_size=cfg.batch_size, shuffle=False, drop_last=True)
    out = []
    for b in loader:
        out.append(b)
        if len(out) == n: break
    return out


def profile_step(p: Preset, kind: str) -> tuple:
    "Self CPU seconds and least bytes moved (`op_bytes`) per op family of one step of `kind`."
    with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU], record_shapes=True) as prof:
        p.step(kind)
    fam, nbytes = {}, {}
    for e in prof.key_averages(group_by_input_shape=True):
        if not e.key.startswith('aten::'): continue
        f = family(e.key)
        fam[f] = fam.get(f, 0.) + e.self_cpu_time_total / 1e6
        nbytes[f] = nbytes.get(f, 0) + e.count * op_bytes(e.key, e.input_shapes)
    return dict(sorted(fam.items(), key=lambda kv: -kv[1])), nbytes


def flops_of(p: Preset, kind: str) -> tuple:
    "Counted GFLOP of one step of `kind`, in all and per op family."
    with FlopCounterMode(display=False) as fc:
        p.step(kind)
    fam = {}
    for op, n in fc.get_flop_counts().get('Global', {}).items():
        f = family('aten::' + str(op).split('.', 1)[-1]); fam[f] = fam.get(f, 0.) + n / 1e9
    return fc.get_total_flops() / 1e9, fam


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--height', type=int, default=192); ap.add_argument('--width', type=int, default=640)
    ap.add_argument('--batch-size', type=int, default=4); ap.add_argument('--presets', nargs='+', default=['baseline', 'full'])
    ap.add_argument('--rounds', type=int, default=3); ap.add_argument('--steps', type=int, default=2, help='timed steps per kind and round')
    ap.add_argument('--warmup', type=int, default=2, help='untimed steps per kind before the rounds')
    ap.add_argument('--probe-mib', type=float, nargs='+', default=[4., 64.], help='sizes of the memory probe')
    ap.add_argument('--data-path', default='data/synthetic'); ap.add_argument('--out', default='runs/bench/step_account.json')
    a = ap.parse_args(argv)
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
            (g, g_fam), s = flops_of(p, k), statistics.median(times[p.name, k])
            prof, nbytes = profile_step(p, k)
            tot = sum(prof.values())
            share = {f: v / tot for f, v in prof.items()}
            roof = {f: dict(seconds=share[f] * s, gflop=g_fam.get(f, 0.), gbytes=nbytes.get(f, 0) / 1e9,
                            gflop_per_s=g_fam.get(f, 0.) / (share[f] * s), gbytes_per_s=nbytes.get(f, 0) / 1e9 / (share[f] * s))
                    for f in prof if share[f] > 0}
            rows.append(dict(preset=p.name, step=k, gflop=g, median_s=s, gflop_per_s=g / s, share_of_peak=g / s / peak,
                             times_s=times[p.name, k], profile_s=prof, profile_share=share, roofline=roof))
            print(f"{p.name:10s} {k:6s} {g:7.1f} GFLOP {s:6.3f} s {g / s:6.1f} GFLOP/s {100 * g / s / peak:5.1f} % of peak", flush=True)
    res = dict(settings=vars(a), command=this_command('benchmarks/step_account.py'), torch=torch.__version__,
               threads=torch.get_num_threads(), matmul_peaks_gflop_per_s=peaks, peak_gflop_per_s=peak,
               memory_probe_gbytes_per_s={str(m): v for m, v in mem.items()},
               bandwidth_gbytes_per_s={str(m): v for m, v in bandwidth.items()}, rows=rows)
    out = Path(a.out); out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1) + '\n'); out.with_suffix('.md').write_text(markdown(res))
    print(f"wrote {out} and {out.with_suffix('.md')}")


def markdown(res: dict) -> str:
    fams = [f for f, _ in FAMILIES] + ['other']
    head = ['preset', 'step', 'GFLOP', 's/step (median)', 'GFLOP/s', '% of matmul peak'] + fams
    lines = [f"Written by {command_markdown(res['command'])} (torch {res['torch']}, {res['threads']} threads). Matmul peak "
             f"(2048² float32 torch.mm, median over the rounds): {res['peak_gflop_per_s']:.0f} GFLOP/s "
             f"({', '.join(f'{x:.0f}' for x in res['matmul_peaks_gflop_per_s'])}). Op families: share of one step's self CPU "
             "time (torch.profiler); convolution includes SSIM's 3x3 box filter where it is a depthwise convolution "
             "(`photometric._box3`, as of the commit above; before it, the pooling column), and so do the GFLOP.", '',
             '| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for r in res['rows']:
        lines.append('| ' + ' | '.join([r['preset'], r['step'], f"{r['gflop']:.1f}", f"{r['median_s']:.3f}", f"{r['gflop_per_s']:.1f}",
                                        f"{100 * r['share_of_peak']:.1f}"] + [f"{100 * r['profile_share'].get(f, 0):.0f} %" for f in fams]) + ' |')
    lines += roofline_markdown(res)
    return '\n'.join(lines) + '\n'


def roofline_markdown(res: dict) -> list:
    "Per row and op family: seconds, GFLOP/s and % of the matmul peak, GB/s and % of the memory probe (largest size)."
    if not res['rows'] or 'roofline' not in res['rows'][0]: return []
    bw = res['bandwidth_gbytes_per_s']
    small, big = min(bw, key=float), max(bw, key=float)
    lines = ['', f"Roofline per op family (time = profile share x median step; GB = least bytes its ops touch, `op_bytes`). "
             "Memory probe (`torch.add` out=, 3 tensors moved, median over the rounds): " +
             ', '.join(f"{v:.1f} GB/s at {float(m):g} MiB" for m, v in bw.items()) + ". Views and allocations move no bytes. "
             "Families under 2 % of the step are left out.", '',
             f'| preset | step | family | share | s | GFLOP | GFLOP/s | % of matmul peak | GB | GB/s | % of {float(small):g} MiB probe | '
             f'% of {float(big):g} MiB probe |', '|---|---|---|---|---|---|---|---|---|---|---|---|']
    for r in res['rows']:
        for f, v in r['roofline'].items():
            if r['profile_share'][f] < 0.02: continue
            lines.append(f"| {r['preset']} | {r['step']} | {f} | {100 * r['profile_share'][f]:.0f} % | {v['seconds']:.3f} | "
                         f"{v['gflop']:.1f} | {v['gflop_per_s']:.1f} | {100 * v['gflop_per_s'] / res['peak_gflop_per_s']:.0f} % | "
                         f"{v['gbytes']:.2f} | {v['gbytes_per_s']:.1f} | {100 * v['gbytes_per_s'] / bw[small]:.0f} % | "
                         f"{100 * v['gbytes_per_s'] / bw[big]:.0f} % |")
    return lines


if __name__ == '__main__':
    main()
