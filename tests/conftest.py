import os
from pathlib import Path

import pytest
import torch

torch.set_num_threads(1)
os.environ.setdefault("TQDM_DISABLE", "1")

DATA = Path(__file__).resolve().parent / "data"  # real maps and a real scan, with origins: data/README.md


@pytest.fixture
def real_data() -> Path:
    """The real public files the tests read; they ship in ``tests/data`` (never skipped)."""
    return DATA
