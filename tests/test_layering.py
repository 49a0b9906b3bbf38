"""The module layers, read from the source with `ast`: the package's import graph has no cycle, no module imports a
package module inside a function (where an import hides a dependency, or a cycle), no library module imports a command
line module, and configuration and checkpoints import no training code. Also: which notebook imports a later one, and
that no function is longer than MAX_FUNCTION_LINES."""
import ast, fnmatch, json, re, subprocess, sys
from pathlib import Path
import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / 'depthpose_nb'
CLI_MODULES = {'evaluate', 'predict', 'export', 'launch'}      # console scripts over the library: nothing imports them
MODULES = sorted(p.stem for p in PKG.glob('*.py') if p.stem not in ('__init__', '_modidx'))


def package_imports(node, modules=MODULES) -> list:
    "The package modules an `import` / `from ... import` statement `node` names (relative or absolute)."
    if isinstance(node, ast.Import):
        return [a.name.split('.')[1] for a in node.names if a.name.startswith('depthpose_nb.')] + \
               ['__init__' for a in node.names if a.name == 'depthpose_nb']
    if not isinstance(node, ast.ImportFrom): return []
    absolute = node.module and (node.module == 'depthpose_nb' or node.module.startswith('depthpose_nb.'))
    if not (absolute or node.level): return []
    sub = (node.module or '').split('.')[1 if absolute else 0:]
    if sub and sub[0]: return [sub[0]]
    return [a.name for a in node.names if a.name in modules] or ['__init__']


def imports_of(path: Path) -> tuple:
    "(modules imported at module level, [(function, line, modules)] imported inside a function or class body)."
    tree = ast.parse(path.read_text())
    top = {m for n in tree.body for m in package_imports(n)}
    inner = [(f.name, n.lineno, package_imports(n)) for f in ast.walk(tree) if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
             for n in ast.walk(f) if package_imports(n)]
    return top, inner


GRAPH = {m: imports_of(PKG / f'{m}.py') for m in MODULES}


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


def test_no_import_cycle():
    "Over every import, at module level or inside a function (which would only hide the cycle)."
    graph = {m: {d for d in top | {d for _, _, ds in inner for d in ds} if d in GRAPH} for m, (top, inner) in GRAPH.items()}
    assert find_cycle(graph) is None, f"import cycle: {' -> '.join(find_cycle(graph))}"


def test_no_package_import_inside_a_function():
    inner = {m: i for m, (_, i) in GRAPH.items() if i}
    assert not inner, "package imports inside functions (move them to the top of the module): " + '; '.join(
        f"{m}.py:{line} {fn} imports {', '.join(mods)}" for m, i in inner.items() for fn, line, mods in i)


def test_no_library_module_imports_a_command_line_module():
    bad = {m: sorted(top & CLI_MODULES) for m, (top, _) in GRAPH.items() if m not in CLI_MODULES and top & CLI_MODULES}
    assert not bad, f"library modules importing a command line module: {bad}"


def notebook_imports() -> dict:
    "{notebook: (the module it exports, the package modules any of its code cells imports)} of the numbered notebooks."
    out = {}
    for p in sorted((ROOT / 'nbs').glob('[0-9]*.ipynb')):
        code = '\n'.join(''.join(c['source']) for c in json.loads(p.read_text())['cells'] if c['cell_type'] == 'code')
        mod = re.search(r'#\|\s*default_exp\s+(\w+)', code).group(1)
        used = set()
        for line in code.splitlines():
            try: node = ast.parse(line.strip()).body
            except SyntaxError: continue
            for n in node: used |= set(package_imports(n))
        out[p.name] = (mod, used - {mod, '__init__'})
    return out


@pytest.mark.xfail(strict=True, reason='the notebooks are not yet ordered by layer (issue "A house one can live in")')
def test_notebooks_import_only_earlier_ones():
    nbs = notebook_imports()
    order = {mod: i for i, (mod, _) in enumerate(nbs.values())}
    later = {nb: sorted(u for u in used if order.get(u, -1) > order[mod]) for nb, (mod, used) in nbs.items()}
    assert not any(later.values()), {nb: v for nb, v in later.items() if v}


@pytest.mark.parametrize('module', ['depthpose_nb.config', 'depthpose_nb.checkpoint', 'depthpose_nb.evaluate', 'depthpose_nb.report'])
def test_does_not_import_the_trainer(module):
    code = f"import sys, {module}; print('depthpose_nb.training' in sys.modules)"
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == 'False', f'{module} imports depthpose_nb.training'


MAX_FUNCTION_LINES = 60        # a longer function is split into named parts, each with its docstring (issue "A house one can live in")
LONG_FUNCTIONS_ALLOWED = {     # module name pattern: why its functions may still be longer, for now
    'synthetic*': "the synthetic benchmark's renderer (synthetic.make_scene) is being split into named parts by a change "
                  "of its own; remove this entry with it",
}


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
    allowed = lambda m: any(fnmatch.fnmatch(m, pattern) for pattern in LONG_FUNCTIONS_ALLOWED)
    long = {m: long_functions((PKG / f'{m}.py').read_text()) for m in MODULES if not allowed(m)}
    assert not any(long.values()), f"functions over {MAX_FUNCTION_LINES} lines (split each into named parts): " + '; '.join(
        f"{m}.py:{line} {name} ({n} lines)" for m, fs in long.items() for name, line, n in fs)
