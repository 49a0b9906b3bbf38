"""The dependency sets of settings.ini fit the code: every package the library imports is in a set (at module level: the
core set), the extras nest as settings.ini says (docs holds notebooks and export, dev holds them all), the runtime set pins
no exact version, the torch floor is the one .ci/torch_floor runs, and `make train` installs core + notebooks only."""
import ast, configparser, re, runpy, subprocess, sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DIST = {'cv2': 'opencv-python-headless', 'skimage': 'scikit-image', 'PIL': 'pillow'}   # import name -> distribution
DESIGN_CARD = ('torch', 'jupyterlab', 'nbdev', 'kornia', 'matplotlib', 'opencv-python-headless', 'papermill')


def settings():
    c = configparser.ConfigParser(delimiters=['=']); c.read(ROOT / 'settings.ini', encoding='utf-8')
    return c['DEFAULT']

def name(req: str) -> str:
    "The normalised distribution name of a requirement such as `torch>=2.5.1`."
    return re.sub(r'[-_.]+', '-', re.match(r'[A-Za-z0-9_.\-]+', req).group(0)).lower()

def sets() -> dict:
    "{'core': [...], extra: [...]} as setup.py builds them from settings.ini."
    g = runpy.run_path(str(ROOT / 'setup.py'), run_name='not_main')        # setup.py calls setuptools.setup only as __main__
    return {'core': settings()['requirements'].split(), **g['extras'](g['cfg'])}

def imports() -> dict:
    """{distribution: {'module': set of files importing it at module level, 'lazy': ... inside a function or class}} for
    every non-stdlib import of depthpose_nb/*.py and its subpackages' files (named by their path under depthpose_nb/, e.g.
    'synthetic/textures.py'; torch.utils.tensorboard counts as tensorboard)."""
    out = {}
    def visit(nodes, f, lazy):
        for n in nodes:
            mods = ([a.name for a in n.names] if isinstance(n, ast.Import) else
                    [n.module] if isinstance(n, ast.ImportFrom) and n.level == 0 and n.module else [])
            for m in mods:
                top = m.split('.')[0]
                if top in sys.stdlib_module_names or top == 'depthpose_nb': continue
                dist = 'tensorboard' if m.startswith('torch.utils.tensorboard') else DIST.get(top, top).lower()
                out.setdefault(dist, {'module': set(), 'lazy': set()})['lazy' if lazy else 'module'].add(f)
            inner = lazy or isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda))
            for field in ('body', 'orelse', 'finalbody', 'handlers'):
                if isinstance(getattr(n, field, None), list): visit(getattr(n, field), f, inner)
    pkg = ROOT / 'depthpose_nb'
    for p in sorted(pkg.rglob('*.py')): visit(ast.parse(p.read_text()).body, p.relative_to(pkg).as_posix(), False)
    return out


def test_the_import_walk_sees_what_it_must():
    found = imports()
    assert {'torch', 'numpy', 'opencv-python-headless', 'kornia'} <= {d for d, v in found.items() if v['module']}
    assert 'media.py' in found['av']['lazy'] and not found['av']['module']                  # the optional H.264 writer
    assert 'monitor.py' in found['tensorboard']['lazy'] and 'synthetic/textures.py' in found['scikit-image']['lazy']

def test_every_import_has_its_set():
    s = sets(); core = {name(r) for r in s['core']}; extra = {name(r) for k, v in s.items() if k != 'core' for r in v}
    at_import = {d: sorted(v['module']) for d, v in imports().items() if v['module'] and d not in core}
    assert not at_import, f'imported when the package is imported, but not in settings.ini requirements: {at_import}'
    nowhere = {d: sorted(v['lazy']) for d, v in imports().items() if d not in core | extra}
    assert not nowhere, f'imported by the library, but in no dependency set of settings.ini: {nowhere}'

def test_the_sets_nest():
    s = {k: {name(r) for r in v} for k, v in sets().items()}
    assert s['notebooks'] >= {'papermill', 'ipykernel'} and s['export'] >= {'onnx', 'onnxruntime', 'onnxscript'}
    assert s['video'] == {'av'} and 'django-static-mathjax' in s['docs']
    assert s['docs'] >= s['notebooks'] | s['export'] and s['dev'] >= s['docs'] | s['video'] | {'jupyterlab', 'pytest'}
    assert not s['core'] & (s['notebooks'] | s['docs']), 'the notebook tooling is not a runtime need'
    missing = [p for p in DESIGN_CARD if not any(p in v for v in s.values())]
    assert not missing, f'the design card lists {missing}'

def test_runtime_pins_no_exact_version_and_torch_has_its_floor():
    core = sets()['core']
    assert not [r for r in core if '==' in r], 'an exact pin at runtime needs a reason in settings.ini; use a floor'
    torch = next(r for r in core if name(r) == 'torch')
    assert re.fullmatch(r'torch>=[\d.]+', torch), f'{torch}: a floor, no upper bound (CI runs 2.13.0; see settings.ini)'
    floor = torch.split('>=')[1]
    script = (ROOT / '.ci' / 'torch_floor').read_text()
    assert f'TORCH=${{TORCH:-{floor}}}' in script, f'.ci/torch_floor does not run the floor settings.ini states ({floor})'
    kornia = next(r for r in core if name(r) == 'kornia').split('>=')[1]
    assert re.search(rf'KORNIA=\$\{{KORNIA:-{re.escape(kornia)}(\.0)?\}}', script), 'nor the kornia floor'

def test_make_train_installs_core_and_notebooks_only(tmp_path):
    "`make -n` (prints, runs nothing) for a fresh VENV: train installs `.[notebooks]`, test `.[dev]`, docs `.[docs]`."
    def plan(target):
        r = subprocess.run(['make', '-n', target, f'VENV={tmp_path / "v"}'], cwd=ROOT, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        return re.findall(r'pip install -q (?:.*?)-e "\.(\[\w+\])?"', r.stdout)
    assert plan('train') == ['[notebooks]']
    assert plan('test') == ['[notebooks]', '[dev]'] and plan('docs') == ['[notebooks]', '[docs]']
