"""Generate the built-in floor plans in ``trl_nav/maps/data/`` (deterministic; run once, commit the files).

``building1/2/3`` are OUR OWN stand-ins (SPEC §7.3, open item O-4): the paper's floor plans are
not public. They are office layouts at the sizes the spec recalls (183×66, 60×47, 134×93 m):
corridors 1.5–3 m wide, rooms 3.5–7 m, 0.2 m walls, doors 1.0–1.4 m, some open halls with
pillars. ``train`` is a 24×20 m office with rooms, a corridor and a hall with obstacles;
``empty`` is 20×20 m with walls on the border only.

Usage: ``python scripts/make_builtin_maps.py``
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import box, mapping

OUT = Path(__file__).resolve().parents[1] / "trl_nav" / "maps" / "data"
WALL = 0.2


def office(w: float, h: float, xs: list[float], ys: list[float], rng: np.random.Generator,
           hall_prob: float = 0.12, pillars: int = 3) -> shapely.Geometry:
    """Free space of an office: corridors at ``xs`` (vertical) and ``ys`` (horizontal), rooms between."""
    cw = [float(rng.uniform(1.5, 3.0)) for _ in xs]
    ch = [float(rng.uniform(1.5, 3.0)) for _ in ys]
    m = WALL
    free = []
    for x, wd in zip(xs, cw):
        free.append(box(x - wd / 2, m, x + wd / 2, h - m))
    for y, wd in zip(ys, ch):
        free.append(box(m, y - wd / 2, w - m, y + wd / 2))
    # Block edges: the map border and the corridor sides.
    xe = [m] + [v for x, wd in zip(xs, cw) for v in (x - wd / 2, x + wd / 2)] + [w - m]
    ye = [m] + [v for y, wd in zip(ys, ch) for v in (y - wd / 2, y + wd / 2)] + [h - m]
    for bx0, bx1 in zip(xe[0::2], xe[1::2]):
        for by0, by1 in zip(ye[0::2], ye[1::2]):
            free.extend(_block_rooms(bx0, by0, bx1, by1, bx0 > m, bx1 < w - m, by0 > m, by1 < h - m,
                                     rng, hall_prob, pillars))
    return shapely.union_all(free)


def _block_rooms(x0, y0, x1, y1, cor_l, cor_r, cor_b, cor_t, rng, hall_prob, pillars):
    """Rooms filling a block; each room has a door onto a corridor side of the block."""
    out = []
    bw, bh = x1 - x0, y1 - y0
    if bw < 2.5 or bh < 2.5:
        return out
    if rng.random() < hall_prob and (cor_b or cor_t or cor_l or cor_r):
        hall = box(x0 + WALL, y0 + WALL, x1 - WALL, y1 - WALL)
        for _ in range(pillars):
            px, py = rng.uniform(x0 + 1.5, x1 - 1.5), rng.uniform(y0 + 1.5, y1 - 1.5)
            hall = hall.difference(box(px - 0.3, py - 0.3, px + 0.3, py + 0.3))
        out.append(hall)
        out.extend(_doors_rect(x0, y0, x1, y1, cor_l, cor_r, cor_b, cor_t, rng, n=2))
        return out
    horizontal = bw >= bh  # rooms side by side along the long axis
    length, depth = (bw, bh) if horizontal else (bh, bw)
    two_rows = depth > 9.0
    rows = [(0.0, depth / 2), (depth / 2, depth)] if two_rows else [(0.0, depth)]
    for r0, r1 in rows:
        pos = 0.0
        while length - pos > 2.5:
            step = float(rng.uniform(3.5, 7.0))
            if length - pos - step < 3.0:
                step = length - pos
            a0, a1 = pos, pos + step
            pos += step
            if horizontal:
                rx0, rx1, ry0, ry1 = x0 + a0, x0 + a1, y0 + r0, y0 + r1
            else:
                rx0, rx1, ry0, ry1 = x0 + r0, x0 + r1, y0 + a0, y0 + a1
            out.append(box(rx0 + WALL / 2, ry0 + WALL / 2, rx1 - WALL / 2, ry1 - WALL / 2))
            # Doors only on sides that face a corridor.
            sides_l = cor_l and abs(rx0 - x0) < 1e-6
            sides_r = cor_r and abs(rx1 - x1) < 1e-6
            sides_b = cor_b and abs(ry0 - y0) < 1e-6
            sides_t = cor_t and abs(ry1 - y1) < 1e-6
            doors = _doors_rect(rx0, ry0, rx1, ry1, sides_l, sides_r, sides_b, sides_t, rng, n=1)
            if not doors:  # an inner room: open it to the other row, or to its neighbour along the row
                dw = float(rng.uniform(1.0, 1.4))
                if two_rows:
                    mid = r1 if r0 == 0.0 else r0
                    if horizontal:
                        c = float(rng.uniform(rx0 + 0.3 + dw / 2, rx1 - 0.3 - dw / 2))
                        out.append(box(c - dw / 2, y0 + mid - WALL, c + dw / 2, y0 + mid + WALL))
                    else:
                        c = float(rng.uniform(ry0 + 0.3 + dw / 2, ry1 - 0.3 - dw / 2))
                        out.append(box(x0 + mid - WALL, c - dw / 2, x0 + mid + WALL, c + dw / 2))
                else:
                    edge = a1 if a0 == 0.0 else a0
                    if horizontal:
                        cy = (ry0 + ry1) / 2
                        out.append(box(x0 + edge - WALL, cy - dw / 2, x0 + edge + WALL, cy + dw / 2))
                    else:
                        cx = (rx0 + rx1) / 2
                        out.append(box(cx - dw / 2, y0 + edge - WALL, cx + dw / 2, y0 + edge + WALL))
            out.extend(doors)
    return out


def _doors_rect(x0, y0, x1, y1, left, right, bottom, top, rng, n):
    sides = [s for s, ok in (("l", left), ("r", right), ("b", bottom), ("t", top)) if ok]
    out = []
    for side in list(rng.permutation(sides))[:n] if sides else []:
        dw = float(rng.uniform(1.0, 1.4))
        if side in ("l", "r"):
            c = float(rng.uniform(y0 + 0.3 + dw / 2, max(y0 + 0.3 + dw / 2, y1 - 0.3 - dw / 2)))
            x = x0 if side == "l" else x1
            out.append(box(x - WALL, c - dw / 2, x + WALL, c + dw / 2))
        else:
            c = float(rng.uniform(x0 + 0.3 + dw / 2, max(x0 + 0.3 + dw / 2, x1 - 0.3 - dw / 2)))
            y = y0 if side == "b" else y1
            out.append(box(c - dw / 2, y - WALL, c + dw / 2, y + WALL))
    return out


def write(name: str, w: float, h: float, free: shapely.Geometry, description: str) -> None:
    obstacles = box(0, 0, w, h).difference(free)
    obstacles = shapely.set_precision(obstacles, 0.01)
    geoms = list(obstacles.geoms) if hasattr(obstacles, "geoms") else [obstacles]
    doc = {
        "type": "FeatureCollection",
        "name": name,
        "description": description,
        "bbox": [0.0, 0.0, w, h],
        "features": [{"type": "Feature", "properties": {"kind": "wall"}, "geometry": mapping(g)}
                     for g in geoms if not g.is_empty],
    }
    (OUT / f"{name}.geojson").write_text(json.dumps(doc, indent=1) + "\n")


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    stand_in = ("OUR OWN stand-in for the paper's {} (the real floor plan is not public, SPEC §7.3 / O-4): "
                "{}x{} m office layout, corridors 1.5-3 m, rooms 3.5-7 m, 0.2 m walls, doors 1.0-1.4 m.")
    rng = np.random.default_rng(2)
    free = office(24, 20, xs=[12.0], ys=[8.0], rng=rng, hall_prob=0.0)
    hall = box(WALL, 9.6, 11.0, 20 - WALL)
    for cx, cy, sx, sy in [(3.0, 13.0, 1.0, 1.0), (7.0, 16.5, 1.6, 0.6), (5.5, 11.5, 0.6, 0.6), (9.0, 13.0, 0.6, 2.0)]:
        hall = hall.difference(box(cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2))
    doors = [box(2.4, 8.0, 3.6, 9.8), box(7.6, 8.0, 8.8, 9.8), box(10.8, 15.0, 12.0, 16.2)]
    free = shapely.union_all([free.difference(box(0, 9.2, 11.2, 20)), hall, *doors])
    write("train", 24, 20, free, "Training map, 24x20 m (SPEC §1.10): offices on a cross-shaped corridor "
          "and an open hall with four obstacles; our own layout (the paper's is not public).")
    write("empty", 20, 20, box(WALL, WALL, 20 - WALL, 20 - WALL),
          "Empty map, 20x20 m, walls on the border only (SPEC §7.3).")
    rng = np.random.default_rng(11)
    write("building1", 183, 66, office(183, 66, xs=[20, 50, 80, 110, 140, 168], ys=[14, 33, 52], rng=rng),
          stand_in.format("Building 1", 183, 66))
    rng = np.random.default_rng(12)
    write("building2", 60, 47, office(60, 47, xs=[12, 30, 48], ys=[12, 24, 36], rng=rng),
          stand_in.format("Building 2", 60, 47))
    rng = np.random.default_rng(13)
    write("building3", 134, 93, office(134, 93, xs=[15, 40, 67, 94, 120], ys=[16, 36, 57, 78], rng=rng),
          stand_in.format("Building 3", 134, 93))


if __name__ == "__main__":
    main()
