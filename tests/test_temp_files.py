"""A test session leaves nothing in the machine's temporary folder.

The notebooks and tests write run folders (checkpoints of a few hundred MB each), rendered datasets and exports
under `tempfile.gettempdir()`; tests/conftest.py points every process of the session (xdist workers and the
`nbdev_test` / papermill / torchrun subprocesses they start) at one folder of its own and removes it when the session
ends, so that repeated runs on a shared disk cannot fill it. This test runs a small pytest session with that conftest
on two workers and checks where its temporary files went and that none are left.
"""
import json, os, subprocess, sys, textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = '''
import json, os, subprocess, sys, tempfile
from pathlib import Path

def _note(name, path):
    Path(path, 'payload.bin').write_bytes(b'x' * 1024)
    with open(os.environ['PROBE_LOG'], 'a') as f: f.write(json.dumps([name, str(path)]) + '\\n')

def test_mkdtemp(): _note('mkdtemp', tempfile.mkdtemp(prefix='probe_'))
def test_tmp_path(tmp_path): _note('tmp_path', tmp_path)
def test_subprocess():
    out = subprocess.run([sys.executable, '-c', 'import tempfile; print(tempfile.mkdtemp(prefix="child_"))'],
                         capture_output=True, text=True, check=True).stdout.strip()
    _note('subprocess', out)
'''


def test_a_session_removes_its_temporary_files(tmp_path):
    probe = tmp_path / 'probe'; probe.mkdir()
    (probe / 'test_probe.py').write_text(textwrap.dedent(PROBE))
    log = tmp_path / 'probe.log'
    env = {k: v for k, v in os.environ.items() if k not in ('DOCS_OUT', 'PYTEST_XDIST_WORKER', 'PYTEST_CURRENT_TEST')}
    env.update(PROBE_LOG=str(log), PYTHONPATH=str(ROOT / 'tests'))
    res = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'conftest', '-n', '2', '-p', 'no:cacheprovider',
                          str(probe)], cwd=probe, env=env, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    made = dict(json.loads(l) for l in log.read_text().splitlines())
    assert sorted(made) == ['mkdtemp', 'subprocess', 'tmp_path'], made
    roots = {name: next((p for p in Path(path).parents if p.name.startswith('depthpose_tests_')), None)
             for name, path in made.items()}
    assert None not in roots.values(), f'a temporary folder outside the session folder: {made}'
    assert len(set(roots.values())) == 1, f'the workers used different session folders: {roots}'
    left = [path for path in made.values() if Path(path).exists()]
    assert not left, f'left behind after the session: {left}'
    assert not next(iter(roots.values())).exists()


def test_a_notebook_case_has_its_own_folder_removed_when_it_passes(tmp_path, monkeypatch):
    import tempfile, pytest
    from test_notebooks import case_folder, SHARED
    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path))          # the session's folder, as gettempdir() gives it
    with case_folder('01_x') as d:
        assert d.parent == tmp_path and d.name.startswith('01_x_')
        for s in SHARED: assert (d / s).is_symlink() and (d / s).resolve() == tmp_path / s
        (d / 'run').mkdir(); (d / SHARED[0] / 'kept.txt').write_text('rendered once for the session')
    assert not d.exists(), 'a passing case left its folder'
    assert (tmp_path / SHARED[0] / 'kept.txt').read_text() == 'rendered once for the session'   # the shared data stays
    with pytest.raises(AssertionError):
        with case_folder('02_y') as failed: (failed / 'log.txt').write_text('why it failed'); assert False
    assert (failed / 'log.txt').exists(), 'a failing case keeps its folder (until the session folder goes)'
