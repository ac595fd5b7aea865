"""Shared fixtures. Tests run from any folder; paths are relative to the repository root."""

import os
from pathlib import Path

# The CUDA backend's tests run on numba's CUDA simulator unless told otherwise: CI has no GPU. On a
# machine with one, `NUMBA_ENABLE_CUDASIM=0 pytest -m cuda` runs them on the device. (Set before
# numba is first imported, which reads it then.)
os.environ.setdefault("NUMBA_ENABLE_CUDASIM", "1")

import pytest

ROOT = Path(__file__).resolve().parent.parent
TEST_DATA = ROOT / "tests" / "data"


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def test_data() -> Path:
    return TEST_DATA
