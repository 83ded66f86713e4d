"""Built-in floor plans and map loaders.

``load_map("train")`` returns a built-in map; ``load_map("path/to/map.yaml")`` a ROS map_server
map; ``load_map("path/to/plan.geojson")`` a polygon floor plan; ``load_map("procedural:office:3")`` a
procedurally generated plan (:mod:`trl_nav.maps.procedural`: kind and seed); :func:`load_pool` several
of them as the tiles of one atlas (:mod:`trl_nav.maps.atlas`).
"""

from __future__ import annotations

import functools
from pathlib import Path

from trl_nav.maps.atlas import AtlasMap, build_atlas
from trl_nav.maps.polygon import MapFormatError, load_geojson_map
from trl_nav.maps.procedural import KINDS, POOL_KINDS, generate_floor_plan
from trl_nav.maps.ros import load_ros_map
from trl_nav.sim.world_map import WorldMap

DATA_DIR = Path(__file__).parent / "data"
#: The paper's floor plans (GeoJSON) and two packaged real SLAM maps (``data/README.md``).
BUILTIN_MAPS = ("train", "building1", "building2", "building3", "empty", "tb3_world", "aws_small_house")
_ROS_BUILTINS = ("tb3_world", "aws_small_house")
PROCEDURAL_PREFIX = "procedural:"

__all__ = ["BUILTIN_MAPS", "AtlasMap", "MapFormatError", "WorldMap", "load_map", "load_pool", "procedural_names"]


def _procedural(key: str) -> WorldMap:
    parts = key.split(":")
    if len(parts) != 3 or parts[1] not in KINDS or not parts[2].lstrip("-").isdigit():
        raise MapFormatError(f"procedural map {key!r}: expected 'procedural:KIND:SEED' with KIND one of "
                             f"{', '.join(KINDS)} and an integer SEED")
    return generate_floor_plan(parts[1], int(parts[2]))


@functools.lru_cache(maxsize=64)
def _load_cached(key: str, unknown_is_free: bool) -> WorldMap:
    if key.startswith(PROCEDURAL_PREFIX):
        return _procedural(key)
    if key in _ROS_BUILTINS:
        return load_ros_map(DATA_DIR / f"{key}.yaml", unknown_is_free=unknown_is_free)
    if key in BUILTIN_MAPS:
        return load_geojson_map(DATA_DIR / f"{key}.geojson")
    path = Path(key)
    if path.suffix in (".yaml", ".yml"):
        return load_ros_map(path, unknown_is_free=unknown_is_free)
    if path.suffix in (".geojson", ".json"):
        return load_geojson_map(path)
    raise MapFormatError(f"unknown map {key!r}: expected one of {', '.join(BUILTIN_MAPS)}, "
                         "a ROS map .yaml or a .geojson floor plan")


def load_map(name_or_path: str | Path, unknown_is_free: bool = False) -> WorldMap:
    """Load a built-in map by name or a map file by path (cached per process).

    Example:
        >>> m = load_map("empty")
        >>> m.size_m
        (20.0, 20.0)
    """
    key = str(name_or_path)
    if key not in BUILTIN_MAPS and not key.startswith(PROCEDURAL_PREFIX):
        key = str(Path(key).resolve())
    return _load_cached(key, unknown_is_free)


def procedural_names(count: int, seed: int = 0, kinds: tuple[str, ...] = POOL_KINDS) -> tuple[str, ...]:
    """``count`` procedural map names cycling through ``kinds``, seeds ``seed, seed + 1, ...``.

    Example:
        >>> procedural_names(3, seed=7, kinds=("office", "hall"))
        ('procedural:office:7', 'procedural:hall:8', 'procedural:office:9')
    """
    bad = [k for k in kinds if k not in KINDS]
    if bad or not kinds:
        raise ValueError(f"procedural kinds must be a non-empty subset of {KINDS}, got {kinds}")
    return tuple(f"{PROCEDURAL_PREFIX}{kinds[i % len(kinds)]}:{seed + i}" for i in range(count))


@functools.lru_cache(maxsize=4)
def _pool_cached(keys: tuple[str, ...], unknown_is_free: bool) -> AtlasMap:
    return build_atlas([load_map(k, unknown_is_free) for k in keys], name="pool(" + ",".join(keys) + ")")


def load_pool(names: tuple[str, ...] | list[str], unknown_is_free: bool = False) -> WorldMap:
    """One map, or several as the tiles of one :class:`AtlasMap` (cached per process).

    Example:
        >>> pool = load_pool(("empty", "procedural:hall:1"))
        >>> [t.name for t in pool.tiles]
        ['empty', 'procedural/hall/1']
    """
    names = tuple(str(n) for n in names)
    if not names:
        raise ValueError("load_pool needs at least one map name")
    if len(names) == 1:
        return load_map(names[0], unknown_is_free)
    keys = tuple(n if n in BUILTIN_MAPS or n.startswith(PROCEDURAL_PREFIX) else str(Path(n).resolve())
                 for n in names)
    return _pool_cached(keys, unknown_is_free)
