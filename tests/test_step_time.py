"""benchmarks/step_time.py: presets may carry TrainConfig overrides; a bad preset or override fails before any work."""
import importlib.util
from pathlib import Path
import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location('step_time', ROOT / 'benchmarks' / 'step_time.py')
step_time = importlib.util.module_from_spec(spec); spec.loader.exec_module(step_time)

def test_bad_presets_fail_first(tmp_path):
    missing = tmp_path / 'no_data_here'           # would be rendered (minutes) if the presets were checked later
    with pytest.raises(ValueError, match='valid ablations.*l3d_log_ep_lr_sub'):
        step_time.main(['--presets', 'baseline', 'fulll', '--data-path', str(missing)])
    with pytest.raises(SystemExit, match='field=value'):
        step_time.main(['--presets', 'full:source_depth_grad', '--data-path', str(missing)])
    assert not missing.exists()


def test_markdown_table():
    res = dict(machine=dict(device='cpu', torch='2', threads=2, processor='x', platform='p'),
               presets=dict(baseline=dict(median_s=2.0, relative_to_baseline=1.0),
                            full=dict(median_s=3.0, median_depth_step_s=4.0, median_pose_step_s=2.0, relative_to_baseline=1.5)),
               icp_per_step_s=0.3, eq13_per_step_s=1e-4)
    md = step_time.markdown(res, '`cmd`')
    assert md.startswith('Written by `cmd` (cpu, torch 2, 2 threads, x)')
    assert '| `full` | 3.000 | 4.000 | 2.000 | 1.500 |' in md and '| `baseline` | 2.000 | - | - | 1.000 |' in md
