"""Shared pytest setup: run everything from the repository root with the project's venv tools.
With DOCS_OUT set, the session writes the offline site's index page (and its MathJax copy) once every notebook case
has rendered its page there (tests/test_notebooks.py): in the controlling process only, never in an xdist worker."""
import os, sys
from pathlib import Path
import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent  # the venv that runs pytest also has nbdev_test / papermill

@pytest.fixture(scope='session')
def repo_root(): return ROOT

@pytest.fixture(scope='session')
def venv_bin(): return BIN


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
