"""Shared pytest setup: run everything from the repository root with the project's venv tools.
Every process of a session (the xdist workers and the nbdev_test / papermill / torchrun subprocesses they start) keeps
its temporary files in one folder, `depthpose_tests_*` under the machine's temporary folder, removed when the session
ends (DEPTHPOSE_KEEP_TMP=1 keeps it and says where): run folders with checkpoints, rendered datasets and exports are
hundreds of MB each, and a shared disk fills up if every run leaves them (tests/test_temp_files.py).
With DOCS_OUT set, the session writes the offline site's index page (and its MathJax copy) once every notebook case
has rendered its page there (tests/test_notebooks.py): in the controlling process only, never in an xdist worker."""
import os, shutil, sys, tempfile
from pathlib import Path
import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent  # the venv that runs pytest also has nbdev_test / papermill

@pytest.fixture(scope='session')
def repo_root(): return ROOT

@pytest.fixture(scope='session')
def venv_bin(): return BIN


def pytest_configure(config):
    "The session's temporary folder, made by the controlling process before its workers start (they inherit TMPDIR)."
    if hasattr(config, 'workerinput'): return
    root = tempfile.mkdtemp(prefix='depthpose_tests_')
    config._depthpose_tmp = (root, os.environ.get('TMPDIR'))
    os.environ['TMPDIR'] = root
    tempfile.tempdir = None                               # gettempdir() reads TMPDIR again


def pytest_unconfigure(config):
    "Remove the session's temporary folder (after every worker has stopped) and give the caller's TMPDIR back."
    if not hasattr(config, '_depthpose_tmp'): return
    root, before = config._depthpose_tmp
    if before is None: os.environ.pop('TMPDIR', None)
    else: os.environ['TMPDIR'] = before
    tempfile.tempdir = None
    if os.environ.get('DEPTHPOSE_KEEP_TMP'): print(f'the temporary files of this session are kept in {root}')
    else: shutil.rmtree(root, ignore_errors=True)


def pytest_sessionfinish(session, exitstatus):
    "The site's index page after all notebook pages (before pytest's summary, which a terminal reporter prints last)."
    if not os.environ.get('DOCS_OUT') or hasattr(session.config, 'workerinput'): return
    out = ROOT / os.environ['DOCS_OUT']
    if not any(out.glob('*.html')): return                # no notebook case ran in this session
    sys.path.insert(0, str(ROOT / 'docs'))
    try:
        import build_site
        build_site.write_index(out)
    except BaseException as e:                            # the site is part of what CI checks: fail the run, say why
        tr = session.config.pluginmanager.get_plugin('terminalreporter')
        if tr: tr.write_line(f'the site index in {out} was not written: {type(e).__name__}: {e}', red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
    finally: sys.path.remove(str(ROOT / 'docs'))
