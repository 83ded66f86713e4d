"""Forced crossings of the speed sweep (E5, SPEC §7.4): CVM agents aimed at the robot's straight path.

Each case puts 1–3 agents on lines that cross the robot's start→goal line at a distance ``s_c`` from the
start, timed so that an agent would hit the robot's centre if the robot drove straight at the nominal
0.8 m/s. The agent's direction is the robot heading rotated by 180° + θ: θ = 0 is head-on, ±60° come
diagonally from the front-left (+) or front-right (−).

    agent start = c − v_a · (s_c / 0.8 + δt) · û_a + δl · n̂_a,   c = start + s_c · û_r

with jitter δl ~ U(±lateral) [m] perpendicular to the agent's line and δt ~ U(±timing) [s].
"""

from __future__ import annotations

import functools
import math

import torch

from trl_nav.sim.geometry import unit_vector

#: The 12 cases of SPEC §7.4 (E5 proposal), then the two E6 encounters: tuples of (θ [deg], s_c [m]) per agent.
CROSSING_CASES: tuple[tuple[tuple[float, float], ...], ...] = (
    ((-60.0, 5.0),), ((-30.0, 5.0),), ((0.0, 5.0),), ((30.0, 5.0),), ((60.0, 5.0),),
    ((-60.0, 4.0), (60.0, 6.0)), ((-30.0, 4.0), (30.0, 6.0)), ((0.0, 4.0), (-60.0, 6.0)), ((0.0, 4.0), (60.0, 6.0)),
    ((-60.0, 3.0), (0.0, 5.0), (60.0, 7.0)), ((-30.0, 3.0), (0.0, 5.0), (30.0, 7.0)),
    ((-60.0, 3.0), (-30.0, 5.0), (30.0, 7.0)),
    # E6 encounters (SPEC §7.4; Table 4): 12 = frontal (FE, head-on), 13 = perpendicular (PE, from the left),
    # crossing the robot's path half-way to its 6.5 m goal.
    ((0.0, 3.25),), ((-90.0, 3.25),),
)
#: The speed sweep's cases are the first 12 (the default of ``crossing_cases``); FE and PE follow.
E5_CASES = 12
ENCOUNTER_CASES = {"frontal": 12, "perpendicular": 13}
#: Agents of the largest case (a crossing crowd always has this many slots; unused ones are inactive).
MAX_CROSSING_AGENTS = max(len(c) for c in CROSSING_CASES)


@functools.cache
def case_table(device: torch.device | str = "cpu") -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """``(C, A)`` tensors θ [rad], s_c [m] and the active mask of :data:`CROSSING_CASES` (padded; built once
    per device, read-only)."""
    c, a = len(CROSSING_CASES), MAX_CROSSING_AGENTS
    theta = torch.zeros(c, a)
    s_c = torch.zeros(c, a)
    mask = torch.zeros(c, a, dtype=torch.bool)
    for i, case in enumerate(CROSSING_CASES):  # a 12-row constant table, built once
        for j, (th, s) in enumerate(case):
            theta[i, j], s_c[i, j], mask[i, j] = math.radians(th), s, True
    return theta.to(device), s_c.to(device), mask.to(device)


def crossing_states(case: torch.Tensor, start: torch.Tensor, heading: torch.Tensor, speed: float,
                    gen: torch.Generator, jitter: tuple[float, float] = (0.3, 0.5),
                    nominal_speed: float = 0.8) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Initial agent states of a batch of crossing episodes.

    Args:
        case: ``(n,)`` long, indices into :data:`CROSSING_CASES`.
        start: ``(n, 2)`` robot start [m]; heading: ``(n,)`` robot heading [rad] (towards the goal).
        speed: agent speed v_a [m/s] (> 0).
        gen: generator of the jitter draws.
        jitter: (lateral [m], timing [s]) half-widths of the uniform jitter.
        nominal_speed: robot speed [m/s] the timing assumes.

    Returns:
        ``pos (n, A, 2)`` [m], ``vel (n, A, 2)`` [m/s], ``active (n, A)``.
    """
    if speed <= 0:
        raise ValueError(f"crossing speed must be > 0 m/s, got {speed}")
    theta, s_c, mask = case_table(start.device)
    th, s, active = theta[case], s_c[case], mask[case]  # (n, A)
    n, a = th.shape
    u_r = unit_vector(heading)[:, None]  # (n, 1, 2)
    ang = heading[:, None] + math.pi + th
    u_a = unit_vector(ang)  # (n, A, 2)
    n_a = torch.stack((-u_a[..., 1], u_a[..., 0]), -1)
    u = torch.rand(n, a, 2, generator=gen, device=start.device) * 2 - 1
    lateral, timing = u[..., 0] * jitter[0], u[..., 1] * jitter[1]
    cross = start[:, None] + s[..., None] * u_r
    back = speed * (s / nominal_speed + timing)
    pos = cross - back[..., None] * u_a + lateral[..., None] * n_a
    vel = speed * u_a
    return torch.where(active[..., None], pos, 0.0), torch.where(active[..., None], vel, 0.0), active
