"""Every Table III preset trains in smoke mode and records the terms it ran with (issue: all nine presets run)."""
import json
import pytest
from depthpose_nb import training

@pytest.mark.parametrize('name', list(training.ABLATIONS))
def test_preset_smoke_run(name, tmp_path_factory):
    data = tmp_path_factory.getbasetemp() / 'data' / 'synthetic'          # shared tiny benchmark (rendered once)
    out = tmp_path_factory.mktemp(name)
    cfg = training.smoke_config(training.validate(dict(ablation=name, smoke=True, out_dir=str(out), data_path=str(data),
                                                       progress=False)))
    res = training.train(cfg)
    rec = json.loads((out / 'config.json').read_text())
    # what the Table III row's name says (written out here, independently of ABLATIONS)
    terms = rec['ablation']['terms']
    assert terms['l3d'] == ('plain' if name == 'l3d' else 'log' if name.startswith('l3d_log') or name == 'full' else None)
    assert terms['ep'] == (name == 'full' or '_ep' in name or name == 'ep')
    assert terms['lr'] == (name == 'full' or '_lr' in name) and terms['sub'] == (name == 'full' or name.endswith('_sub'))
    # the policy as observed: which networks each step trained (log.jsonl has every step in smoke mode)
    log = [json.loads(l) for l in (out / 'log.jsonl').read_text().splitlines()]
    w = cfg.warmup_steps
    assert [r['step'] for r in log] == list(range(1, cfg.steps_per_epoch + 1))
    assert [r['trained'] for r in log[:w]] == ['depth+pose'] * w                 # the warm-up trains both
    after = [r['trained'] for r in log[w:]]
    assert after == (['depth', 'pose', 'depth'] if name in ('baseline_alt', 'full') else ['depth+pose'] * 3), after
    trained = res['history'][-1]['train']                                   # per-epoch means of the terms computed
    ab = training.get_ablation(name)
    for term, on in (('l3d', ab.l3d is not None), ('ep', ab.ep), ('lr', ab.lr), ('sub', ab.sub)):
        assert (term in trained) == on, f'{name}: term {term} computed={term in trained}, expected {on}'
    # the evaluation saw the trained networks: their AbsRel differs from the untrained networks' (epoch 0)
    assert res['final']['mean']['abs_rel'] != res['history'][0]['test']['mean']['abs_rel']
