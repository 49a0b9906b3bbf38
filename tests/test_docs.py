"""The equation table (nbs/index.ipynb, the docs' front page) names functions that exist and covers every equation
(1)-(16); the measured tables CONTRIBUTING.md cites name the commands that wrote them; prose lists what the code does."""
import importlib, re
from pathlib import Path
from depthpose_nb.ledger import BENCH_TABLES

ROOT = Path(__file__).resolve().parents[1]

def index_text() -> str:
    import json
    return '\n'.join(''.join(c['source']) for c in json.loads((ROOT / 'nbs' / 'index.ipynb').read_text())['cells'])

def table_rows():
    rows = {}
    for line in index_text().splitlines():
        m = re.match(r'^\| \((\d+)\) \|(.*)$', line)
        if m: rows[int(m.group(1))] = m.group(2)
    return rows

def test_every_equation_has_a_row():
    assert sorted(table_rows()) == list(range(1, 17))

def test_every_named_function_exists():
    missing = []
    for eq, row in table_rows().items():
        assert 'planned' not in row.lower(), f'Eq. ({eq}) is still planned'
        for mod, name in re.findall(r'`(\w+)\.(\w+)', row):
            m = importlib.import_module(f'depthpose_nb.{mod}')
            if not callable(getattr(m, name, None)): missing.append(f'({eq}) {mod}.{name}')
    assert not missing, f'nbs/index.ipynb names functions that do not exist: {missing}'

def test_notebooks_named_in_table_exist():
    for eq, row in table_rows().items():
        for nb in re.findall(r'`(\d\d_\w+)`', row):
            assert (ROOT / 'nbs' / f'{nb}.ipynb').exists(), f'Eq. ({eq}): nbs/{nb}.ipynb missing'

def test_index_lists_every_notebook():
    "nbs/index.ipynb's table names every notebook (numbered modules and jobs) with its module"
    import json
    text = ''.join(''.join(c['source']) for c in json.loads((ROOT / 'nbs' / 'index.ipynb').read_text())['cells'])
    rows = dict(re.findall(r'^\| (?:\*\*\w+\*\*)? ?\| `([\w]+)` \| `?([\w.-]+)`? \|', text, flags=re.M))   # | layer | notebook | module |
    nbs = sorted(p.stem for p in (ROOT / 'nbs').glob('*.ipynb') if p.stem != 'index' and not p.stem.startswith('_'))
    missing = [n for n in nbs if n not in rows]
    assert not missing, f'nbs/index.ipynb does not list {missing}'
    for nb, mod in rows.items():
        path = ROOT / 'depthpose_nb' / mod.replace('.', '/')          # a module or a subpackage (`synthetic.render`, `synthetic`)
        if re.match(r'\d\d_', nb): assert path.with_suffix('.py').exists() or (path / '__init__.py').exists(), f'{nb}: no module {mod}'

def test_results_table_commands_wrote_their_files():
    """Each row of CONTRIBUTING.md's table of measured files that gives a command for a `results/benchmarks/` file gives one
    that the file itself names (its "Written by" line, or the list of commands at its top): it cites what measured the
    table. A file's command may write `--out benchmarks/NAME`, the tables' folder when they were measured: the same command
    with `--out results/benchmarks/NAME` is the one the table gives."""
    rows = [l for l in (ROOT / 'CONTRIBUTING.md').read_text().splitlines() if re.match(rf'^\| `{BENCH_TABLES}/\w+\.md`', l)]
    assert len(rows) >= 5, f'CONTRIBUTING.md has no table of {BENCH_TABLES}/ files'
    assert not re.search(r'^\| `benchmarks/\w+\.md`', (ROOT / 'CONTRIBUTING.md').read_text(), flags=re.M), 'a table in benchmarks/'
    wrong = []
    for row in rows:
        name = re.match(rf'^\| `({BENCH_TABLES}/\w+\.md)`', row).group(1)
        command = re.search(r'`(\.venv/bin/python benchmarks/[^`]+)`', row.split('|')[3])
        if command is None: continue                   # "in the file"
        named = [c.replace('--out benchmarks/', f'--out {BENCH_TABLES}/')
                 for c in re.findall(r'`(\.venv/bin/python benchmarks/[^`]+)`', (ROOT / name).read_text())]
        if command.group(1) not in named: wrong.append(f'{name}: {command.group(1)}')
    assert not wrong, f'CONTRIBUTING.md cites commands that its files do not name (run them, or cite the file\'s command): {wrong}'


def test_runfolder_docs_name_every_setting_a_resume_may_change():
    "37_runfolder's prose lists the settings that may differ on resume: exactly `RESUME_MAY_DIFFER`, each one named."
    import json
    from depthpose_nb.runfolder import RESUME_MAY_DIFFER
    nb = json.loads((ROOT / 'nbs' / '37_runfolder.ipynb').read_text())
    prose = next(''.join(c['source']) for c in nb['cells'] if c['cell_type'] == 'markdown' and 'may differ' in ''.join(c['source']))
    listed = prose[prose.index('may differ'):].split('.')[0]
    missing = [f for f in RESUME_MAY_DIFFER if f'`{f}`' not in listed]
    assert not missing, f"37_runfolder's prose does not name {missing} among the settings a resume may change"
