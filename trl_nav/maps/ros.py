"""ROS map_server maps (YAML + PGM/PNG) → :class:`~trl_nav.sim.world_map.WorldMap`.

Follows map_server's semantics: ``p = (255 - v) / 255`` (or ``v / 255`` with ``negate: 1``); in
``trinary`` mode (the default) a cell is occupied if ``p > occupied_thresh``, free if
``p < free_thresh`` and unknown otherwise; ``scale`` mode treats the in-between values as unknown
too for our purpose (no partial costs in a binary world); ``raw`` mode reads values as
occupancy 0–100. Unknown cells are obstacles unless ``unknown_is_free=True``. Colour images use
the mean of their channels, as map_server does; an alpha channel marks transparent pixels unknown.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError

from trl_nav.maps.polygon import MapFormatError
from trl_nav.sim.world_map import WorldMap, grid_boundary_segments

_REQUIRED = ("image", "resolution", "origin")


def load_ros_map(yaml_path: Path, unknown_is_free: bool = False) -> WorldMap:
    """Load a map_server YAML and its image into wall segments and a free raster.

    Args:
        yaml_path: path of the ``.yaml`` file; ``image`` is resolved relative to it.
        unknown_is_free: treat unknown cells as free (default: obstacles, as a SLAM map's unknown
            region is never safe to drive into).
    """
    yaml_path = Path(yaml_path)
    try:
        meta = yaml.safe_load(yaml_path.read_text())
    except FileNotFoundError:
        raise MapFormatError(f"map file not found: {yaml_path}") from None
    except yaml.YAMLError as err:
        raise MapFormatError(f"{yaml_path}: invalid YAML ({err})") from None
    if not isinstance(meta, dict):
        raise MapFormatError(f"{yaml_path}: expected a mapping with keys {', '.join(_REQUIRED)}")
    missing = [k for k in _REQUIRED if k not in meta]
    if missing:
        raise MapFormatError(f"{yaml_path}: missing key(s) {', '.join(missing)}")
    res = meta["resolution"]
    if isinstance(res, bool) or not isinstance(res, (int, float)) or not math.isfinite(res) or res <= 0:
        raise MapFormatError(f"{yaml_path}: 'resolution' must be a finite positive number of metres per pixel, "
                             f"got {res!r}")
    origin = meta["origin"]
    if not (isinstance(origin, list) and len(origin) == 3
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in origin)):
        raise MapFormatError(f"{yaml_path}: 'origin' must be [x, y, yaw] of finite numbers, got {origin!r}")
    if abs(origin[2]) > 1e-9:
        raise MapFormatError(f"{yaml_path}: rotated origins (yaw={origin[2]}) are not supported; expected yaw 0")
    mode = meta.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        raise MapFormatError(f"{yaml_path}: 'mode' must be trinary, scale or raw, got {mode!r}")
    negate = meta.get("negate", 0)
    if negate not in (0, 1, True, False):
        raise MapFormatError(f"{yaml_path}: 'negate' must be 0 or 1, got {negate!r}")
    occ_t = float(meta.get("occupied_thresh", 0.65))
    free_t = float(meta.get("free_thresh", 0.196))
    if not 0.0 <= free_t <= occ_t <= 1.0:
        raise MapFormatError(f"{yaml_path}: need 0 <= free_thresh ({free_t}) <= occupied_thresh ({occ_t}) <= 1")
    image_path = (yaml_path.parent / str(meta["image"])).resolve()
    try:
        img = Image.open(image_path)
        img.load()
    except FileNotFoundError:
        raise MapFormatError(f"{yaml_path}: image file not found: {image_path}") from None
    except (UnidentifiedImageError, OSError) as err:
        raise MapFormatError(f"{yaml_path}: cannot read image {image_path} ({err})") from None

    arr = np.asarray(img)
    alpha = None
    if arr.ndim == 3:
        if arr.shape[2] in (2, 4):
            alpha = arr[..., -1]
            arr = arr[..., :-1]
        arr = arr.mean(axis=2)
    if arr.dtype == np.uint16 or arr.max(initial=0) > 255:
        raise MapFormatError(f"{image_path}: 16-bit images are not supported; expected 8-bit grey or colour")
    arr = arr.astype(np.float64)
    if mode == "raw":
        occ = arr >= 100 * occ_t
        free = arr <= 100 * free_t
    else:
        p = arr / 255.0 if negate else (255.0 - arr) / 255.0
        occ = p > occ_t
        free = p < free_t
    if alpha is not None:
        free &= alpha > 0
        occ &= alpha > 0
    known_free = free if not unknown_is_free else ~occ
    # Image row 0 is the top (max y); raster index [i, j] = (x, y) from the lower-left corner.
    free_xy = np.ascontiguousarray(known_free[::-1, :].T)
    if not free_xy.any():
        raise MapFormatError(f"{yaml_path}: the map has no free cell (check negate / thresholds)")
    h, w = arr.shape
    x0, y0 = float(origin[0]), float(origin[1])
    segments = grid_boundary_segments(~free_xy, (x0, y0), float(res))
    bounds = (x0, y0, x0 + w * res, y0 + h * res)
    return WorldMap(str(yaml_path), segments, bounds, free_xy, (x0, y0), float(res),
                    f"ROS map_server map {yaml_path.name} ({w}x{h} px @ {res} m/px, mode {mode})")
