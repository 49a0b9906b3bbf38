"""papermill `-p` values must reach the run that nbs/train.ipynb starts, for every field of TrainConfig, which its tagged
`parameters` cell names (nbdev_clean must not strip the tag); bad parameters must fail with a message saying what is
valid."""
import ast, dataclasses, json, re, subprocess, sys, types
from pathlib import Path
import nbformat, pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
NB = ROOT / 'nbs' / 'train.ipynb'

def parameters_cell():
    nb = nbformat.read(NB, as_version=4)
    tagged = [c for c in nb.cells if 'parameters' in c.metadata.get('tags', [])]
    assert len(tagged) == 1, 'train.ipynb needs exactly one cell tagged "parameters"'
    return tagged[0]

def cell_names() -> list:
    "The names the parameters cell binds, in its order (annotated assignments `NAME: TYPE = None`)."
    return [n.target.id for n in ast.parse(parameters_cell().source).body if isinstance(n, ast.AnnAssign)]

def test_parameters_cell_is_tagged_and_generated():
    """the cell names every field of TrainConfig in its order (papermill warns "Passed unknown parameter" for a name it
    lacks), each None (TrainConfig's default), its text written from TrainConfig"""
    from depthpose_nb import config, launch
    names = cell_names()
    assert names == [f.name for f in dataclasses.fields(config.TrainConfig)], names
    assert parameters_cell().source == launch.parameters_cell(names), (
        "the parameters cell is not what launch.parameters_cell writes from TrainConfig: put "
        f"launch.parameters_cell({names!r}) in it")
    nb = nbformat.read(NB, as_version=4)
    assert 'depthpose-train --help' in nb.cells[0].source       # where a user finds the fields the cell does not name

def notebook_config(params: dict):
    """The configuration train.ipynb builds for papermill parameters `params`: its parameters cell, papermill's own
    injected cell and the cell that reads them, run in a plain namespace, then `config_from_params` as the notebook does."""
    import papermill.iorw, papermill.parameterize
    from depthpose_nb import config
    nb = papermill.parameterize.parameterize_notebook(papermill.iorw.load_notebook_node(str(NB)), params,
                                                      kernel_name='python3', language='python')
    i = next(i for i, c in enumerate(nb.cells) if 'injected-parameters' in c.metadata.get('tags', []))
    assert 'parameters' in nb.cells[i - 1].metadata.get('tags', [])
    shell = types.SimpleNamespace(user_ns_hidden={'In': [], 'Out': {}, 'get_ipython': None})
    ns = {'get_ipython': lambda: shell, 'In': [], 'Out': {}}
    for c in nb.cells[i - 1:i + 2]: exec(c.source, ns)
    assert '_params' in ns, 'the cell after the injected one reads the parameters into _params'
    return config.config_from_params(ns['_params'])

def other_value(f: dataclasses.Field):
    "A valid value of TrainConfig field `f` that is not its default, as papermill passes it (a list, not a tuple)."
    from depthpose_nb import config
    default = f.default_factory() if f.default is dataclasses.MISSING else f.default
    special = dict(ablation='baseline', device='cpu', policy='joint', height=128, width=384, num_scales=3, depth_layers=34,
                   frame_ids=[0, 1], train_sequences=['00'], test_sequences=['09'], weights_loss={'l3d': 0.01},
                   disp_init_depth=10.0)
    if f.name in special: return special[f.name]
    if f.name in config._CHOICES: return next(c for c in config._CHOICES[f.name] if c != default)
    return {'bool': lambda: not default, 'int': lambda: default + 1, 'float': lambda: default / 2}.get(
        f.type, lambda: (default or '') + 'x')()

def test_every_config_field_can_be_set_with_p():
    "each TrainConfig field, named in the parameters cell or not, reaches the run's config; no parameter: the defaults"
    from depthpose_nb import config
    assert notebook_config({}) == config.TrainConfig()
    for f in dataclasses.fields(config.TrainConfig):
        value = other_value(f)
        want = config.config_from_params({f.name: value})
        assert want != config.TrainConfig(), f.name
        assert notebook_config({f.name: value}) == want, f.name
    assert notebook_config({'weights': None, 'ablation': None}) == config.TrainConfig()   # None: TrainConfig's default

def test_an_unknown_name_is_no_silent_default():
    for name, said in [('heigth', "unknown setting 'heigth'; did you mean 'height'?"), ('np', "unknown setting 'np'")]:
        with pytest.raises(ValueError, match=re.escape(said)): notebook_config({name: 128})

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
    assert cfg['config']['pose_net'] == 'resnet'
    assert 'unknown parameter' not in r.stderr, r.stderr[-2000:]   # papermill knows every name the run takes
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
    """papermill's own parser of the parameters cell (`papermill --help-notebook`) sees every name of the cell, with its
    description and default (a line it cannot parse hides a parameter)"""
    import papermill
    from depthpose_nb import config
    seen = papermill.inspect_notebook(str(NB))
    assert list(seen) == cell_names()
    docs = config.field_docs()
    for name, p in seen.items():
        assert p['default'] == 'None' and p['help'].startswith(docs[name]) and "(None: TrainConfig's default, " in p['help'], (name, p)


def test_a_misspelt_parameter_fails_naming_the_closest(tmp_path):
    r = run_pm(tmp_path, ('heigth', 128), ('smoke', True), ('out_dir', tmp_path / 'run'))
    assert r.returncode != 0
    assert "unknown setting 'heigth'; did you mean 'height'?" in r.stderr + r.stdout, r.stderr[-3000:]
    assert not (tmp_path / 'run').exists()                                   # before any work
