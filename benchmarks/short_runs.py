"""Does a preset learn? Short training runs on the synthetic benchmark, each measured against the untrained networks.

    .venv/bin/python benchmarks/short_runs.py --steps 200 --runs baseline baseline_alt full full:source_depth_grad=False
    # take-off rate over seeds at the main job's budget (5 epochs x 110 steps), also evaluated after 200 steps:
    .venv/bin/python benchmarks/short_runs.py --runs baseline full --seeds 0 1 2 3 4 --epochs 5 --steps 110 --also-at 200 \
        --out runs/bench/takeoff.json

Each run is `training.train(dict(ablation=NAME, epochs=--epochs, steps_per_epoch=--steps, eval_frames=--eval-frames, ...))` in its
own folder under --out-dir (fresh: resume=False), at the default 320x96, batch 4, on the CPU or GPU `--device` picks. A run
is written `NAME` or `NAME:field=value,field=value` for TrainConfig overrides (values are read as Python literals).
Prints and writes (--out, JSON + a Markdown table next to it) AbsRel, delta<1.25 and the 5-frame snippet ATE of the test
sequences 09 and 10 (mean) before and after, the wall time and the median predicted depth of the test frames (a collapse
to the ends of the 0.1-100 m range shows there). One run at a time: parallel torch jobs on few cores slow each other down
far more than they share.

`--seeds K ...` runs every spec once per seed (`NAME:seed=K`). `--also-at N` also evaluates each run after its first N
steps (it stops there, evaluates the checkpoint, and resumes: the same run, not a shorter schedule). A run *takes off*
when its test AbsRel ends below `--takeoff` (default 0.75) times the untrained networks' AbsRel; the take-off table
(`.md` and JSON, `takeoff` key) gives, per spec, how many of its seeds did, at N steps and at the end; rows of one spec
at different budgets are counted apart.

`--stop-at N` stops each run after the first N steps of its --epochs x --steps schedule and evaluates that checkpoint
(the learning-rate schedule and the epoch order are those of the full schedule).

`--append` keeps the rows of an existing --out file that this call does not re-run (same `run` spec) and adds its own; the
file lists every command that wrote it (JSON `commands`: records of `command` and `commit`), and each row names its
command (`cmd`, 1-based).
"""
import argparse, ast, json, shlex, statistics, sys, time
from pathlib import Path
import torch

from depthpose_nb import checkpoint, training
from depthpose_nb.files import git_commit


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


def load_run(cfg, out_dir):
    "(cfg, device, depth_net, pose_net, test datasets) of a run folder, the networks from its last checkpoint."
    cfg = training.validate(cfg)
    dev = training.resolve_device(cfg.device)
    dn, pn, _ = checkpoint.load_models(Path(out_dir) / 'checkpoints' / 'last.pt', dev)
    return cfg, dev, dn, pn, training.prepare_data(cfg)[1]


def evaluate_checkpoint(cfg, out_dir, frames):
    "Test metrics (mean over the test sequences) of the run's last checkpoint."
    cfg, dev, dn, pn, tests = load_run(cfg, out_dir)
    return training.evaluate(dn, pn, tests, cfg, dev, frames)['mean']


def with_seed(spec: str, seed: int) -> str:
    "'full' -> 'full:seed=3'; 'full:lr=1e-4' -> 'full:lr=1e-4,seed=3'."
    return f"{spec}{',' if ':' in spec else ':'}seed={seed}"


def takeoff_table(rows, threshold):
    """Per spec (seed removed): seeds run, and how many took off (AbsRel after < threshold * before) at each budget.
    Rows of one spec at different budgets (steps, and the step of the --also-at evaluation) are counted apart, under
    'SPEC (N steps)' or 'SPEC (N steps, also at M)'."""
    def spec_of(r):
        name, over = parse_run(r['run']); over.pop('seed', None)
        return name + (':' + ','.join(f'{k}={v}' for k, v in over.items()) if over else '')
    budget = lambda r: (r.get('steps'), r.get('mid', {}).get('step'))
    budgets = {}
    for r in rows: budgets.setdefault(spec_of(r), set()).add(budget(r))
    out = {}
    for r in rows:
        key = spec_of(r)
        if len(budgets[key]) > 1:
            steps, mid = budget(r); key += f" ({steps} steps" + (f", also at {mid}" if mid else '') + ')'
        t = out.setdefault(key, dict(seeds=[], at=None, takeoff_at=0, takeoff_end=0, steps=r.get('steps')))
        t['seeds'].append(r['seed'])
        t['takeoff_end'] += r['after']['abs_rel'] < threshold * r['before']['abs_rel']
        if 'mid' in r:
            t['at'] = r['mid']['step']; t['takeoff_at'] += r['mid']['abs_rel'] < threshold * r['before']['abs_rel']
    return out


def median_test_depth(cfg, out_dir, frames):
    "Median predicted depth (m) over the first `frames` test frames of each test sequence, from the run's last checkpoint."
    cfg, dev, dn, pn, tests = load_run(cfg, out_dir)
    dn.eval(); meds = []
    for ds in tests.values():
        for i in range(min(frames, len(ds))):
            img = ds[i]['images'][0:1].to(dev)
            meds.append(float(training.predict_depth(dn, img, cfg.min_depth, cfg.max_depth).median()))
    return statistics.median(meds)


def this_command(script: str = 'benchmarks/short_runs.py') -> dict:
    "This call of `script`: `command` (the command line), `commit` (short, of the code it ran; '' outside a git checkout)."
    return dict(command=' '.join(shlex.quote(x) for x in ['.venv/bin/python', script, *sys.argv[1:]]),
                commit=git_commit(Path(__file__).parent))


def command_record(c) -> dict:
    "A command record from a results file: a record, or an older file's Markdown string 'CMD` at commit `REV' (or 'CMD')."
    if isinstance(c, dict): return c
    cmd, _, rev = c.partition('` at commit `')
    return dict(command=cmd, commit=rev)


def command_markdown(c: dict) -> str:
    "The Markdown of a command record: `CMD` at commit `REV`."
    return f"`{c['command']}`" + (f" at commit `{c['commit']}`" if c['commit'] else '')


def previous_results(out: Path, specs) -> tuple:
    "(commands, rows) of an existing results file, without the rows whose `run` is in `specs` (they are measured again)."
    if not out.exists(): return [], []
    old = json.loads(out.read_text())
    commands = old.get('commands')
    if commands is None:                                   # a file written before --append: its command heads the .md
        first = out.with_suffix('.md').read_text().split('`')[1] if out.with_suffix('.md').exists() else 'unknown'
        commands = [first]
    commands = [command_record(c) for c in commands]
    rows = [dict(r, cmd=r.get('cmd', 1)) for r in old['runs'] if r['run'] not in set(specs)]
    return commands, rows


def write_results(a, rows, keys, commands=None):
    "Write the JSON and the Markdown tables (after every run, so an interrupted sweep keeps what it measured)."
    out = Path(a.out); out.parent.mkdir(parents=True, exist_ok=True)
    commands = commands or [this_command()]
    tk = takeoff_table(rows, a.takeoff)
    out.write_text(json.dumps(dict(settings=vars(a), commands=commands, torch=torch.__version__,
                                   threads=torch.get_num_threads(), runs=rows, takeoff=tk), indent=1))
    head = (f"Written by {command_markdown(commands[0])}" if len(commands) == 1 else 'Written by these commands (column `cmd`):'
            '\n\n' + '\n'.join(f'{i}. {command_markdown(c)}' for i, c in enumerate(commands, 1)) + '\n\nAll')
    md = [f"{head} (torch {torch.__version__}; CPU threads: torch's default, the machine's cores, unless the command passes "
          f"--threads). Test sequences 09 and 10, {a.eval_frames} frames each (mean); AbsRel after N steps: the same run "
          "evaluated after its first N steps. `wall`: each run's own time, beside whatever else ran on the machine: not a "
          "speed measurement (benchmarks/step_time.py measures speed).", '',
          '| run | cmd | steps | AbsRel before -> after | AbsRel after N steps | delta<1.25 | 5-frame ATE (m) | median depth (m) | wall (s) |',
          '|---|---|---|---|---|---|---|---|---|']
    md += [f"| `{r['run']}` | {r.get('cmd', 1)} | {r['steps']} | {r['before']['abs_rel']:.3f} -> {r['after']['abs_rel']:.3f} | "
           + (f"{r['mid']['abs_rel']:.3f} (N={r['mid']['step']}) | " if 'mid' in r else '- | ') +
           f"{r['before']['a1']:.3f} -> {r['after']['a1']:.3f} | {r['before']['ate5_mean']:.3f} -> {r['after']['ate5_mean']:.3f} | "
           f"{r['median_depth_m']:.2f} | {r['wall_s']:.0f} |" for r in rows]
    md += ['', f"Take-off: test AbsRel below {a.takeoff} x the untrained networks' AbsRel.", '',
           '| run | seeds | took off after N steps | took off at the end |', '|---|---|---|---|']
    md += [f"| `{k}` | {' '.join(map(str, t['seeds']))} | " + (f"{t['takeoff_at']}/{len(t['seeds'])} (N={t['at']})" if t['at'] else '-')
           + f" | {t['takeoff_end']}/{len(t['seeds'])} (N={t['steps']}) |" for k, t in tk.items()]
    out.with_suffix('.md').write_text('\n'.join(md) + '\n')
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--runs', nargs='+', default=['baseline', 'baseline_alt', 'full', 'full:source_depth_grad=False'])
    p.add_argument('--steps', type=int, default=200, help='steps per epoch'); p.add_argument('--eval-frames', type=int, default=60)
    p.add_argument('--epochs', type=int, default=1); p.add_argument('--seeds', type=int, nargs='*', default=[])
    p.add_argument('--also-at', type=int, default=0, help='also evaluate each run after this many steps')
    p.add_argument('--takeoff', type=float, default=0.75, help='take-off: AbsRel after < this x AbsRel untrained')
    p.add_argument('--threads', type=int, default=0, help='torch threads (0 = torch default)')
    p.add_argument('--device', default='auto'); p.add_argument('--data-path', default='data/synthetic')
    p.add_argument('--out-dir', default='runs/short'); p.add_argument('--out', default='runs/bench/short_runs.json')
    p.add_argument('--stop-at', type=int, default=0, help='stop each run after this many steps of its schedule and evaluate')
    p.add_argument('--append', action='store_true', help='keep the rows of an existing --out file that this call does not re-run')
    a = p.parse_args(argv)
    if a.stop_at and a.also_at: raise SystemExit('--stop-at and --also-at exclude each other')
    if a.threads: torch.set_num_threads(a.threads)
    keys = ('abs_rel', 'a1', 'ate5_mean')
    specs = [with_seed(s, k) for k in a.seeds for s in a.runs] if a.seeds else a.runs
    commands, rows = previous_results(Path(a.out), specs) if a.append else ([], [])
    commands.append(this_command()); cmd = len(commands)
    for spec in specs:
        name, over = parse_run(spec)
        folder = Path(a.out_dir) / spec.replace(':', '__').replace(',', '_').replace('=', '-')
        cfg = dict(ablation=name, epochs=a.epochs, steps_per_epoch=a.steps, eval_frames=a.eval_frames, device=a.device,
                   data_path=a.data_path, out_dir=str(folder), resume=False, ckpt_every_steps=0, progress=False, **over)
        t, mid = time.time(), None
        if a.also_at:
            training.train(cfg, max_steps=a.also_at)
            mid = dict(step=a.also_at, **{k: v for k, v in evaluate_checkpoint(cfg, folder, a.eval_frames).items() if k in keys})
            print(f"{spec:40s} after {a.also_at} steps: AbsRel {mid['abs_rel']:.3f}  ATE5 {mid['ate5_mean']:.3f} m", flush=True)
        if a.stop_at:                      # the first --stop-at steps of the --epochs x --steps schedule, then its checkpoint
            res = training.train(cfg, max_steps=a.stop_at)
            after = evaluate_checkpoint(cfg, folder, a.eval_frames)
        else:
            res = training.train({**cfg, 'resume': bool(a.also_at)})
            after = res['final']['mean']
        wall = time.time() - t
        before = res['history'][0]['test']['mean']
        row = dict(run=spec, seed=training.validate(cfg).seed, steps=a.stop_at or a.epochs * a.steps, wall_s=wall,
                   before={k: before[k] for k in keys}, after={k: after[k] for k in keys},
                   median_depth_m=median_test_depth(cfg, folder, a.eval_frames), folder=str(folder))
        if mid: row['mid'] = mid
        if a.append: row['cmd'] = cmd
        rows.append(row)
        out = write_results(a, rows, keys, commands)
        print(f"{spec:40s} AbsRel {before['abs_rel']:.3f} -> {after['abs_rel']:.3f}  a1 {before['a1']:.3f} -> {after['a1']:.3f}  "
              f"ATE5 {before['ate5_mean']:.3f} -> {after['ate5_mean']:.3f} m  median depth {row['median_depth_m']:.2f} m  "
              f"({wall:.0f} s)", flush=True)
    print(f"wrote {out} and {out.with_suffix('.md')}")


if __name__ == '__main__':
    main()
