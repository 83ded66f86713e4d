"""Record one episode of a policy and render it to a GIF."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from trl_nav.envs.episodes import OUTCOMES, run_first_episodes
from trl_nav.envs.render import atomic_save, draw_frame, draw_map, map_view


def _world_circles(td, row: int):
    """APP circles of ``row`` (robot frame in the tensordict) in the world frame, present ones only."""
    if "app_circles" not in td.keys():
        return None
    c = td["app_circles"][row]
    c = c[c[:, 2] > 0]
    x, y, phi = td["truth", "robot_pose"][row].tolist()
    cs, sn = np.cos(phi), np.sin(phi)
    cx, cy = c[:, 0].cpu().numpy(), c[:, 1].cpu().numpy()
    return np.stack((x + cs * cx - sn * cy, y + sn * cx + cs * cy, c[:, 2].cpu().numpy()), -1)


def record_episode_gif(env, policy, path: str | Path, row: int = 0, crop_m: float | None = 14.0,
                       max_px: int = 480, every: int = 1) -> tuple[Path, str]:
    """Run the first episode of every row of ``env`` and write row ``row``'s episode as a GIF.

    Args:
        env: a (transformed) NavEnv.
        policy: TensorDict module writing ``action``.
        path: output ``.gif``.
        row: which env row to draw.
        crop_m: side of a square view centred on the episode's start/goal box [m] (None: whole map).
        max_px: image size.
        every: keep one frame in ``every``.

    Returns:
        ``(path, outcome)``.
    """
    base = env.base_env if hasattr(env, "base_env") else env
    world = base.world
    states: list[dict] = []

    def grab(td, finished):
        if bool(finished[row]):
            return
        n = td["next"]
        states.append({"pose": n["truth", "robot_pose"][row].cpu().numpy(),
                       "goal": n["truth", "goal_pos"][row].cpu().numpy(),
                       "lidar": n["lidar"][row, -base.cfg.num_beams:].cpu().numpy(),
                       "agents": n["truth", "agent_pos"][row].cpu().numpy(),
                       "circles": _world_circles(n, row)})

    res = run_first_episodes(env, policy, on_step=grab)
    outcome = OUTCOMES[int(res.outcome[row])]
    if not states:
        raise RuntimeError("no frame recorded")
    trail = np.stack([s["pose"][:2] for s in states])
    crop = None
    if crop_m is not None:
        lo = np.minimum(trail.min(0), states[0]["goal"]) - 2.0
        hi = np.maximum(trail.max(0), states[0]["goal"]) + 2.0
        c, half = (lo + hi) / 2, max(crop_m, float((hi - lo).max())) / 2
        crop = (c[0] - half, c[1] - half, c[0] + half, c[1] + half)
    view = map_view(world, max_px, crop)
    bg = draw_map(world, view)
    angles = base.beam_angles.cpu().numpy()
    frames = []
    for i, s in enumerate(states):
        if i % every and i != len(states) - 1:
            continue
        frames.append(draw_frame(bg, view, s["pose"], s["goal"], s["lidar"], angles, s["agents"], trail[: i + 1],
                                 s["circles"], base.cfg.robot_radius, base.cfg.agent_radius,
                                 text=f"t={i * base.cfg.dt:5.1f}s  {outcome if i == len(states) - 1 else ''}"))
    frames.extend([frames[-1]] * 5)
    return atomic_save(frames, path, fps=1.0 / base.cfg.dt), outcome


class GoalSeeker(torch.nn.Module):
    """A scripted baseline controller (not learned): turn toward the goal, slow down when facing walls.

    Used by the demo until a trained checkpoint exists and as a sanity baseline.
    """

    def __init__(self, v_max: float = 0.8, k_turn: float = 1.5) -> None:
        super().__init__()
        self.v_max, self.k_turn = v_max, k_turn

    def forward(self, td):
        """Write the scripted ``action`` (v, ω) for ``td``'s goal and lidar."""
        goal = td["goal"][..., -2:]
        lidar = td["lidar"]
        n = lidar.shape[-1]
        front = lidar[..., n // 2 - 4: n // 2 + 4].amin(-1)
        w = (self.k_turn * goal[..., 1]).clamp(-1.0, 1.0)
        v = (self.v_max * (front / 2.0).clamp(0.0, 1.0) * torch.cos(goal[..., 1]).clamp_min(0.0)).clamp(-0.2, 1.0)
        td["action"] = torch.stack((v, w), -1)
        return td
