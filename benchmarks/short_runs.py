"""Does a preset learn? Short training runs on the synthetic benchmark, each measured against the untrained networks.

    .venv/bin/python benchmarks/short_runs.py --steps 200 --runs baseline baseline_alt full full:source_depth_grad=False

Each run is `training.train(dict(ablation=NAME, epochs=1, steps_per_epoch=--steps, eval_frames=--eval-frames, ...))` in its
own folder under --out-dir (fresh: resume=False), at the default 320x96, batch 4, on the CPU or GPU `--device` picks. A run
is written `NAME` or `NAME:field=value,field=value` for TrainConfig overrides (values are read as Python literals).
Prints and writes (--out, JSON + a Markdown table next to it) AbsRel, delta<1.25 and the 5-frame snippet ATE of the test
sequences 09 and 10 (mean) before and after, the wall time and the median predicted depth of the test frames (a collapse
to the ends of the 0.1-100 m range shows there). One run at a time: parallel torch jobs on few cores slow each other down
far more than they share.
"""
import argparse, ast, json, statistics, time
from pathlib import Path
import torch

from depthpose_nb import training


def parse_run(spec: str):
    "'full:source_depth_grad=False,warmup_steps=10' -> ('full', {'source_depth_grad': False, 'warmup_steps': 10})"
    name, _, rest = spec.partition(':')
    over = {}
    for item in filter(None, rest.split(',')):
        k, eq, v = item.partition('=')
        if not eq: raise SystemExit(f"bad override {item!r} in {spec!r}: write field=value")
        try: over[k] = ast.literal_eval(v)
        except (ValueError, SyntaxError): over[k] = v
    training.get_ablation(name)                       # unknown names fail here, listing the valid ones
    return name, over


def median_test_depth(cfg, out_dir, frames):
    "Median predicted depth (m) over the first `frames` test frames of each test sequence, from the run's last checkpoint."
    cfg = training.validate(cfg)
    dev = training.resolve_device(cfg.device)
    dn, pn = training.build_models(cfg, dev)
    training.load_checkpoint(Path(out_dir) / 'checkpoints' / 'last.pt', cfg, dn, pn)
    _, tests = training.prepare_data(cfg)
    dn.eval(); meds = []
    for ds in tests.values():
        for i in range(min(frames, len(ds))):
            img = ds[i]['images'][0:1].to(dev)
            meds.append(float(training.predict_depth(dn, img, cfg.min_depth, cfg.max_depth).median()))
    return statistics.median(meds)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--runs', nargs='+', default=['baseline', 'baseline_alt', 'full', 'full:source_depth_grad=False'])
    p.add_argument('--steps', type=int, default=200); p.add_argument('--eval-frames', type=int, default=60)
    p.add_argument('--device', default='auto'); p.add_argument('--data-path', default='data/synthetic')
    p.add_argument('--out-dir', default='runs/short'); p.add_argument('--out', default='runs/bench/short_runs.json')
    a = p.parse_args(argv)
    rows, keys = [], ('abs_rel', 'a1', 'ate5_mean')
    for spec in a.runs:
        name, over = parse_run(spec)
        folder = Path(a.out_dir) / spec.replace(':', '__').replace(',', '_').replace('=', '-')
        cfg = dict(ablation=name, epochs=1, steps_per_epoch=a.steps, eval_frames=a.eval_frames, device=a.device,
                   data_path=a.data_path, out_dir=str(folder), resume=False, ckpt_every_steps=0, progress=False, **over)
        t = time.time()
        res = training.train(cfg)
        wall = time.time() - t
        before, after = res['history'][0]['test']['mean'], res['final']['mean']
        row = dict(run=spec, steps=a.steps, wall_s=wall, before={k: before[k] for k in keys}, after={k: after[k] for k in keys},
                   median_depth_m=median_test_depth(cfg, folder, a.eval_frames), folder=str(folder))
        rows.append(row)
        print(f"{spec:40s} AbsRel {before['abs_rel']:.3f} -> {after['abs_rel']:.3f}  a1 {before['a1']:.3f} -> {after['a1']:.3f}  "
              f"ATE5 {before['ate5_mean']:.3f} -> {after['ate5_mean']:.3f} m  median depth {row['median_depth_m']:.2f} m  "
              f"({wall:.0f} s)", flush=True)
    out = Path(a.out); out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(dict(settings=vars(a), torch=torch.__version__, threads=torch.get_num_threads(), runs=rows), indent=1))
    md = ['| run | steps | AbsRel before -> after | delta<1.25 | 5-frame ATE (m) | median depth (m) | wall (s) |', '|---|---|---|---|---|---|---|']
    md += [f"| `{r['run']}` | {r['steps']} | {r['before']['abs_rel']:.3f} -> {r['after']['abs_rel']:.3f} | "
           f"{r['before']['a1']:.3f} -> {r['after']['a1']:.3f} | {r['before']['ate5_mean']:.3f} -> {r['after']['ate5_mean']:.3f} | "
           f"{r['median_depth_m']:.2f} | {r['wall_s']:.0f} |" for r in rows]
    out.with_suffix('.md').write_text('\n'.join(md) + '\n')
    print(f"wrote {out} and {out.with_suffix('.md')}")


if __name__ == '__main__':
    main()
