"""Polygon floor plans (GeoJSON) → :class:`~trl_nav.sim.world_map.WorldMap`."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Polygon, box, shape

from trl_nav.sim.world_map import WorldMap

RASTER_RES_M = 0.1


class MapFormatError(ValueError):
    """A map file is missing, malformed or describes an unusable map."""


def _ring_segments(coords: np.ndarray) -> np.ndarray:
    return np.concatenate([coords[:-1], coords[1:]], axis=1)


def free_space_segments(free: shapely.Geometry) -> np.ndarray:
    """Every boundary edge of a (multi)polygon of free space as ``(S, 4)`` segments [m]."""
    polys = list(free.geoms) if hasattr(free, "geoms") else [free]
    segs = []
    for poly in polys:
        if poly.is_empty:
            continue
        for ring in [poly.exterior, *poly.interiors]:
            segs.append(_ring_segments(np.asarray(ring.coords, dtype=np.float64)))
    return np.concatenate(segs, 0) if segs else np.zeros((0, 4))


def world_map_from_polygons(name: str, bounds: tuple[float, float, float, float],
                            obstacles: list[Polygon], description: str = "",
                            raster_res_m: float = RASTER_RES_M) -> WorldMap:
    """Build a map whose free space is ``bounds`` minus the union of ``obstacles``.

    The border of ``bounds`` is a wall: nothing leaves the map.
    """
    outer = box(*bounds)
    free = outer.difference(shapely.union_all(obstacles)) if obstacles else outer
    if free.is_empty:
        raise MapFormatError(f"map {name!r}: obstacles cover the whole map, no free space left")
    segments = free_space_segments(free)
    nx = int(round((bounds[2] - bounds[0]) / raster_res_m))
    ny = int(round((bounds[3] - bounds[1]) / raster_res_m))
    xs = bounds[0] + (np.arange(nx) + 0.5) * raster_res_m
    ys = bounds[1] + (np.arange(ny) + 0.5) * raster_res_m
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    shapely.prepare(free)
    mask = shapely.contains_xy(free, gx.ravel(), gy.ravel()).reshape(nx, ny)
    xmin, ymin, xmax, ymax = (float(b) for b in bounds)
    return WorldMap(name, segments, (xmin, ymin, xmax, ymax), mask,
                    (float(bounds[0]), float(bounds[1])), raster_res_m, description)


def load_geojson_map(path: Path) -> WorldMap:
    """Read a GeoJSON floor plan: a FeatureCollection with ``bbox`` and obstacle polygons.

    Format::

        {"type": "FeatureCollection", "name": "train", "description": "...",
         "bbox": [xmin, ymin, xmax, ymax],
         "features": [{"type": "Feature", "properties": {"kind": "wall"},
                       "geometry": {"type": "Polygon", "coordinates": [...]}}, ...]}

    Coordinates are metres in the map frame; every polygon is an obstacle.
    """
    try:
        doc = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise MapFormatError(f"map file not found: {path}") from None
    except json.JSONDecodeError as err:
        raise MapFormatError(f"{path}: not valid JSON ({err})") from None
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise MapFormatError(f"{path}: expected a GeoJSON FeatureCollection at the top level")
    bbox = doc.get("bbox")
    if not (isinstance(bbox, list) and len(bbox) == 4
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in bbox)
            and bbox[2] > bbox[0] and bbox[3] > bbox[1]):
        raise MapFormatError(f"{path}: key 'bbox' must be [xmin, ymin, xmax, ymax] of finite numbers with "
                             f"xmax > xmin, ymax > ymin, got {bbox!r}")
    obstacles = []
    for i, feat in enumerate(doc.get("features", [])):
        try:
            geom = shape(feat["geometry"])
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            raise MapFormatError(f"{path}: features[{i}] has no valid 'geometry' ({err})") from None
        if not geom.is_empty and not np.isfinite(np.asarray(geom.bounds, dtype=float)).all():
            raise MapFormatError(f"{path}: features[{i}] has NaN or infinite coordinates")
        if geom.geom_type not in ("Polygon", "MultiPolygon") or not geom.is_valid:
            raise MapFormatError(f"{path}: features[{i}] must be a valid Polygon or MultiPolygon, "
                                 f"got {geom.geom_type} (valid={geom.is_valid})")
        obstacles.append(geom)
    return world_map_from_polygons(str(doc.get("name", Path(path).stem)), tuple(bbox), obstacles,
                                   str(doc.get("description", "")))
