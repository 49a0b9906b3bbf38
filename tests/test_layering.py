"""The module layers, read from the source with `ast`: the package's import graph has no cycle, no module imports a
package module inside a function (where an import hides a dependency, or a cycle), no library module imports a command
line module, and configuration and checkpoints import no training code. Also: which notebook imports a later one, and
that no function is longer than MAX_FUNCTION_LINES."""
import ast, json, re, subprocess, sys
from pathlib import Path
import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / 'depthpose_nb'
CLI_MODULES = {'evaluate', 'predict', 'export', 'launch', 'study_cli'}      # console scripts over the library: nothing imports them


def module_files(pkg: Path = PKG) -> dict:
    """{module: path} of every module of the package and of its subpackages, named by its dotted path under the package:
    'data' for data.py, 'synthetic' for synthetic/__init__.py, 'synthetic.render' for synthetic/render.py (the
    package's own __init__ and _modidx are left out)."""
    out = {}
    for p in sorted(pkg.rglob('*.py')):
        parts = p.relative_to(pkg).with_suffix('').parts
        if parts[-1] == '__init__': parts = parts[:-1]
        if parts and parts != ('_modidx',): out['.'.join(parts)] = p
    return out


MODULES = sorted(module_files())


def resolve(target: str, names: list, modules=MODULES) -> list:
    """The modules that importing `names` from `target` (a dotted path under the package, '' for the package itself)
    loads: each `target.name` that is a module, else the longest prefix of `target` that is one, else '__init__'."""
    subs = [f'{target}.{n}'.lstrip('.') for n in names]
    if any(s in modules for s in subs): return [s for s in subs if s in modules]
    parts = target.split('.') if target else []
    while parts and '.'.join(parts) not in modules: parts.pop()
    return ['.'.join(parts) if parts else (target or '__init__')]


def package_imports(node, modules=MODULES, package: str = '') -> list:
    """The package modules an `import` / `from ... import` statement `node` names (relative or absolute), as dotted paths
    under the package; `package`: the package of the importing module ('' for depthpose_nb, 'synthetic' for the modules
    of synthetic/ and for synthetic/__init__.py itself), where its relative imports start."""
    if isinstance(node, ast.Import):
        return [m for a in node.names if a.name.startswith('depthpose_nb.')
                for m in resolve(a.name.split('.', 1)[1], [], modules)] + \
               ['__init__' for a in node.names if a.name == 'depthpose_nb']
    if not isinstance(node, ast.ImportFrom): return []
    absolute = node.module and (node.module == 'depthpose_nb' or node.module.startswith('depthpose_nb.'))
    if not (absolute or node.level): return []
    if absolute: target = node.module.partition('.')[2]
    else:
        base = package.split('.') if package else []
        if node.level > 1: base = base[:len(base) - (node.level - 1)]
        target = '.'.join(base + ([node.module] if node.module else []))
    return resolve(target, [a.name for a in node.names], modules)


def package_of(module: str, path: Path) -> str:
    "The package whose relative imports `module` (at `path`) makes: itself for a subpackage's __init__.py, else its parent."
    return module if path.name == '__init__.py' else module.rpartition('.')[0]


def imports_of(path: Path, modules=MODULES, package: str = '') -> tuple:
    "(modules imported at module level, [(function, line, modules)] imported inside a function or class body)."
    tree = ast.parse(path.read_text())
    top = {m for n in tree.body for m in package_imports(n, modules, package)}
    inner = [(f.name, n.lineno, package_imports(n, modules, package)) for f in ast.walk(tree)
             if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
             for n in ast.walk(f) if package_imports(n, modules, package)]
    return top, inner


def module_graph(pkg: Path = PKG) -> dict:
    "{module: imports_of(its file)} of every module of the package `pkg` (see `module_files`)."
    files = module_files(pkg)
    return {m: imports_of(p, sorted(files), package_of(m, p)) for m, p in files.items()}


GRAPH = module_graph()


def loaded_by(module: str, imported: str) -> set:
    """What importing `imported` from `module` runs: `imported` and the __init__ of each package above it that `module`
    is not inside of (importing synthetic.render from datasets runs synthetic/__init__.py first; from synthetic.benchmark
    it does not, that package is already being imported)."""
    parts = imported.split('.')
    above = {'.'.join(parts[:i]) for i in range(1, len(parts))}
    inside = {module} | {'.'.join(module.split('.')[:i]) for i in range(1, module.count('.') + 1)}
    return {imported} | (above - inside)


def import_edges(graph: dict) -> dict:
    "{module: the package modules it runs when imported, at module level or inside a function} of a `module_graph`."
    return {m: {d for i in top | {d for _, _, ds in inner for d in ds} for d in loaded_by(m, i) if d in graph}
            for m, (top, inner) in graph.items()}


def find_cycle(graph: dict):
    "A cycle of `graph` ({node: set of nodes}) as a list [a, b, ..., a], or None."
    state, stack = {}, []
    def visit(n):
        state[n] = 'open'; stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 'open': return stack[stack.index(m):] + [m]
            if m not in state and (c := visit(m)): return c
        state[n] = 'done'; stack.pop()
    for n in sorted(graph):
        if n not in state and (c := visit(n)): return c


def test_find_cycle_finds_one():
    assert find_cycle({'a': {'b'}, 'b': {'c'}, 'c': {'a'}, 'd': set()}) == ['a', 'b', 'c', 'a']
    assert find_cycle({'a': {'b'}, 'b': set(), 'c': {'a', 'b'}}) is None
    assert package_imports(ast.parse('from . import kitti, os_helpers').body[0], ['kitti']) == ['kitti']
    assert package_imports(ast.parse('from depthpose_nb.data import x').body[0]) == ['data']
    assert package_imports(ast.parse('import depthpose_nb').body[0]) == ['__init__']
    assert package_imports(ast.parse('from .config import TrainConfig').body[0]) == ['config']


def test_subpackage_imports_resolve():
    "Relative imports start from the importing module's package; names are dotted paths under depthpose_nb."
    mods = ['data', 'kitti', 'sub', 'sub.a', 'sub.b']
    imp = lambda code, package='sub': package_imports(ast.parse(code).body[0], mods, package)
    assert imp('from .a import x') == ['sub.a'] and imp('from . import a, b') == ['sub.a', 'sub.b']
    assert imp('from ..data import x') == ['data'] and imp('from .. import kitti') == ['kitti']
    assert imp('from .a import x', package='') == ['a'] and imp('from . import sub', package='') == ['sub']
    assert imp('from depthpose_nb.sub.b import x') == ['sub.b'] and imp('from depthpose_nb.sub import x') == ['sub']
    assert imp('from depthpose_nb import sub') == ['sub'] and imp('import depthpose_nb.sub.a') == ['sub.a']
    assert loaded_by('data', 'sub.a') == {'sub', 'sub.a'} and loaded_by('sub.b', 'sub.a') == {'sub.a'}


def plant(root: Path, files: dict) -> Path:
    "A package `root/depthpose_nb` made of `files` ({relative path: source}); returns its folder."
    for rel, code in files.items():
        (root / 'depthpose_nb' / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / 'depthpose_nb' / rel).write_text(code)
    return root / 'depthpose_nb'


def test_the_checks_see_into_subpackages(tmp_path):
    """Planted: data imports sub.b, which runs sub/__init__.py, which imports sub.a, which imports data (a cycle only
    through the package's __init__); sub.a imports a command line module; sub.b imports a sibling inside a function."""
    pkg = plant(tmp_path, {'__init__.py': '', 'data.py': 'from .sub.b import y\n', 'evaluate.py': '',
                           'sub/__init__.py': 'from .a import x\n', 'sub/a.py': 'from .. import data\nfrom ..evaluate import main\n',
                           'sub/b.py': 'def f():\n    from .a import x\n'})
    graph = module_graph(pkg)
    assert sorted(graph) == ['data', 'evaluate', 'sub', 'sub.a', 'sub.b']
    assert find_cycle(import_edges(graph)) == ['data', 'sub', 'sub.a', 'data']
    assert inner_imports(graph) == {'sub.b': [('f', 2, ['sub.a'])]}
    assert cli_importers(graph) == {'sub.a': ['evaluate']}


def inner_imports(graph: dict) -> dict:
    "{module: [(function, line, modules)]} of the package imports made inside a function or class body."
    return {m: i for m, (_, i) in graph.items() if i}


def cli_importers(graph: dict) -> dict:
    "{library module: the command line modules it imports at module level}."
    return {m: sorted(top & CLI_MODULES) for m, (top, _) in graph.items() if m not in CLI_MODULES and top & CLI_MODULES}


def test_no_import_cycle():
    "Over every import, at module level or inside a function (which would only hide the cycle)."
    graph = import_edges(GRAPH)
    assert find_cycle(graph) is None, f"import cycle: {' -> '.join(find_cycle(graph))}"


def test_no_package_import_inside_a_function():
    inner = inner_imports(GRAPH)
    assert not inner, "package imports inside functions (move them to the top of the module): " + '; '.join(
        f"{m}:{line} {fn} imports {', '.join(mods)}" for m, i in inner.items() for fn, line, mods in i)


def test_no_library_module_imports_a_command_line_module():
    bad = cli_importers(GRAPH)
    assert not bad, f"library modules importing a command line module: {bad}"


def notebook_imports(nbs: Path = ROOT / 'nbs', modules=MODULES) -> dict:
    """{notebook: (the module it exports, the package modules any of its code cells imports)} of the numbered notebooks,
    modules named as in `module_files` (`#| default_exp synthetic.__init__` exports 'synthetic')."""
    out = {}
    for p in sorted(nbs.glob('[0-9]*.ipynb')):
        code = '\n'.join(''.join(c['source']) for c in json.loads(p.read_text())['cells'] if c['cell_type'] == 'code')
        mod = re.search(r'#\|\s*default_exp\s+([\w.]+)', code).group(1).removesuffix('.__init__')
        used = set()
        for line in code.splitlines():
            try: node = ast.parse(line.strip()).body
            except SyntaxError: continue
            for n in node: used |= set(package_imports(n, modules))
        out[p.name] = (mod, used - {mod, '__init__'})
    return out


def later_imports(nbs: dict) -> dict:
    "{notebook: the modules it imports that a later notebook of `nbs` (`notebook_imports`) exports}, where there are any."
    order = {mod: i for i, (mod, _) in enumerate(nbs.values())}
    later = {nb: sorted(u for u in used if order.get(u, -1) > order[mod]) for nb, (mod, used) in nbs.items()}
    return {nb: v for nb, v in later.items() if v}


def test_the_notebook_order_check_sees_subpackage_modules(tmp_path):
    "Planted: a notebook of a subpackage module importing the module of a later notebook, and the package's own notebook."
    def nb(name, code): (tmp_path / name).write_text(json.dumps(dict(cells=[dict(cell_type='code', source=code)])))
    nb('09_synthetic_textures.ipynb', '#| default_exp synthetic.textures\nfrom depthpose_nb.synthetic.render import render_frame')
    nb('14_synthetic_render.ipynb', '#| default_exp synthetic.render\nfrom depthpose_nb.synthetic.textures import get_atlas')
    nb('16_synthetic.ipynb', '#| default_exp synthetic.__init__\nfrom depthpose_nb.synthetic.render import kitti_K')
    nb('27_losses.ipynb', '#| default_exp losses\nfrom depthpose_nb import synthetic')
    found = notebook_imports(tmp_path, ['losses', 'synthetic', 'synthetic.render', 'synthetic.textures'])
    assert found['16_synthetic.ipynb'] == ('synthetic', {'synthetic.render'})
    assert later_imports(found) == {'09_synthetic_textures.ipynb': ['synthetic.render']}


def test_notebooks_import_only_earlier_ones():
    later = later_imports(notebook_imports())
    assert not later, later


@pytest.mark.parametrize('module', ['depthpose_nb.config', 'depthpose_nb.checkpoint', 'depthpose_nb.evaluate', 'depthpose_nb.report'])
def test_does_not_import_the_trainer(module):
    code = f"import sys, {module}; print('depthpose_nb.training' in sys.modules)"
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == 'False', f'{module} imports depthpose_nb.training'


MAX_FUNCTION_LINES = 60        # a longer function is split into named parts, each with its docstring (issue "A house one can live in")
MAX_MODULE_LINES = 525         # about 500: a longer module is two modules, one role each (the largest today: protocols, 520)


def long_functions(source: str, limit: int = MAX_FUNCTION_LINES) -> list:
    "[(name, first line, lines)] of every function of `source` (nested ones and methods included) longer than `limit` lines."
    return [(n.name, n.lineno, n.end_lineno - n.lineno + 1) for n in ast.walk(ast.parse(source))
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.end_lineno - n.lineno + 1 > limit]


def test_long_functions_finds_them():
    body = lambda n, pad='    ': ''.join(f'{pad}x{i} = {i}\n' for i in range(n))      # a function of n + 1 lines
    src = f"def short():\n{body(59)}\ndef long():\n{body(60)}\nclass C:\n    def m(self):\n{body(61, ' ' * 8)}"
    assert [(name, lines) for name, _, lines in long_functions(src)] == [('long', 61), ('m', 62)]
    nested = f"def outer():\n    def inner():\n{body(60, ' ' * 8)}    return inner\n"
    assert [(name, lines) for name, _, lines in long_functions(nested)] == [('outer', 63), ('inner', 61)]


def test_no_function_longer_than_the_limit():
    long = {m: long_functions(p.read_text()) for m, p in module_files().items()}
    assert not any(long.values()), f"functions over {MAX_FUNCTION_LINES} lines (split each into named parts): " + '; '.join(
        f"{m}.py:{line} {name} ({n} lines)" for m, fs in long.items() for name, line, n in fs)


def test_no_module_longer_than_the_limit():
    "Every module of the package (nbdev's generated index `_modidx` aside) stays under MAX_MODULE_LINES lines."
    long = {m: n for m, p in module_files().items() if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES}
    assert not long, f"modules over {MAX_MODULE_LINES} lines (split each by role into two): {long}"
