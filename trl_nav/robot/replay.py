"""Run an exported actor over a recorded LaserScan stream and write the commands it would have sent."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import torch
from PIL import Image, ImageDraw

from trl_nav.envs.render import atomic_save
from trl_nav.io.mcap import iter_messages
from trl_nav.io.results import atomic_write_text
from trl_nav.robot.scan import DEFAULT_LAYOUT, ScanLayout, goal_polar, laserscan_to_policy
from trl_nav.sim.lidar import beam_angles

LASER_SCAN = "sensor_msgs/msg/LaserScan"


def replay_bag(bag: str | Path, topic: str, goal_xy: tuple[float, float], model, history: int = 1,
               layout: ScanLayout = DEFAULT_LAYOUT, mount_yaw: float = 0.0, out_csv: str | Path | None = None,
               gif: str | Path | None = None, max_frames: int = 200, controller=None,
               mount_xy: tuple[float, float] = (0.0, 0.0)) -> list[dict]:
    """Commands ``[{t, v, w, min_range, ...}]`` over the LaserScans of ``topic``.

    ``model`` is an exported actor (flat obs → (v, ω)), run once per scan. Or pass ``controller`` (a
    :class:`~trl_nav.robot.controller.NavController` around an exported pipeline: lidar-only tracking,
    APP, actor and SFM delta, exactly as deployed) and ``model=None``: it is then paced as on the robot,
    one command per control period (``controller.period_s``) on the bag's clock with the latest scan
    received by then, its safety limits judging ages on that clock (rows carry ``stop_reason``). Without
    odometry in the bag the robot is taken as standing at the origin of the sensor frame, so the goal
    stays ``goal_xy`` [m]. A truncated bag gives the messages before the cut (with a warning); a topic
    that is not a LaserScan is a :class:`~trl_nav.io.mcap.BagError`.
    """
    d, b = goal_polar(goal_xy, (0.0, 0.0, 0.0))
    frames: list[torch.Tensor] = []
    rows: list[dict] = []
    images: list = []
    t0: float | None = None
    next_tick: float | None = None
    scan: torch.Tensor | None = None
    covered: torch.Tensor | None = None

    def emit(t_s: float, v: float, w: float, extra: dict) -> None:
        assert scan is not None and covered is not None and t0 is not None  # set by the first scan
        rows.append({"t_s": round(t_s - t0, 3), "v_mps": round(v, 4), "omega_radps": round(w, 4),
                     "min_range_m": round(float(scan.min()), 3), "covered_beams": int(covered.sum()), **extra})
        if gif is not None and len(images) < max_frames:
            images.append(_draw(scan, layout, v, w, goal_xy, rows[-1]["t_s"]))

    def tick(t_s: float) -> None:
        controller.on_odom(0.0, 0.0, 0.0, stamp=t_s)  # no odometry in the bag: standing at the origin
        v, w = controller.step(now=t_s)
        emit(t_s, v, w, {"stop_reason": controller.stop_reason or ""})

    for t, msg in iter_messages(bag, topic, expect_type=LASER_SCAN):
        ts = t * 1e-9
        t0 = ts if t0 is None else t0
        if controller is not None:
            while next_tick is not None and next_tick < ts - 1e-9:  # periods before this scan arrived
                tick(next_tick)
                next_tick += controller.period_s
        scan, covered = laserscan_to_policy(msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min,
                                            msg.range_max, layout, mount_yaw, mount_xy)
        if controller is not None:
            controller.on_goal(*goal_xy)
            controller.on_scan(msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max,
                               stamp=ts)
            if next_tick is None:  # the first control period starts with the first scan
                tick(ts)
                next_tick = ts + controller.period_s
            continue
        frames = (frames + [scan])[-history:]
        while len(frames) < history:
            frames.insert(0, scan)
        goal = torch.tensor([d, b] * history, dtype=torch.float32)
        obs = torch.cat((torch.cat(frames), goal))[None]
        with torch.no_grad():
            v, w = (float(x) for x in model(obs)[0])
        emit(ts, v, w, {})
    if out_csv is not None:
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
        atomic_write_text(out_csv, buf.getvalue())
    if gif is not None and images:
        atomic_save(images, gif, fps=7.5)
    return rows


def _draw(scan: torch.Tensor, layout: ScanLayout, v: float, w: float, goal, t: float, px: int = 320) -> Image.Image:
    img = Image.new("RGB", (px, px), (250, 250, 248))
    draw = ImageDraw.Draw(img)
    s = px / (2 * layout.range_max + 1)
    c = (px / 2, px / 2)

    def p(x, y):
        return (c[0] + x * s, c[1] - y * s)

    for r, a in zip(scan.tolist(), beam_angles(layout.num_beams, layout.fov_deg).tolist()):
        end = p(r * math.cos(a), r * math.sin(a))
        draw.line([c, end], fill=(255, 170, 170), width=1)
        if r < layout.range_max:
            draw.ellipse([end[0] - 2, end[1] - 2, end[0] + 2, end[1] + 2], fill=(200, 0, 0))
    gx, gy = goal
    draw.ellipse([*p(gx - 0.2, gy + 0.2), *p(gx + 0.2, gy - 0.2)], outline=(220, 0, 200), width=2)
    # Command arrow: 1 s of motion at (v, ω).
    pts, x, y, phi = [c], 0.0, 0.0, 0.0
    for _ in range(10):
        phi += w * 0.1
        x += v * 0.1 * math.cos(phi)
        y += v * 0.1 * math.sin(phi)
        pts.append(p(x, y))
    draw.line(pts, fill=(30, 80, 200), width=3)
    draw.text((5, 5), f"t={t:5.1f}s v={v:+.2f} w={w:+.2f}", fill=(0, 0, 0))
    return img
