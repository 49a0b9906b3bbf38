"""benchmarks/short_runs.py: run specs parse into a preset and TrainConfig overrides; unknown presets fail listing valid ones."""
import importlib.util, sys
from pathlib import Path
import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location('short_runs', ROOT / 'benchmarks' / 'short_runs.py')
short_runs = importlib.util.module_from_spec(spec); spec.loader.exec_module(short_runs)

def test_parse_run():
    assert short_runs.parse_run('baseline') == ('baseline', {})
    assert short_runs.parse_run('full:source_depth_grad=False,warmup_steps=10,ep_kind=sampson') == (
        'full', {'source_depth_grad': False, 'warmup_steps': 10, 'ep_kind': 'sampson'})

def test_parse_run_errors():
    with pytest.raises(ValueError, match='valid ablations.*l3d_log_ep_lr_sub'): short_runs.parse_run('fulll')
    with pytest.raises(SystemExit, match='field=value'): short_runs.parse_run('full:source_depth_grad')
