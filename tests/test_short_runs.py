"""benchmarks/short_runs.py's library (`depthpose_nb.short_runs`; run specs and command records: `depthpose_nb.measure`): run
specs parse into a preset and TrainConfig overrides; unknown presets fail listing valid ones; the take-off table; --append
keeps what it does not re-run; the results name their commands as data, older files too."""
import argparse, json
import pytest
from depthpose_nb.measure import command_markdown, parse_run, this_command, with_seed
from depthpose_nb.short_runs import previous_results, takeoff_table, write_results

def test_parse_run():
    assert parse_run('baseline') == ('baseline', {})
    assert parse_run('full:source_depth_grad=False,warmup_steps=10,ep_kind=sampson') == (
        'full', {'source_depth_grad': False, 'warmup_steps': 10, 'ep_kind': 'sampson'})

def test_parse_run_errors():
    with pytest.raises(ValueError, match='valid ablations.*l3d_log_ep_lr_sub'): parse_run('fulll')
    with pytest.raises(SystemExit, match='field=value'): parse_run('full:source_depth_grad')

def test_with_seed():
    assert with_seed('full', 3) == 'full:seed=3'
    assert parse_run(with_seed('full:lr=0.001', 2)) == ('full', {'lr': 0.001, 'seed': 2})

def test_takeoff_table():
    row = lambda spec, seed, before, after, mid=None: dict(run=with_seed(spec, seed), seed=seed,
        before=dict(abs_rel=before), after=dict(abs_rel=after), **({'mid': dict(step=200, abs_rel=mid)} if mid else {}))
    rows = [row('baseline', 0, 0.58, 0.30, 0.40), row('baseline', 1, 0.58, 0.44, 0.50), row('baseline', 2, 0.58, 0.80, 0.60),
            row('full:pose_init_gain=0.0', 0, 0.58, 0.20)]
    t = takeoff_table(rows, 0.75)                  # threshold 0.435: 0.30 and 0.40 take off, 0.44 does not
    assert t['baseline'] == dict(seeds=[0, 1, 2], at=200, takeoff_at=1, takeoff_end=1, steps=None)
    assert t['full:pose_init_gain=0.0'] == dict(seeds=[0], at=None, takeoff_at=0, takeoff_end=1, steps=None)

def test_previous_results(tmp_path):
    "--append keeps the rows it does not re-run; a file from before --append has its command at the top of the .md"
    out = tmp_path / 'takeoff.json'
    assert previous_results(out, ['full:seed=0']) == ([], [])
    rows = [dict(run='baseline:seed=0'), dict(run='full:seed=0'), dict(run='full:seed=1')]
    out.write_text(json.dumps(dict(runs=rows)))
    out.with_suffix('.md').write_text('Written by `python benchmarks/short_runs.py --runs baseline full` (torch 2)\n')
    commands, kept = previous_results(out, ['full:seed=0', 'full:seed=4'])
    assert commands == [dict(command='python benchmarks/short_runs.py --runs baseline full', commit='')]
    assert kept == [dict(run='baseline:seed=0', cmd=1), dict(run='full:seed=1', cmd=1)]
    cmds = [dict(command='a', commit='138332f'), dict(command='b --append', commit='')]
    out.write_text(json.dumps(dict(commands=cmds, runs=[dict(run='full:seed=1', cmd=2)])))
    assert previous_results(out, []) == (cmds, [dict(run='full:seed=1', cmd=2)])

def test_commands_of_older_files(tmp_path):
    "a file whose commands were Markdown strings ('CMD` at commit `REV') reads as plain records, the Markdown unchanged"
    out = tmp_path / 'takeoff.json'
    out.write_text(json.dumps(dict(commands=['python s.py --runs full` at commit `980d9d3', 'python s.py --append'], runs=[])))
    commands, _ = previous_results(out, [])
    assert commands == [dict(command='python s.py --runs full', commit='980d9d3'), dict(command='python s.py --append', commit='')]
    assert [command_markdown(c) for c in commands] == ['`python s.py --runs full` at commit `980d9d3`',
                                                      '`python s.py --append`']

def test_write_results_keeps_commands_plain(tmp_path):
    "the JSON holds each command and its commit as data (no Markdown in them); the .md names both"
    a = argparse.Namespace(out=str(tmp_path / 'r.json'), takeoff=0.75, eval_frames=6)
    cmds = [dict(command='python s.py --runs full', commit='980d9d3'), dict(command='python s.py --append', commit='')]
    out = write_results(a, [], ('abs_rel',), cmds)
    assert json.loads(out.read_text())['commands'] == cmds
    md = out.with_suffix('.md').read_text()
    assert '1. `python s.py --runs full` at commit `980d9d3`\n2. `python s.py --append`\n' in md
    assert this_command()['command'].startswith('.venv/bin/python benchmarks/short_runs.py')

def test_takeoff_table_keeps_budgets_apart():
    "rows of one spec at different budgets (e.g. --append of one seed at 550 steps to a --stop-at 200 file) are not pooled"
    row = lambda seed, steps, after, mid=None: dict(run=with_seed('full', seed), seed=seed, steps=steps,
        before=dict(abs_rel=0.58), after=dict(abs_rel=after), **({'mid': dict(step=200, abs_rel=mid)} if mid else {}))
    rows = [row(0, 550, 0.30, 0.50), row(1, 200, 0.60), row(2, 200, 0.30), row(3, 550, 0.60, 0.30)]
    t = takeoff_table(rows, 0.75)
    assert t == {'full (550 steps, also at 200)': dict(seeds=[0, 3], at=200, takeoff_at=1, takeoff_end=1, steps=550),
                 'full (200 steps)': dict(seeds=[1, 2], at=None, takeoff_at=0, takeoff_end=1, steps=200)}
    assert list(takeoff_table([r for r in rows if r['steps'] == 550], 0.75)) == ['full']
    rows[1] = dict(rows[1], steps=550)                        # one budget that differs only in the --also-at step
    assert list(takeoff_table(rows[:2], 0.75)) == ['full (550 steps, also at 200)', 'full (550 steps)']
