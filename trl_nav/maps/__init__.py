"""Built-in floor plans and map loaders.

``load_map("train")`` returns a built-in map; ``load_map("path/to/map.yaml")`` a ROS map_server
map; ``load_map("path/to/plan.geojson")`` a polygon floor plan.
"""

from __future__ import annotations

import functools
from pathlib import Path

from trl_nav.maps.polygon import MapFormatError, load_geojson_map
from trl_nav.maps.ros import load_ros_map
from trl_nav.sim.world_map import WorldMap

DATA_DIR = Path(__file__).parent / "data"
BUILTIN_MAPS = ("train", "building1", "building2", "building3", "empty")

__all__ = ["BUILTIN_MAPS", "MapFormatError", "WorldMap", "load_map"]


@functools.lru_cache(maxsize=16)
def _load_cached(key: str, unknown_is_free: bool) -> WorldMap:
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
    if key not in BUILTIN_MAPS:
        key = str(Path(key).resolve())
    return _load_cached(key, unknown_is_free)
