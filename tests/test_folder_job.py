"""The main job on your own videos: `papermill nbs/train.ipynb -p dataset folder -p data_path DIR` in smoke mode trains on
two short videos that the test writes, holds out a third, and reports what needs no ground truth."""
import json, subprocess, sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

def test_train_job_on_a_folder_of_videos(tmp_path):
    from depthpose_nb.fixtures import write_test_video
    data = tmp_path / 'videos'; data.mkdir()
    write_test_video(data / 'drive_a.mp4', 12, seed=1)
    write_test_video(data / 'drive_b.avi', 10, still=(4, 5), seed=2)
    write_test_video(data / 'held_out.mp4', 8, seed=3)
    out = tmp_path / 'run'
    args = [str(BIN / 'papermill'), str(ROOT / 'nbs' / 'train.ipynb'), str(tmp_path / 'out.ipynb'), '--cwd', str(ROOT),
            '-k', 'python3', '-p', 'dataset', 'folder', '-p', 'data_path', str(data), '-p', 'smoke', 'True',
            '-p', 'out_dir', str(out), '-p', 'intrinsics', '120,115,80,48', '-y', 'test_sequences: [held_out]']
    r = subprocess.run(args, capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    man = json.loads((data / 'depthpose_frames' / 'manifest.json').read_text())
    assert {n: e['kept'] for n, e in man['sequences'].items()} == {'drive_a': 12, 'drive_b': 8, 'held_out': 8}
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['config']['dataset'] == 'folder' and metrics['config']['intrinsics'] == '120,115,80,48'
    final = metrics['final']
    assert set(final) == {'held_out', 'mean'} and 'abs_rel' not in final['mean']
    assert 0 < final['mean']['photometric'] < 1 and 0 < final['mean']['photometric_identity'] < 1
    summary = (out / 'summary.md').read_text()
    assert 'photometric' in summary and 'held_out' in summary
    assert (out / 'figures' / 'trajectory.png').is_file() and (out / 'checkpoints' / 'last.pt').is_file()
