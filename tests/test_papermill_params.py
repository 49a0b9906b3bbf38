"""papermill `-p` values must reach the tagged `parameters` cell of nbs/train.ipynb (nbdev_clean must not strip the tag),
and bad parameters must fail with a message listing what is valid."""
import ast, dataclasses, json, subprocess, sys
from pathlib import Path
import nbformat, pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
NB = ROOT / 'nbs' / 'train.ipynb'

def test_parameters_cell_is_tagged():
    nb = nbformat.read(NB, as_version=4)
    tagged = [c for c in nb.cells if 'parameters' in c.metadata.get('tags', [])]
    assert len(tagged) == 1, 'train.ipynb needs exactly one cell tagged "parameters"'
    assert 'ablation =' in tagged[0].source and 'smoke =' in tagged[0].source

def parameters_cell_values() -> dict:
    "The tagged parameters cell of train.ipynb as a dict (it is plain assignments of literals)."
    nb = nbformat.read(NB, as_version=4)
    cell = next(c for c in nb.cells if 'parameters' in c.metadata.get('tags', []))
    tree = ast.parse(cell.source)
    return {n.targets[0].id: ast.literal_eval(n.value) for n in tree.body if isinstance(n, ast.Assign)}

def test_every_config_field_is_a_parameter():
    "one parameter per TrainConfig field, and the notebook's defaults are TrainConfig's (fails when a field is added)"
    from depthpose_nb import config
    values = parameters_cell_values()
    fields = [f.name for f in dataclasses.fields(config.TrainConfig)]
    assert sorted(values) == sorted(fields), (set(fields) - set(values), set(values) - set(fields))
    assert config.config_from_params(values) == config.TrainConfig()

def run_pm(tmp_path, *params):
    args = [str(BIN / 'papermill'), str(NB), str(tmp_path / 'out.ipynb'), '--cwd', str(ROOT), '-k', 'python3']
    for k, v in params: args += ['-p', k, str(v)]
    return subprocess.run(args, capture_output=True, text=True, cwd=ROOT)

def test_p_values_reach_the_run(tmp_path):
    out = tmp_path / 'run'
    r = run_pm(tmp_path, ('smoke', True), ('ablation', 'l3d_log'), ('seed', 7), ('out_dir', out), ('pose_net', 'resnet'),
               ('data_path', tmp_path / 'data' / 'synthetic'))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    cfg = json.loads((out / 'config.json').read_text())
    assert cfg['config']['ablation'] == 'l3d_log' and cfg['config']['seed'] == 7 and cfg['config']['smoke'] is True
    assert cfg['config']['pose_net'] == 'resnet'                  # a field that only the full parameter list reaches
    assert cfg['ablation']['terms']['l3d'] == 'log' and cfg['ablation']['terms']['ep'] is False
    m = json.loads((out / 'metrics.json').read_text())
    assert 'abs_rel' in m['final']['mean']
    # what a new user sees: no warning in the executed notebook (e.g. tqdm's "IProgress not found" without ipywidgets)
    cells = json.loads((tmp_path / 'out.ipynb').read_text())['cells']
    warned = [''.join(o['text'])[:200] for c in cells for o in c.get('outputs', [])
              if o.get('name') == 'stderr' and 'Warning' in ''.join(o['text'])]
    assert not warned, warned

def test_unknown_ablation_fails_and_lists_valid(tmp_path):
    r = run_pm(tmp_path, ('smoke', True), ('ablation', 'no_such_row'), ('out_dir', tmp_path / 'run'))
    assert r.returncode != 0
    text = r.stdout + r.stderr
    assert 'no_such_row' in text and 'l3d_log_ep_lr_sub' in text


def test_papermill_parses_every_parameter():
    "papermill's own parser of the parameters cell sees every TrainConfig field (a comment it cannot parse hides a field)"
    import papermill
    from depthpose_nb import config
    seen = papermill.inspect_notebook(str(NB))
    fields = [f.name for f in dataclasses.fields(config.TrainConfig)]
    assert sorted(seen) == sorted(fields), sorted(set(fields) - set(seen))


def test_a_misspelt_parameter_fails_naming_the_closest(tmp_path):
    r = run_pm(tmp_path, ('heigth', 128), ('smoke', True), ('out_dir', tmp_path / 'run'))
    assert r.returncode != 0
    assert "unknown setting 'heigth'; did you mean 'height'?" in r.stderr + r.stdout, r.stderr[-3000:]
    assert not (tmp_path / 'run').exists()                                   # before any work
