"""Atomic checkpoint writes and validated ``weights_only`` loads."""

from __future__ import annotations

import hashlib
import os
import subprocess
from pathlib import Path

import torch

from trl_nav.atomic import atomic_write
from trl_nav.envs.config import ENV_VERSION

FORMAT = "trl_nav.op_ddpg/1"


class CheckpointError(ValueError):
    """A checkpoint is missing, corrupt, or does not match this env/network."""


#: The shipped policy in a clone of the repository (an editable install finds it there).
SHIPPED_POLICY = Path(__file__).resolve().parents[2] / "checkpoints" / "op_ddpg.pt"


def default_checkpoint() -> Path:
    """The policy used when none is named: ``$TRL_NAV_CHECKPOINT``, else the clone's ``checkpoints/op_ddpg.pt``.

    The path may not exist (a non-editable install has no ``checkpoints/``); :func:`require_checkpoint`
    then says how to get one.
    """
    env = os.environ.get("TRL_NAV_CHECKPOINT")
    return Path(env) if env else SHIPPED_POLICY


def require_checkpoint(path: str | Path) -> Path:
    """``path`` if it exists, else a :class:`CheckpointError` naming where the shipped policy lives."""
    path = Path(path)
    if not path.exists():
        raise CheckpointError(f"checkpoint not found: {path}. The shipped policy is checkpoints/op_ddpg.pt of the "
                              "trl_nav repository (a clone or an editable install, pip install -e ., finds it); "
                              "otherwise pass --checkpoint PATH or set TRL_NAV_CHECKPOINT")
    return path


def git_commit() -> str:
    """Current git commit of the source tree, or ``unknown``."""
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=Path(__file__).parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def file_sha256(path: str | Path) -> str:
    """First 12 hex digits of a file's sha256: the id of a checkpoint in results and provenance records."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:12]


def atomic_torch_save(obj, path: str | Path) -> Path:
    """``torch.save`` to a temp file in the same folder, then rename over ``path``."""
    return atomic_write(path, lambda tmp: torch.save(obj, tmp))


def load_checkpoint(path: str | Path, expect_env_version: str = ENV_VERSION) -> dict:
    """Load a checkpoint with ``weights_only=True`` and check its format and env version."""
    path = require_checkpoint(path)
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:
        raise CheckpointError(f"{path}: cannot be read as a weights-only checkpoint ({err})") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        found = ckpt.get("format") if isinstance(ckpt, dict) else None
        raise CheckpointError(f"{path}: not a trl_nav OP-DDPG checkpoint (format {found!r}, expected {FORMAT!r})")
    if ckpt.get("env_version") != expect_env_version:
        raise CheckpointError(f"{path}: trained on env version {ckpt.get('env_version')!r}, this trl_nav runs "
                              f"{expect_env_version!r}; retrain or use a matching trl_nav version")
    return ckpt
