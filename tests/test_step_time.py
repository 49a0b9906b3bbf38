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
