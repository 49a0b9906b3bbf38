"""The committed ledger (results/): every record readable and sealed, the committed report what the ledger renders now,
the README's status line the report's primary number."""
import json
import re
from depthpose_nb import ledger, numerics, study_report

ROOT = ledger.Path(ledger.__file__).resolve().parents[1]
RESULTS = ROOT / 'results'


def test_every_record_reads_and_fills_a_cell_of_the_plan():
    plan, recs = ledger.read_plan(RESULTS / 'plan.json'), ledger.read_ledger(RESULTS)   # read_record checks each digest
    assert recs, 'the ledger is empty'
    ids = {ledger.cell_id(c) for c in ledger.plan_cells(plan)} | {ledger.cell_id(plan['warm_start'])}
    assert all(ledger.cell_id(r['cell']) in ids for r in recs), 'a record of a cell the plan does not have'
    fps = json.loads((RESULTS / 'imports' / 'takeoff_fingerprints.json').read_text())['commits']
    assert all(fps[r['imported']['commit']] == r['fingerprint'] == plan['fingerprint'] for r in recs if r.get('imported'))


def test_imported_records_are_the_takeoff_file_where_it_lives():
    """The sealed imported records name their source as they were sealed (`benchmarks/takeoff.json`); `ledger.source_file`
    finds that file in results/benchmarks/, and importing it again gives the same records, digest for digest."""
    plan, recs = ledger.read_plan(RESULTS / 'plan.json'), [r for r in ledger.read_ledger(RESULTS) if r.get('imported')]
    assert recs and {r['imported']['source'] for r in recs} == {ledger.TAKEOFF_SOURCE}
    takeoff = json.loads((ROOT / ledger.source_file(ledger.TAKEOFF_SOURCE)).read_text())
    fps = json.loads((RESULTS / 'imports' / 'takeoff_fingerprints.json').read_text())
    assert fps['source'] == ledger.TAKEOFF_SOURCE
    again = ledger.import_takeoff(takeoff, {c: f for c, f in fps['commits'].items() if f == plan['fingerprint']}, study=plan['name'])
    digests = {ledger.cell_id(r['cell']): ledger.record_digest(json.loads(json.dumps(r, default=str))) for r in again}
    assert digests == {ledger.cell_id(r['cell']): r['digest'] for r in recs}


def test_committed_report_is_what_the_ledger_renders(tmp_path):
    code = numerics.fingerprint()
    study_report.render_report(RESULTS, tmp_path, code)
    now, committed = (json.loads((d / 'report.json').read_text()) for d in (tmp_path, RESULTS / 'report'))
    assert committed == now, 'results/report/ is older than the ledger or the code: run `make report` and commit it'
    assert committed['stale'] == (code != committed['fingerprint'])
    assert (tmp_path / 'report.md').read_text() == (RESULTS / 'report' / 'report.md').read_text()


def readme_quote(c: dict) -> str:
    "Helper: how the README quotes a comparison `c` of report.json: its mean, 95 % interval and n of its planned pairs."
    t = c['test']
    return f"**{t['mean']:+.3f} (95 % CI {t['lo']:+.3f} to {t['hi']:+.3f}), n = {c['n']} of {c['planned']} planned pairs**"


def test_readme_status_quotes_the_primary_answer():
    rep = json.loads((RESULTS / 'report' / 'report.json').read_text())
    c = next(c for c in rep['arms'][0]['comparisons'] if c['key'] == 'abs_rel')
    want = readme_quote(c)
    readme = (ROOT / 'README.md').read_text()
    assert want in readme, f'the README status line should read {want}'
    assert ('an interim estimate' in readme) == (c['n'] < c['planned'])



def test_readme_warm_start_line_quotes_the_warm_arm():
    """Once the warm-start arm is complete, the README quotes its AbsRel answer and its decision rule's ratio as the report
    gives them."""
    rep = json.loads((RESULTS / 'report' / 'report.json').read_text())
    arm = next(a for a in rep['arms'] if a['name'] == 'warm_start')
    c = next(c for c in arm['comparisons'] if c['key'] == 'abs_rel')
    if c['n'] < c['planned']: return
    want, readme = readme_quote(c), (ROOT / 'README.md').read_text()
    assert want in readme, f"the README's warm-start line should read {want}"
    assert f"Holm p = {c['p_holm']:.2f}" in readme and f"{arm['spread']['ratio']:.2f}x" in readme


def test_the_plan_as_reported_states_the_updates_the_code_makes():
    """Where the plan, as the report shows it (the registered text with its errata), says how many of a run's steps update
    each network of `full` ("N of the M updates"), N and M are what `study.updates_per_network` counts for `full` in the
    setting it describes: the protocol table the primary arm's, an arm's question that arm's."""
    from depthpose_nb import study
    plan = ledger.read_plan(RESULTS / 'plan.json')
    shown = study_report.corrected_plan(plan)
    arm = {a['name']: a for a in shown['arms']}
    texts = [(arm['primary']['setting'], p['here']) for p in shown['protocol']] + [(a['setting'], a['question']) for a in shown['arms']]
    claims = [(setting, int(n.replace(',', '')), int(m.replace(',', ''))) for setting, t in texts
              for n, m in re.findall(r'(\d[\d,]*) of (?:the |its )?(\d[\d,]*) updates', t)]
    assert {s for s, _, _ in claims} >= {'main', 'long'}, 'the plan no longer says how many updates full gives each network'
    for setting, n, m in claims:
        cfg = ledger.cell_config(plan, dict(setting=setting, row='full', seed=0))
        made = (study.updates_per_network(cfg), cfg.epochs * cfg.steps_per_epoch)
        assert made == (dict(depth=n, pose=n), m), f"the plan says {n} of {m} updates ({setting}); the code makes {made}"
    u = {s: study.updates_per_network(ledger.cell_config(plan, dict(setting=s, row='full', seed=0)))['depth'] for s in plan['settings']}
    assert f"{u['warm']} in the warm setting" in next(p['here'] for p in shown['protocol'] if p['what'] == 'alternation')
    assert f", {u['main']} of 550 in the main one)" in arm['budget']['question']


def test_the_plan_as_reported_states_the_pairs_the_report_computes():
    """The 'cannot' prose (as corrected) quotes what the primary arm measured: the sd of Δ AbsRel, the pairs the paper's Δ
    needs, the paper's Δ at our baseline's mean."""
    plan = study_report.corrected_plan(ledger.read_plan(RESULTS / 'plan.json'))
    rep = json.loads((RESULTS / 'report' / 'report.json').read_text())
    c = next(c for c in next(a for a in rep['arms'] if a['name'] == 'primary')['comparisons'] if c['key'] == 'abs_rel')
    assert c['n'] == c['planned']
    for want in (f"(sd {c['test']['sd']:.3f} at n = {c['n']}) that needs {c['pairs_for_paper']} pairs at 80 % power",
                 f"({c['paper_delta']:+.4f} at our baseline's measured mean, {c['base_mean']:.3f})"):
        assert any(want in t for t in plan['prose']['cannot']), want


def test_the_budget_prose_as_reported_states_the_primary_points_the_report_computes():
    """The budget prose (as corrected) says how many of the primary arm's pairs give each of its points: the planned n of
    the report's comparisons at 220 and 550 steps from the primary arm's records (the imported take-off runs have no
    220-step test)."""
    prose = study_report.corrected_plan(ledger.read_plan(RESULTS / 'plan.json'))['prose']['budget']
    rep = json.loads((RESULTS / 'report' / 'report.json').read_text())
    pts = [c for c in next(a for a in rep['arms'] if a['name'] == 'budget')['comparisons'] if c.get('note')]
    assert [c['step'] for c in pts] == [220, 550], pts
    for c in pts: assert f"{c['planned']} at {c['step']} steps" in prose, (c['planned'], c['step'], prose)

RERUN_SAME = ('cell', 'config', 'curve', 'final', 'final_full', 'fingerprint', 'losses', 'steps', 'study', 'updates', 'init')


def test_a_rerun_cell_reproduces_its_ledger_record():
    """results/reruns/ holds records of ledger cells trained again in another checkout (a file their runs left, such as the
    warm start's checkpoint, was lost with a machine); each is sealed like a record, and its numbers (config, every logged
    loss, the learning curve, the final and whole-test metrics) are its ledger record's, value for value: the training is
    deterministic at one fingerprint. Only where and when it ran (commit, finished, timings) may differ."""
    reruns = sorted((RESULTS / 'reruns').rglob('*.json'))
    assert reruns, 'results/reruns/ is empty'
    ledgered = {ledger.cell_id(r['cell']): r for r in ledger.read_ledger(RESULTS)}
    for f in reruns:
        again = ledger.read_record(f)
        first = ledgered[ledger.cell_id(again['cell'])]
        differs = [k for k in RERUN_SAME if again.get(k) != first.get(k)]
        assert not differs, f'{f}: {differs} differ from the ledger record of {ledger.cell_id(first["cell"])}'
        assert again['commit'] != first['commit'] or again['finished'] != first['finished'], f'{f} is the ledger record itself'


def test_the_warm_prose_names_every_checkpoint_the_warm_records_start_from():
    """The plan's warm-start prose, as the report shows it (with its errata), names the SHA-256 of each checkpoint that a
    warm record was fine-tuned from (by its first 12 digits), and each of those checkpoints is the warm start's cell."""
    plan = ledger.read_plan(RESULTS / 'plan.json')
    prose = study_report.corrected_plan(plan)['prose']['warm_start']
    warm = [r for r in ledger.read_ledger(RESULTS) if r['cell']['setting'] == 'warm']
    assert warm and all(ledger.cell_id(r['init']['cell']) == ledger.cell_id(plan['warm_start']) for r in warm)
    unnamed = sorted({r['init']['sha256'][:12] for r in warm} - set(re.findall(r'[0-9a-f]{12}', prose)))
    assert not unnamed, f"warm records start from checkpoints {unnamed} that the plan's warm-start prose does not name"


def test_the_prefix_tolerance_stands_above_what_the_test_code_alone_makes():
    """study_arms.PREFIX_TOL: two tests of one training agree within it. The committed main records show what the test
    code alone makes: on the same untrained networks (step 0, one seed) the runner's records made on one kind of CPU
    agree exactly, and the imported take-off runs (an earlier commit's test path) differ from them by at most the value
    53_study_arms states (7.9e-7), which the tolerance exceeds tenfold. The runner's records come from two kinds of CPU
    (53_study_arms: the benchmark renders, and the kernels round, differently on each): one seed's step-0 tests take at
    most two values, which differ by at most the 2.4e-6 that notebook states; records that name the same CPU agree."""
    from depthpose_nb import study_arms
    recs = [r for r in ledger.read_ledger(RESULTS) if r['cell']['setting'] == 'main']
    by_seed = {}
    for r in recs: by_seed.setdefault(r['cell']['seed'], []).append(r)
    runner, mixed, same_cpu, kinds = [], [], [], []
    for rs in by_seed.values():
        made = [r for r in rs if not r.get('imported')]
        pairs = [(a, b) for i, a in enumerate(made) for b in made[i + 1:]]
        runner += [d for a, b in pairs for *_, d in study_arms.curve_differences(a, b, [0])]
        same_cpu += [d for a, b in pairs if a.get('cpu') and a.get('cpu') == b.get('cpu')
                     for *_, d in study_arms.curve_differences(a, b, [0])]
        kinds.append(len({tuple(sorted((k, v) for k, v in r['curve'][0].items() if k != 'step')) for r in made}))
        mixed += [d for a in rs if a.get('imported') for b in made for *_, d in study_arms.curve_differences(a, b, [0])]
    assert runner and mixed and max(kinds) <= 2 and not any(same_cpu), (kinds, same_cpu and max(same_cpu))
    assert f'{max(runner):.1e}' == '2.4e-06', max(runner)
    assert f'{max(mixed):.1e}' == '7.9e-07', max(mixed)
    nb = (ROOT / 'nbs' / '53_study_arms.ipynb').read_text()
    assert 'up to 7.9e-7' in nb and study_arms.PREFIX_TOL >= 10 * max(mixed)
    assert 'ATE5 by 2.4e-6 at seed 7' in nb and study_arms.PREFIX_TOL >= 4 * max(runner)
