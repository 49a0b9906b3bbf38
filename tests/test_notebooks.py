"""Each notebook in nbs/ is one pytest case, executed by `nbdev_test` exactly as a developer runs it.

nbdev_test alone prints only "Success."; wrapping it gives CI a pytest summary line that counts notebooks.
Cells flagged `#| slow` or `#| cuda` (settings.ini `tst_flags`) are skipped, as with plain nbdev_test.
The case runs `docs/build_site.py --nb`: nbdev's own `nbdev_test` function on that one notebook, in a fresh process as
the command is (see build_site.run_notebook). With DOCS_OUT set (`make docs`, CI), the notebook it executed is also
rendered to DOCS_OUT/NAME.html without a second execution, and a page that does not render fails the case;
tests/conftest.py writes the site's index page once all notebooks have run.
Each case runs with a temporary folder of its own (TMPDIR, inside the session's: tests/conftest.py), removed when the
case passes, so that the session's disk use peaks at a few notebooks' run folders rather than the sum of all; the
rendered smoke benchmark that notebooks share (`depthpose_nb_data` in the temporary folder) is one folder of the
session, linked into each case's folder.
"""
import contextlib, os, shutil, subprocess, sys, tempfile, time
from pathlib import Path
import pytest

ROOT = Path(__file__).resolve().parents[1]
SITE = ROOT / 'docs' / 'build_site.py'
NOTEBOOKS = sorted(p.relative_to(ROOT) for p in (ROOT / 'nbs').glob('*.ipynb') if not p.name.startswith('_'))


SHARED = ('depthpose_nb_data',)   # what notebooks keep in the temporary folder for each other (the smoke benchmark)


@contextlib.contextmanager
def case_folder(name: str):
    """A temporary folder for one case (under `tempfile.gettempdir()`), with the session's `SHARED` folders linked in;
    removed when the block ends without an exception, kept (until the session's folder goes) when it fails."""
    tmp = Path(tempfile.mkdtemp(prefix=f'{name}_'))
    for s in SHARED:
        (Path(tempfile.gettempdir()) / s).mkdir(exist_ok=True)
        (tmp / s).symlink_to(Path(tempfile.gettempdir()) / s, target_is_directory=True)
    yield tmp
    shutil.rmtree(tmp, ignore_errors=True)              # the links go, not what they point to


def run_case(nb, out=None, tmp=None):
    "nbdev_test on `nb` (and its page into `out`), with TMPDIR `tmp` if given: the return code and everything it printed."
    env = {**os.environ, 'PYTHONWARNINGS': 'ignore', **({'TMPDIR': str(tmp)} if tmp else {})}
    res = subprocess.run([sys.executable, str(SITE), '--nb', str(nb)] + (['--out', str(out)] if out else []), cwd=ROOT,
                         capture_output=True, text=True, env=env)
    return res.returncode, res.stdout + res.stderr


@pytest.mark.parametrize('nb', NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook(nb):
    t0 = time.time()
    out = os.environ.get('DOCS_OUT') and ROOT / os.environ['DOCS_OUT']
    with case_folder(nb.stem) as tmp:
        rc, text = run_case(nb, out, tmp)
        print(f'{nb}: {time.time() - t0:.1f}s')
        assert rc != 2, f'{nb} passed nbdev_test but its page did not render:\n{text[-6000:]}'
        assert rc == 0 and 'Success' in text, f'nbdev_test failed for {nb}:\n{text[-6000:]}'
    if out: print(text.strip().splitlines()[-1])                      # "- Rendered ... in N s"
