"""The smoke study through the job users run (`make report SMOKE=1` = papermill nbs/study.ipynb -p smoke True): two rows,
two seeds, each through the one training path; the HTML report must be self-contained and give every row an interval."""
import json, re, subprocess


def test_smoke_study_writes_a_self_contained_report(tmp_path, repo_root, venv_bin):
    study_dir, data = tmp_path / 'study', tmp_path / 'data' / 'synthetic'
    cmd = [str(venv_bin / 'papermill'), str(repo_root / 'nbs' / 'study.ipynb'), str(tmp_path / 'study.ipynb'), '-p', 'smoke', 'True',
           '-p', 'study_dir', str(study_dir), '-p', 'data_path', str(data), '--cwd', str(repo_root)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1500)
    assert r.returncode == 0, r.stderr[-3000:]
    rep = json.loads((study_dir / 'report.json').read_text())
    assert [(x['row'], x['seed'], x['status']) for x in rep['runs']] == [
        ('baseline', 0, 'ok'), ('baseline', 1, 'ok'), ('full', 0, 'ok'), ('full', 1, 'ok')]
    page = (study_dir / 'report.html').read_text()
    for row in ('baseline', 'full'): assert f'<td>{row}</td>' in page
    table3 = page.split('<table>')[1].split('</table>')[0]
    for row in ('baseline', 'full'):                                  # AbsRel, SqRel, RMSE, d1 of each row: mean ± interval
        cells = re.search(rf'<tr><td>{row}</td>(.*?)</tr>', table3).group(1)
        assert cells.count('±') >= 4, cells
    assert page.count('data:image/png;base64,') == 3                  # AbsRel curve, depth maps, trajectories
    for section in ('Table III analog', 'Table II analog', 'Moving objects', 'Findings', 'Cost', 'How to reproduce'):
        assert section in page, section
    for run in rep['runs']:                                           # every run: whole-test numbers and a take-off decision
        assert run['untrained_abs_rel'] > 0 and run['metrics']['moving_abs_rel'] is not None and set(run['per_sequence']) == {'09', '10'}
        assert run['took_off'] == (run['metrics']['abs_rel'] < rep['takeoff'] * run['untrained_abs_rel'])
    assert not re.search(r'''(src|href)=["']?(https?:)?//''', page) and '<script' not in page and '@import' not in page
    # a rerun skips the finished runs and writes the same tables
    r2 = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r2.returncode == 0, r2.stderr[-3000:]
    again = json.loads((study_dir / 'report.json').read_text())
    assert again['summary'] == rep['summary']
