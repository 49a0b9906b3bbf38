"""Each notebook in nbs/ is one pytest case, executed by `nbdev_test` exactly as a developer runs it.

nbdev_test alone prints only "Success."; wrapping it gives CI a pytest summary line that counts notebooks.
Cells flagged `#| slow` or `#| cuda` (settings.ini `tst_flags`) are skipped, as with plain nbdev_test.
The case runs `docs/build_site.py --nb`: nbdev's own `nbdev_test` function on that one notebook, in a fresh process as
the command is (see build_site.run_notebook). With DOCS_OUT set (`make docs`, CI), the notebook it executed is also
rendered to DOCS_OUT/NAME.html without a second execution, and a page that does not render fails the case;
tests/conftest.py writes the site's index page once all notebooks have run.
"""
import os, subprocess, sys, time
from pathlib import Path
import pytest

ROOT = Path(__file__).resolve().parents[1]
SITE = ROOT / 'docs' / 'build_site.py'
NOTEBOOKS = sorted(p.relative_to(ROOT) for p in (ROOT / 'nbs').glob('*.ipynb') if not p.name.startswith('_'))


def run_case(nb, out=None):
    "nbdev_test on `nb` (and its page into `out`): the return code and everything it printed."
    res = subprocess.run([sys.executable, str(SITE), '--nb', str(nb)] + (['--out', str(out)] if out else []), cwd=ROOT,
                         capture_output=True, text=True, env={**os.environ, 'PYTHONWARNINGS': 'ignore'})
    return res.returncode, res.stdout + res.stderr


@pytest.mark.parametrize('nb', NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook(nb):
    t0 = time.time()
    out = os.environ.get('DOCS_OUT') and ROOT / os.environ['DOCS_OUT']
    rc, text = run_case(nb, out)
    print(f'{nb}: {time.time() - t0:.1f}s')
    assert rc != 2, f'{nb} passed nbdev_test but its page did not render:\n{text[-6000:]}'
    assert rc == 0 and 'Success' in text, f'nbdev_test failed for {nb}:\n{text[-6000:]}'
    if out: print(text.strip().splitlines()[-1])                      # "- Rendered ... in N s"
