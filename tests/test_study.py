"""The study job as users run it (`make study SMOKE=1` = papermill nbs/study.ipynb -p smoke True): a one-cell-per-row plan
at smoke size in a temporary ledger, trained cell by cell into sealed records, and the report rendered from them alone."""
import json, re, subprocess
from pathlib import Path


def test_smoke_study_fills_its_plan_and_renders_from_the_ledger(tmp_path, repo_root, venv_bin):
    out = tmp_path / 'study.ipynb'
    cmd = [str(venv_bin / 'papermill'), str(repo_root / 'nbs' / 'study.ipynb'), str(out), '-p', 'smoke', 'True', '--cwd', str(repo_root)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1500)
    assert r.returncode == 0, r.stderr[-3000:]
    text = out.read_text()
    ledger_dir = Path(re.search(r'(/\S*depthpose_smoke_ledger_\w+)', text).group(1))
    recs = sorted(ledger_dir.glob('records/smoke/*.json'))
    assert [p.name.split('__')[0] for p in recs] == ['baseline', 'full']
    page = (ledger_dir / 'report' / 'report.html').read_text()
    assert '1 of 1 planned seed pairs so far' in page                  # one pair: no interval yet, and the page says so
    assert not re.search(r'''(src|href)=["']?(https?:)?//''', page) and '<script' not in page
    rep = json.loads((ledger_dir / 'report' / 'report.json').read_text())
    assert rep['records']['filling'] == 2 and not rep['stale']
