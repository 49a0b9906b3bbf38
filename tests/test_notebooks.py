"""Each notebook in nbs/ is one pytest case, executed by `nbdev_test` exactly as a developer runs it.

nbdev_test alone prints only "Success."; wrapping it gives CI a pytest summary line that counts notebooks.
Cells flagged `#| slow` or `#| cuda` (settings.ini `tst_flags`) are skipped, as with plain nbdev_test.
"""
import os, subprocess, sys, time
from pathlib import Path
import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
NOTEBOOKS = sorted(p.relative_to(ROOT) for p in (ROOT / 'nbs').glob('*.ipynb') if not p.name.startswith('_'))

@pytest.mark.parametrize('nb', NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook(nb):
    t0 = time.time()
    res = subprocess.run([str(BIN / 'nbdev_test'), '--path', str(nb), '--do_print'], cwd=ROOT,
                         capture_output=True, text=True, env={**os.environ, 'PYTHONWARNINGS': 'ignore'})
    out = res.stdout + res.stderr
    print(f'{nb}: {time.time() - t0:.1f}s')
    assert res.returncode == 0 and 'Success' in out, f'nbdev_test failed for {nb}:\n{out[-6000:]}'
