import os
import tempfile
from pathlib import Path

import pytest
import torch

torch.set_num_threads(1)
os.environ.setdefault("TQDM_DISABLE", "1")
# The PD pair cache of the test session lives in a fresh folder (never the user's ~/.cache); spawned and Ray
# workers inherit it.
os.environ["TRL_NAV_CACHE"] = tempfile.mkdtemp(prefix="trl_nav_test_cache_")

DATA = Path(__file__).resolve().parent / "data"  # real maps and a real scan, with origins: data/README.md


@pytest.fixture
def real_data() -> Path:
    """The real public files the tests read; they ship in ``tests/data`` (never skipped)."""
    return DATA


def write_tiny_eval_recipe(tmp: Path) -> tuple[Path, dict]:
    """A 4-cell eval recipe (2 scenarios x 2 models, 4 episodes) on an untrained policy written to ``tmp``."""
    import yaml

    from trl_nav.train.config import TrainConfig
    from trl_nav.train.ddpg import Trainer, export_policy
    from trl_nav.typed_config import from_dict

    cfg = from_dict(TrainConfig, {"env": {"scenario": "train", "batch_size": 2},
                                  "logger": {"dir": str(tmp / "run"), "tensorboard": False}})
    torch.manual_seed(0)
    ckpt = export_policy(Trainer(cfg).state_dict(), tmp / "policy.pt")
    recipe = {"name": "tiny", "episodes": 4, "seed": 5, "trackers": ["gt"],
              "scenarios": {"empty-6": {"scenario": "empty_ed_35", "overrides": {"num_agents": 6}},
                            "train": {"scenario": "train"}},
              "models": {"op": {"strategy": "op_ddpg", "checkpoint": str(ckpt)},
                         "hyb": {"strategy": ["sfm_delta"], "checkpoint": str(ckpt)}}}
    path = tmp / "tiny.yaml"
    path.write_text(yaml.safe_dump(recipe))
    return path, recipe
