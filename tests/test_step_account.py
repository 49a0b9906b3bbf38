"""The library of benchmarks/step_account.py, benchmarks/conv_rates.py and benchmarks/monodepth2_step.py (`depthpose_nb.measure`): the roofline (the
bytes an op moves at least, the table), monodepth2's inputs (our batch in monodepth2's keys, K per scale) and the error
for a folder that is not a monodepth2 checkout."""
import json, pathlib, subprocess, sys
import pytest, torch
from depthpose_nb import measure

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_op_bytes_counts_inputs_and_the_largest_as_output():
    ob = measure.op_bytes
    assert ob('aten::add', [[2, 3], [2, 3], []]) == 4 * (6 + 6 + 6)          # a, b read; c written; the scalar alpha moves nothing
    assert ob('aten::mul', [[4, 1], [1, 5]]) == 4 * (4 + 5 + 5)               # a lower bound: the broadcast output (20) is larger
    assert ob('aten::cat', [[[2, 3], [4, 3]], []]) == 4 * (6 + 12 + 12)        # a list of tensors counts each
    for view in ('aten::view', 'aten::expand', 'aten::permute', 'aten::empty', 'aten::contiguous', 'aten::to'):
        assert ob(view, [[100, 100]]) == 0, view
    assert ob('aten::copy_', [[100, 100], [100, 100], []]) == 4 * 30000
    assert measure.family('aten::convolution_backward') == 'convolution'
    assert measure.family('aten::copy_') == 'copies and layout'


def test_roofline_table():
    row = dict(preset='baseline', step='joint', profile_share={'convolution': 0.6, 'elementwise': 0.39, 'other': 0.01},
               roofline={'convolution': dict(seconds=0.6, gflop=30., gbytes=1., gflop_per_s=50., gbytes_per_s=1 / 0.6),
                         'elementwise': dict(seconds=0.39, gflop=0., gbytes=3.9, gflop_per_s=0., gbytes_per_s=10.),
                         'other': dict(seconds=0.01, gflop=0., gbytes=0., gflop_per_s=0., gbytes_per_s=0.)})
    res = dict(peak_gflop_per_s=100., bandwidth_gbytes_per_s={'4.0': 40., '64.0': 20.}, rows=[row])
    md = '\n'.join(measure.roofline_markdown(res))
    assert '40.0 GB/s at 4 MiB, 20.0 GB/s at 64 MiB' in md
    assert '| baseline | joint | convolution | 60 % | 0.600 | 30.0 | 50.0 | 50 % | 1.00 | 1.7 | 4 % | 8 % |' in md
    assert '| baseline | joint | elementwise | 39 % | 0.390 | 0.0 | 0.0 | 0 % | 3.90 | 10.0 | 25 % | 50 % |' in md
    assert '| other |' not in md                                             # under 2 % of the step
    assert measure.roofline_markdown(dict(rows=[])) == []


def test_monodepth2_inputs():
    B, H, W = 2, 8, 16
    imgs = torch.rand(B, 3, 3, H, W)
    K = torch.tensor([[10., 0, 8], [0, 12., 4], [0, 0, 1]]).expand(B, 3, 3)
    out = measure.monodepth2_inputs(dict(images=imgs, images_aug=1 - imgs, K=K))
    for j, i in enumerate((0, -1, 1)):
        assert torch.equal(out['color', i, 0], imgs[:, j]) and torch.equal(out['color_aug', i, 0], 1 - imgs[:, j])
        # scale 2: the mean of each 4x4 block
        blocks = imgs[:, j].reshape(B, 3, H // 4, 4, W // 4, 4).mean((3, 5))
        torch.testing.assert_close(out['color', i, 2], blocks)
    torch.testing.assert_close(out['K', 1][0], torch.tensor([[5., 0, 4, 0], [0, 6., 2, 0], [0, 0, 1, 0], [0, 0, 0, 1]]))
    torch.testing.assert_close(out['K', 3][1, :2, :3], K[0, :2] / 8)
    for s in range(4): torch.testing.assert_close(out['inv_K', s] @ out['K', s], torch.eye(4).expand(B, 4, 4))


def test_monodepth2_folder_must_be_a_checkout(tmp_path):
    with pytest.raises(SystemExit, match='no trainer.py there; give a checkout of https://github.com/nianticlabs/monodepth2'):
        measure.import_monodepth2(tmp_path, None)


@pytest.mark.parametrize('name', ['step_account_640', 'step_account_320'])
def test_a_committed_step_account_is_what_its_json_renders(name):
    "The committed tables (the bound included) are the library's rendering of the committed measurement beside them."
    res = json.loads((ROOT / 'results' / 'benchmarks' / f'{name}.json').read_text())
    assert (ROOT / 'results' / 'benchmarks' / f'{name}.md').read_text() == measure.account_markdown(res), \
        f'run .venv/bin/python benchmarks/step_account.py --render results/benchmarks/{name}.json'


def test_render_writes_the_tables_again_and_names_a_missing_file(tmp_path):
    src = ROOT / 'results' / 'benchmarks' / 'step_account_320.json'
    (tmp_path / 'a.json').write_bytes(src.read_bytes())
    run = lambda *a: subprocess.run([sys.executable, str(ROOT / 'benchmarks' / 'step_account.py'), *a], capture_output=True,
                                    text=True, cwd=tmp_path, timeout=120, env={'OMP_NUM_THREADS': '1', 'PATH': '/usr/bin:/bin'})
    r = run('--render', 'a.json')
    assert r.returncode == 0, r.stderr
    assert (tmp_path / 'a.md').read_text() == (ROOT / 'results' / 'benchmarks' / 'step_account_320.md').read_text()
    r = run('--render', 'missing.json')
    assert r.returncode == 2 and 'missing.json: no such file' in r.stderr and not (tmp_path / 'missing.md').exists(), r.stderr


def test_conv_rates_checks_its_account_before_measuring(tmp_path):
    "benchmarks/conv_rates.py --account: a missing file and an account of another size each stop it with what to do, at once."
    run = lambda *a: subprocess.run([sys.executable, str(ROOT / 'benchmarks' / 'conv_rates.py'), *a], capture_output=True,
                                    text=True, cwd=tmp_path, timeout=120, env={'OMP_NUM_THREADS': '1', 'PATH': '/usr/bin:/bin'})
    r = run('--account', 'missing.json')
    assert r.returncode == 1 and 'missing.json: no such file; write one with benchmarks/step_account.py' in r.stderr, r.stderr
    (tmp_path / 'a.json').write_bytes((ROOT / 'results' / 'benchmarks' / 'step_account_320.json').read_bytes())
    r = run('--account', 'a.json', '--height', '192', '--width', '640', '--data-path', str(tmp_path / 'none'))
    assert r.returncode == 1 and 'measured height, width, batch (96, 320, 4); this run is (192, 640, 4)' in r.stderr, r.stderr
    assert not (tmp_path / 'none').exists() and not (tmp_path / 'runs').exists()     # nothing rendered, nothing written
