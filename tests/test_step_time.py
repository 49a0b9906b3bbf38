"""benchmarks/step_time.py and its library (`depthpose_nb.measure`): presets may carry TrainConfig overrides; a bad preset or
override fails before any work; the presets take turns in rounds (or run one after the other with --sequential), each
call's warm-up steps not counted."""
import json, subprocess, sys
from pathlib import Path
import pytest
from depthpose_nb import measure
from depthpose_nb.config import policy_of, validate

ROOT = Path(__file__).resolve().parents[1]

def test_bad_presets_fail_first(tmp_path):
    missing = tmp_path / 'no_data_here'           # would be rendered (minutes) if the presets were checked later
    run = lambda *presets: subprocess.run([sys.executable, 'benchmarks/step_time.py', '--presets', *presets, '--data-path',
                                           str(missing), '--out', str(tmp_path / 'out.json')], cwd=ROOT, capture_output=True, text=True)
    r = run('baseline', 'fulll')
    assert r.returncode == 1 and 'ValueError' in r.stderr and 'valid ablations' in r.stderr and 'l3d_log_ep_lr_sub' in r.stderr, r.stderr
    r = run('full:source_depth_grad')
    assert r.returncode == 1 and r.stderr.strip().endswith("bad override 'source_depth_grad' in 'full:source_depth_grad': write field=value"), r.stderr
    assert not missing.exists() and not (tmp_path / 'out.json').exists()


def test_markdown_table():
    res = dict(machine=dict(device='cpu', torch='2', threads=2, processor='x', platform='p'),
               presets=dict(baseline=dict(median_s=2.0, relative_to_baseline=1.0),
                            full=dict(median_s=3.0, median_depth_step_s=4.0, median_pose_step_s=2.0, relative_to_baseline=1.5)),
               icp_per_step_s=0.3, eq13_per_step_s=1e-4)
    md = measure.step_time_markdown(res, '`cmd`')
    assert md.startswith('Written by `cmd` (cpu, torch 2, 2 threads, x)')
    assert '| `full` | 3.000 | 4.000 | 2.000 | 1.500 | - |' in md and '| `baseline` | 2.000 | - | - | 1.000 | - |' in md
    res['presets']['full']['ratio_per_round'] = dict(ratios=[1.4, 1.6], mean=1.5, half=1.2706, sd=0.1414, n=2)
    assert '| `full` | 3.000 | 4.000 | 2.000 | 1.500 | 1.500 ± 1.271 (2 rounds) |' in measure.step_time_markdown(res, '`cmd`')
    assert 'taking turns' in md and 'one preset after the other' in measure.step_time_markdown({**res, 'settings': {'sequential': True}}, '`cmd`')
    md = measure.step_time_markdown({**res, 'compiled_presets': ['full:compile=inductor']}, '`cmd`')
    assert 'taking turns in rounds (A B, B A, ...), the compiled ones (`full:compile=inductor`) after all eager steps;' in md
    assert "over the rounds (Student's t); not for the compiled presets, whose rounds run after baseline's." in md
    res['presets']['full']['ratio_per_round'] = dict(ratios=[1.5], mean=1.5, half=None, sd=None, n=1)     # --sequential
    assert '| 1.500 | 1.500 (1 round) |' in measure.step_time_markdown(res, '`cmd`')


def fake_train(calls, seconds):
    """A stand-in for `training.train(cfg, max_steps)`: appends `max_steps` steps to the run's log.jsonl, resuming it,
    as the trainer does (one record per step, `seconds` of its train_step; an alternating preset trains depth, pose, ...).
    `seconds(name, k)` is the time of the run's k-th step (0-based); `calls` collects (preset, first step, max_steps)."""
    def train(cfg, max_steps=None):
        log = Path(cfg.out_dir) / 'log.jsonl'
        log.parent.mkdir(parents=True, exist_ok=True)
        done = len(log.read_text().splitlines()) if log.exists() else 0
        name = cfg.ablation
        calls.append((name, done, max_steps))
        alternate = policy_of(cfg) == 'alternate'
        with open(log, 'a') as f:
            for k in range(done, done + max_steps):
                trained = ('depth' if k % 2 == 0 else 'pose') if alternate else 'depth+pose'
                f.write(json.dumps(dict(step=k + 1, seconds=seconds(name, k), trained=trained)) + '\n')
    return train


def test_presets_take_turns_and_each_call_drops_its_warmup():
    "Rounds ABBA..., each call resumes its preset's run for warmup + round_steps steps; the warm-up steps never count."
    cfg0 = validate(dict(ablation='baseline', progress=False))
    specs = {'baseline': measure.parse_run('baseline'), 'full': measure.parse_run('full')}
    # a call's first 2 steps take 100 s (cold); then baseline 2 s, full 3 s (depth) / 1 s (pose); the machine slows
    # down by 0.1 s per round: interleaved, both presets see the same slowdown
    def seconds(name, k):
        if k % 4 < 2: return 100.
        r = k // 4
        return (2. if name == 'baseline' else 3. if k % 2 == 0 else 1.) + 0.1 * r
    calls = []
    logs, cfgs, order = measure.interleaved_logs(cfg0, specs, rounds=3, per_call=4, train=fake_train(calls, seconds))
    assert order == [(0, 'baseline'), (0, 'full'), (1, 'full'), (1, 'baseline'), (2, 'baseline'), (2, 'full')]
    assert [c[1:] for c in calls] == [(0, 4), (0, 4), (4, 4), (4, 4), (8, 4), (8, 4)]      # each resumes its own run
    assert [len(l) for l in logs.values()] == [12, 12]
    res = {n: measure.summarise(measure.measured(logs[n], per_call=4, warmup=2), cfgs[n]) for n in logs}
    assert res['baseline']['times_s'] == [2.0, 2.0, 2.1, 2.1, 2.2, 2.2]          # no 100 s warm-up step counted
    assert res['baseline']['median_s'] == pytest.approx(2.1)
    assert res['full']['median_depth_step_s'] == pytest.approx(3.1) and res['full']['median_pose_step_s'] == pytest.approx(1.1)
    assert res['full']['median_s'] == pytest.approx(2.1)                          # the mean of the two kinds' medians


def test_rounds_and_sequential():
    assert measure.rounds_and_call_steps(10, 2, 2) == (5, 4)              # 5 rounds of 2 warm-up + 2 counted steps
    assert measure.rounds_and_call_steps(5, 2, 1) == (3, 3)               # at least --steps counted
    assert measure.rounds_and_call_steps(10, 2, 4, sequential=True) == (1, 14)   # one call per preset, one after the other


def test_compiled_presets_take_turns_after_every_eager_call():
    """Eager presets take turns first, then the compiled ones (compile != 'off') take turns among themselves: no eager step
    runs after compiled code in the process, and a change of the machine's speed weighs on each group's presets alike."""
    cfg0 = validate(dict(ablation='baseline', progress=False))
    names = ['baseline:compile=aot_eager', 'baseline', 'full:compile=aot_eager', 'full']
    specs = {n: measure.parse_run(n) for n in names}
    calls = []
    logs, cfgs, order = measure.interleaved_logs(cfg0, specs, rounds=2, per_call=2, train=fake_train(calls, lambda n, k: 1.))
    assert order == [(0, 'baseline'), (0, 'full'), (1, 'full'), (1, 'baseline'),
                     (0, 'baseline:compile=aot_eager'), (0, 'full:compile=aot_eager'),
                     (1, 'full:compile=aot_eager'), (1, 'baseline:compile=aot_eager')]
    assert [len(logs[n]) for n in names] == [4, 4, 4, 4] and cfgs['full:compile=aot_eager'].compile == 'aot_eager'


def test_ratio_per_round_pairs_each_round():
    """Each round's step time of a preset over baseline's in the same round, then their mean and 95 % interval: a machine
    that slows down by half of its speed per round leaves every round's ratio at the preset's true cost (1.5 here)."""
    cfg0 = validate(dict(ablation='baseline', progress=False))
    specs = {'baseline': measure.parse_run('baseline'), 'full': measure.parse_run('full')}
    def seconds(name, k):        # per call 2 warm-up (100 s) + 2 counted steps; full: depth 4 s, pose 2 s; baseline 2 s
        if k % 4 < 2: return 100.
        slow = 1 + 0.5 * (k // 4)
        return slow * (2. if name == 'baseline' else 4. if k % 2 == 0 else 2.)
    logs, cfgs, _ = measure.interleaved_logs(cfg0, specs, rounds=4, per_call=4, train=fake_train([], seconds))
    per = {n: [measure.summarise(recs, cfgs[n])['median_s'] for recs in measure.rounds_of(logs[n], 4, 2)] for n in logs}
    assert per['baseline'] == [2.0, 3.0, 4.0, 5.0] and per['full'] == [3.0, 4.5, 6.0, 7.5]
    r = measure.ratio_per_round(per['full'], per['baseline'])
    assert r['ratios'] == [1.5] * 4 and r['mean'] == pytest.approx(1.5) and r['half'] == pytest.approx(0) and r['n'] == 4
    r = measure.ratio_per_round([3., 4.5, 6., 6.], [2., 3., 4., 5.])          # the last round 1.2: an interval around 1.425
    assert r['mean'] == pytest.approx(1.425) and 0.2 < r['half'] < 0.3
