"""Shared pytest setup: run everything from the repository root with the project's venv tools."""
import os, sys
from pathlib import Path
import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent  # the venv that runs pytest also has nbdev_test / papermill

@pytest.fixture(scope='session')
def repo_root(): return ROOT

@pytest.fixture(scope='session')
def venv_bin(): return BIN
