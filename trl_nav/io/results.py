"""Atomic writes of result files (re-exported from :mod:`trl_nav.atomic`, shared by every layer)."""

from trl_nav.atomic import atomic_write_bytes, atomic_write_text

__all__ = ["atomic_write_bytes", "atomic_write_text"]
