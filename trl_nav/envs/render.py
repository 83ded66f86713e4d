"""Rendering of maps and episodes to RGB frames (PIL), and GIF output.

Pure functions over numpy/tensors; the env and the CLI call them, nothing here steps a world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from trl_nav.atomic import atomic_write
from trl_nav.sim.world_map import WorldMap

FREE_RGB = (245, 245, 240)
BLOCKED_RGB = (90, 90, 90)
WALL_RGB = (20, 20, 20)


@dataclass
class View:
    """World→pixel transform of a square-pixel view."""

    x0: float
    y0: float
    px_per_m: float
    width: int
    height: int

    def px(self, x: float, y: float) -> tuple[float, float]:
        """Pixel of a world point (y up in the world, down in the image)."""
        return ((x - self.x0) * self.px_per_m, self.height - (y - self.y0) * self.px_per_m)


def map_view(world: WorldMap, max_px: int = 800, crop: tuple[float, float, float, float] | None = None) -> View:
    """A view that fits the map (or ``crop``, world bounds) into ``max_px`` pixels on the long side."""
    xmin, ymin, xmax, ymax = crop or world.bounds
    scale = max_px / max(xmax - xmin, ymax - ymin)
    return View(xmin, ymin, scale, max(1, int(round((xmax - xmin) * scale))), max(1, int(round((ymax - ymin) * scale))))


def draw_map(world: WorldMap, view: View) -> Image.Image:
    """Background image: free space light, blocked dark, walls as lines."""
    free = world.free[:, ::-1].T  # rows = y from the top
    rgb = np.where(free[..., None], np.array(FREE_RGB, np.uint8), np.array(BLOCKED_RGB, np.uint8)).astype(np.uint8)
    raster = Image.fromarray(rgb)
    rw, rh = world.free.shape
    res = world.raster_res_m
    # Place the raster in the view.
    left, top = view.px(world.raster_origin[0], world.raster_origin[1] + rh * res)
    size = (max(1, int(round(rw * res * view.px_per_m))), max(1, int(round(rh * res * view.px_per_m))))
    img = Image.new("RGB", (view.width, view.height), BLOCKED_RGB)
    img.paste(raster.resize(size, Image.Resampling.NEAREST), (int(round(left)), int(round(top))))
    draw = ImageDraw.Draw(img)
    lw = max(1, int(view.px_per_m * 0.05))
    for x1, y1, x2, y2 in world.segments:
        draw.line([view.px(x1, y1), view.px(x2, y2)], fill=WALL_RGB, width=lw)
    return img


def draw_disc(draw: ImageDraw.ImageDraw, view: View, x: float, y: float, r: float, fill=None, outline=None,
              width: int = 1) -> None:
    """Draw a disc of radius ``r`` [m] at world ``(x, y)``."""
    cx, cy = view.px(x, y)
    rp = r * view.px_per_m
    draw.ellipse([cx - rp, cy - rp, cx + rp, cy + rp], fill=fill, outline=outline, width=width)


def draw_frame(background: Image.Image, view: View, robot_pose: np.ndarray, goal: np.ndarray,
               lidar_m: np.ndarray | None = None, beam_angles: np.ndarray | None = None,
               agents: np.ndarray | None = None, trail: np.ndarray | None = None,
               circles: np.ndarray | None = None, robot_radius: float = 0.3, agent_radius: float = 0.3,
               text: str = "") -> Image.Image:
    """One episode frame: lidar rays, trail, agents, optional virtual circles ``(N, 3)``, goal and robot."""
    img = background.copy()
    draw = ImageDraw.Draw(img, "RGBA")
    x, y, phi = (float(v) for v in robot_pose)
    if lidar_m is not None and beam_angles is not None:
        for r, a in zip(lidar_m, beam_angles):
            ex, ey = x + r * math.cos(phi + a), y + r * math.sin(phi + a)
            draw.line([view.px(x, y), view.px(ex, ey)], fill=(255, 80, 80, 90), width=1)
            draw_disc(draw, view, ex, ey, 0.04, fill=(220, 0, 0, 255))
    if trail is not None and len(trail) > 1:
        draw.line([view.px(px, py) for px, py in trail], fill=(40, 110, 220, 255), width=2)
    if circles is not None:
        for cx, cy, cr in circles:
            draw_disc(draw, view, cx, cy, cr, outline=(250, 150, 0, 255), width=1)
    if agents is not None:
        for ax, ay in agents:
            draw_disc(draw, view, ax, ay, agent_radius, fill=(60, 170, 60, 230))
    draw_disc(draw, view, float(goal[0]), float(goal[1]), 0.3, outline=(230, 0, 200, 255), width=3)
    draw_disc(draw, view, x, y, robot_radius, fill=(30, 80, 200, 255))
    hx, hy = x + robot_radius * 1.6 * math.cos(phi), y + robot_radius * 1.6 * math.sin(phi)
    draw.line([view.px(x, y), view.px(hx, hy)], fill=(255, 255, 255, 255), width=2)
    if text:
        draw.text((5, 5), text, fill=(0, 0, 0, 255))
    return img


def atomic_save(img_or_frames, path: str | Path, fps: float = 5.0) -> Path:
    """Save a PNG (one image) or a GIF (a list of frames) atomically (temp file + rename)."""
    def write(tmp: str) -> None:
        if isinstance(img_or_frames, list):
            first, *rest = img_or_frames
            first.save(tmp, format="GIF", save_all=True, append_images=rest, duration=int(1000 / fps), loop=0)
        else:
            img_or_frames.save(tmp, format="PNG")

    return atomic_write(path, write, suffix=Path(path).suffix)
