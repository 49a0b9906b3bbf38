"""The module layers: configuration and checkpoints import no training code, and neither do the evaluation CLI and the report."""
import subprocess, sys
import pytest

@pytest.mark.parametrize('module', ['depthpose_nb.config', 'depthpose_nb.checkpoint', 'depthpose_nb.evaluate', 'depthpose_nb.report'])
def test_does_not_import_the_trainer(module):
    code = f"import sys, {module}; print('depthpose_nb.training' in sys.modules)"
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == 'False', f'{module} imports depthpose_nb.training'
