"""Atomic writes of result files."""

from __future__ import annotations

from pathlib import Path

from trl_nav.atomic import atomic_write


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to a temp file beside ``path`` and rename it over ``path``."""
    return atomic_write(path, lambda tmp: Path(tmp).write_text(text))
