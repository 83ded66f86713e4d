"""Crowd models driving the moving agents of a :class:`~trl_nav.envs.nav_env.NavEnv`.

Each crowd keeps ``pos``/``vel`` ``(B, P, 2)`` [m, m/s] and ``active`` ``(B, P)`` tensors, is
reset per row and stepped once per env step with the env's generator. The physics lives in
:mod:`trl_nav.sim.pedestrians`; this file is the per-row bookkeeping.

Two contracts the env relies on for honest collisions:

* ``teleported`` ``(B, P)``: after :meth:`Crowd.step`, the agents that did not move continuously this
  step (respawned, or appearing on a recorded track). The env's swept collision test treats them as
  standing at their new position; it never sweeps them along the jump.
* :meth:`Crowd.reset` returns the reset rows whose robot start or goal is closer than
  ``agent_start_clearance`` to an agent (the env then draws those rows' episodes again).
"""

from __future__ import annotations

import functools
import logging
import math

import torch

from trl_nav.sim.blocks import block_rows, in_row_blocks
from trl_nav.sim.crossings import E5_CASES, crossing_states
from trl_nav.sim.device import cpu_subsets_ok, host_reads_ok
from trl_nav.sim.geometry import heading_velocity, unit_vector
from trl_nav.sim.pedestrians import SocialForceParams, WaypointField, nearest_walls_sorted, social_force_step
from trl_nav.sim.replay import ReplayTracks, load_tracks
from trl_nav.sim.sampling import FreeSpaceSampler
from trl_nav.sim.streams import stream_keys, stream_uniform
from trl_nav.sim.world_map import WorldMap

log = logging.getLogger(__name__)


def _crowds(pos: torch.Tensor, active: torch.Tensor, start: torch.Tensor, goal: torch.Tensor,
            clearance: float) -> torch.Tensor:
    """Whether any active agent of ``pos`` ``(..., P, 2)`` is within ``clearance`` of ``start`` or ``goal``
    ``(..., 2)``; ``(...)`` bool."""
    near = (torch.linalg.vector_norm(pos - start[..., None, :], dim=-1) < clearance) | \
        (torch.linalg.vector_norm(pos - goal[..., None, :], dim=-1) < clearance)
    return (near & active).any(-1)


class Crowd:
    """Base crowd: no agents (P = 0) unless a subclass spawns some."""

    #: The per-row state a reset writes (``(B, ...)`` attributes): what :meth:`reset_where` keeps for the other rows.
    STATE: tuple[str, ...] = ("pos", "vel", "active")

    def __init__(self, cfg, world: WorldMap, batch: int, device: torch.device) -> None:
        self.cfg, self.world, self.device = cfg, world, device
        self.num_agents = p = cfg.num_agents
        self.pos = torch.zeros(batch, p, 2, device=device)
        self.vel = torch.zeros(batch, p, 2, device=device)
        self.active = torch.zeros(batch, p, dtype=torch.bool, device=device)
        self.teleported = torch.zeros(batch, p, dtype=torch.bool, device=device)
        if p:
            self.spawner = FreeSpaceSampler(world, cfg.agent_radius + 0.1, cfg.agent_radius + 0.05, device)
        # On a map of tiles (an atlas of a pool) agents spawn in the robot's own connected part.
        self.local = bool(getattr(world, "tiles", None))

    def reset(self, rows: torch.Tensor, start: torch.Tensor, goal: torch.Tensor,
              gen: torch.Generator) -> torch.Tensor | None:
        """Respawn the agents of ``rows`` (1-D index), away from the robot's start and goal.

        Returns:
            ``(len(rows),)`` bool: rows whose start or goal an agent crowds (closer than
            ``agent_start_clearance``), or None when every row is clear by construction.
        """
        return None

    def reset_where(self, mask: torch.Tensor, start: torch.Tensor, goal: torch.Tensor,
                    gen: torch.Generator) -> torch.Tensor | None:
        """Respawn the agents of the rows where ``mask`` ``(B,)``, with no host read (issue 16): every row is
        drawn (``start``/``goal`` ``(B, 2)``) and the others keep their state.

        Returns:
            ``(B,)`` bool, the rows of ``mask`` whose start or goal an agent crowds, or None (see :meth:`reset`).
        """
        if not self.num_agents:
            return None
        old = {k: getattr(self, k).clone() for k in self.STATE}
        crowded = self.reset(torch.arange(mask.shape[0], device=mask.device), start, goal, gen)
        for k, v in old.items():
            new = getattr(self, k)
            setattr(self, k, torch.where(mask.view(-1, *(1,) * (new.dim() - 1)), new, v))
        self._after_reset_where()
        return None if crowded is None else crowded & mask

    def _after_reset_where(self) -> None:
        """Derive what :data:`STATE` does not hold (a replayed crowd's positions from its clock)."""

    def crowding(self, start: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """``(B,)``: rows whose ``start`` or ``goal`` ``(B, 2)`` is closer than ``agent_start_clearance`` to an
        active agent, as the crowd stands now."""
        return _crowds(self.pos, self.active, start, goal, self.cfg.agent_start_clearance)

    def _crowding(self, rows: torch.Tensor, start: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """Rows whose start or goal is closer than ``agent_start_clearance`` to an active agent."""
        return _crowds(self.pos[rows], self.active[rows], start, goal, self.cfg.agent_start_clearance)

    def step(self, robot_pos: torch.Tensor, robot_cmd: torch.Tensor, robot_heading: torch.Tensor,
             gen: torch.Generator, rows: torch.Tensor | None = None) -> None:
        """Advance the agents by one env step.

        ``rows``, optional: the 1-D index of the rows whose episode still runs (an evaluation's; None: all). A crowd
        whose rows draw nothing from ``gen`` while stepping (:class:`SocialForceCrowd`) advances only those and
        freezes the others; the others step every row.
        """

    #: Bumped when the same seed gives other pedestrians (stored with evaluation cells: a changed crowd
    #: recomputes them); None: unchanged since the first tables.
    VERSION: str | None = None

    def _spawn(self, start: torch.Tensor, goal: torch.Tensor, gen: torch.Generator, rounds: int = 8,
               with_bad: bool = False):
        """``(n, P, 2)`` spawn points ≥ 1.5 m from the start, ≥ agent_start_clearance from the goal and
        ≥ 2 radii from each other (bounded rounds of batched rejection; leftovers keep their last draw and are
        flagged in the ``(n, P)`` mask returned as well when ``with_bad``). On an atlas, in the start's part."""
        n, p = start.shape[0], self.num_agents
        if self.local:
            label = self.spawner.label_at(start)

            def draw():
                return self.spawner.draw_in(label, p, gen)
        else:
            def draw():
                return self.spawner.draw((n, p), gen)[0]
        pts = draw()
        bad = torch.ones(n, p, dtype=torch.bool, device=self.device)
        self_dist = torch.eye(p, device=self.device) * 1e3
        # Conflict with a lower-index agent only, so one of each overlapping pair is kept.
        lower = torch.tril(torch.ones(p, p, dtype=torch.bool, device=self.device), -1)
        for _ in range(rounds):
            new = draw()
            pts = torch.where(bad[..., None], new, pts)
            d_s = torch.linalg.vector_norm(pts - start[:, None], dim=-1)
            d_g = torch.linalg.vector_norm(pts - goal[:, None], dim=-1)
            dd = torch.cdist(pts, pts) + self_dist
            overlap = ((dd < 2 * self.cfg.agent_radius) & lower).any(-1)
            bad = (d_s < max(1.5, self.cfg.agent_start_clearance)) | (d_g < self.cfg.agent_start_clearance) | overlap
        return (pts, bad) if with_bad else pts

    def _density_active(self, start: torch.Tensor, bad: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        """``(n, P)`` agents of a crowd of random density (``agent_density_range``, agents per 100 m² of the
        start's free part, at most P): the first ``count`` slots, less the spawns that found no clear place."""
        lo, hi = self.cfg.agent_density_range
        rho = lo + (hi - lo) * torch.rand(start.shape[0], generator=gen, device=self.device)
        area = self.spawner.component_area_m2(self.spawner.label_at(start))
        count = (rho * area / 100.0).round().long().clamp_max(self.num_agents)
        return (torch.arange(self.num_agents, device=self.device) < count[:, None]) & ~bad


class ConstantVelocityCrowd(Crowd):
    """CVM agents (SPEC §3.4): straight lines at constant speed, avoiding nothing; respawned on leaving the map."""

    def reset(self, rows, start, goal, gen):
        """See :meth:`Crowd.reset`."""
        n, p = rows.numel(), self.num_agents
        if not p:
            return
        if self.cfg.cvm_agents is not None:  # scripted crossings
            init = torch.tensor(self.cfg.cvm_agents, dtype=torch.float32, device=self.device)
            self.pos[rows] = init[:, :2].expand(n, p, 2)
            self.vel[rows] = init[:, 2:].expand(n, p, 2)
            self.active[rows] = True
            return None  # a scripted encounter: the script owns the geometry
        self.pos[rows] = self._spawn(start, goal, gen)
        self.vel[rows] = self._random_vel(n, gen)
        self.active[rows] = True
        return self._crowding(rows, start, goal)

    def _random_vel(self, n: int, gen: torch.Generator) -> torch.Tensor:
        lo, hi = self.cfg.agent_speed_range
        ang = torch.rand(n, self.num_agents, generator=gen, device=self.device) * 2 * math.pi
        spd = lo + (hi - lo) * torch.rand(n, self.num_agents, generator=gen, device=self.device)
        return unit_vector(ang) * spd[..., None]

    def step(self, robot_pos, robot_cmd, robot_heading, gen, rows=None):
        """See :meth:`Crowd.step`."""
        if not self.num_agents:
            return
        self.pos = self.pos + self.vel * self.cfg.dt
        xmin, ymin, xmax, ymax = self.world.bounds
        out = (self.pos[..., 0] < xmin) | (self.pos[..., 0] > xmax) | (self.pos[..., 1] < ymin) | \
            (self.pos[..., 1] > ymax)
        # Respawn draws happen every step (fixed shape, no host sync); only leaving agents use them.
        # A respawn point closer than ``agent_respawn_clearance`` to the robot is refused: the agent
        # stays outside the map (inactive: unseen, untouchable) and tries again next step.
        b = self.pos.shape[0]
        new_pos, _ = self.spawner.draw((b, self.num_agents), gen)
        new_vel = self._random_vel(b, gen)
        clear = torch.linalg.vector_norm(new_pos - robot_pos[:, None], dim=-1) >= self.cfg.agent_respawn_clearance
        respawn = out & clear
        self.pos = torch.where(respawn[..., None], new_pos, self.pos)
        self.vel = torch.where(respawn[..., None], new_vel, self.vel)
        self.teleported = respawn
        self.active = ~(out & ~clear)


def _robot_force_params(cfg) -> dict:
    """The :class:`~trl_nav.sim.pedestrians.SocialForceParams` of the robot's force on pedestrians that see it."""
    a, b, d0, lam = cfg.agent_robot_sphere
    return dict(robot_force=cfg.agent_robot_force, robot_a=a, robot_b=b, robot_d0=d0, robot_lambda=lam)


def _robot_repeller(cfg, robot_pos, robot_cmd, robot_heading):
    """``(pos (B, 2), vel (B, 2))`` of the robot for pedestrians that see it (``agents_see_robot``), else None."""
    if not cfg.agents_see_robot:
        return None
    return robot_pos, heading_velocity(robot_cmd[:, 0], robot_heading)


class CrossingCrowd(Crowd):
    """Forced crossings of the speed sweep and the encounters (E5 / E6, :mod:`trl_nav.sim.crossings`); never
    respawned.

    Row ``i`` of the batch always plays case ``cases[i % len(cases)]``, so a batch of 12·k rows holds
    k jittered repetitions of every case. With ``crossing_model="cvm"`` (the paper's E5) agents keep their
    velocity whatever happens; E5's start outside the map at high speed and fly through the border walls
    (CVM avoids nothing), the lidar sees them only once they are inside. With ``"sfm"`` each agent is a
    social-force pedestrian whose desired velocity is its crossing velocity: it keeps to its line and
    speed unless walls, others or (``agents_see_robot``) the robot push it off, then returns to it
    (a person who notices the robot and yields; E6's people start inside the map).
    """

    def __init__(self, cfg, world, batch, device):
        super().__init__(cfg, world, batch, device)
        cases = torch.tensor(cfg.crossing_cases or range(E5_CASES), dtype=torch.long, device=device)
        self.case = cases[torch.arange(batch, device=device) % cases.numel()]
        self.sfm = cfg.crossing_model == "sfm"
        if self.sfm:
            self.params = SocialForceParams(tau=cfg.sfm_tau, v0_ped=cfg.sfm_v0_ped, sigma_ped=cfg.sfm_sigma_ped,
                                            max_speed=cfg.agent_max_speed, radius=cfg.agent_radius,
                                            **_robot_force_params(cfg))
            self.walls = world.segment_index(1.5).to(device)
            self.direction = torch.zeros(batch, self.num_agents, 2, device=device)
            self.v0 = torch.full((batch, self.num_agents), float(cfg.crossing_speed), device=device)
            self.STATE = (*Crowd.STATE, "direction")

    def reset(self, rows, start, goal, gen):
        """See :meth:`Crowd.reset`."""
        heading = torch.atan2(goal[:, 1] - start[:, 1], goal[:, 0] - start[:, 0])
        pos, vel, active = crossing_states(self.case[rows], start, heading, self.cfg.crossing_speed, gen,
                                           self.cfg.crossing_jitter, self.cfg.crossing_nominal_speed)
        self.pos[rows], self.vel[rows], self.active[rows] = pos, vel, active
        if self.sfm:
            self.direction[rows] = vel / torch.linalg.vector_norm(vel, dim=-1, keepdim=True).clamp_min(1e-9)
        return None  # the cases start outside the map by design (forced crossings)

    def step(self, robot_pos, robot_cmd, robot_heading, gen, rows=None):
        """See :meth:`Crowd.step`."""
        if not self.sfm:
            self.pos = self.pos + self.vel * self.cfg.dt
            return
        robot = _robot_repeller(self.cfg, robot_pos, robot_cmd, robot_heading)
        self.pos, self.vel = social_force_step(self.pos, self.vel, self.direction, self.v0, self.active,
                                               self.walls.candidates(self.pos), self.params, self.cfg.dt, robot,
                                               guard_subset=_guard_subset(self.pos, self.cfg))


def _guard_subset(pos: torch.Tensor, cfg) -> bool:
    """Whether the pedestrians' wall guard measures only the agents that can reach it: a host read (not compiled,
    not on an accelerator), and from 128 agents in all — below, the indexing costs more than the distances it
    skips (one robot, 20 agents: 464 against 389 µs per pedestrian step; 16 robots: 1.16 against 1.27 ms)."""
    return host_reads_ok(pos) and not cfg.compile and pos.shape[0] * pos.shape[1] >= 128


class SocialForceCrowd(Crowd):
    """Helbing–Molnár pedestrians following geodesic waypoints through the map (SPEC §3.1–3.3)."""

    #: ``stream``/``redraws``: each agent's target redraws come from its own stream (:mod:`trl_nav.sim.streams`;
    #: key drawn at reset, counter = redraws so far), so rows step apart and an agent's k-th target is the same
    #: whatever the robot does.
    STATE = (*Crowd.STATE, "v0", "target", "stream", "redraws", "sees")
    VERSION = "sfm-streams-1"  # per-agent target streams (the shared generator before)
    TARGET_TRIES = 8
    #: From how many agents (B x P) a compiled CPU step redraws only the arrived agents' targets (an opaque call of
    #: ~0.2 ms, ~0.6 ms when some arrived) instead of drawing for every agent in the graph (1.1 ms at 6,400 agents,
    #: ~25 ms at 102,400; the same targets either way). docs/performance.md, nineteenth session.
    REDRAW_SUBSET_MIN_AGENTS = 4096

    def __init__(self, cfg, world, batch, device):
        super().__init__(cfg, world, batch, device)
        self.params = SocialForceParams(tau=cfg.sfm_tau, v0_ped=cfg.sfm_v0_ped, sigma_ped=cfg.sfm_sigma_ped,
                                        max_speed=cfg.agent_max_speed, radius=cfg.agent_radius,
                                        neighbours=cfg.sfm_neighbours, cutoff_m=cfg.sfm_cutoff_m,
                                        **_robot_force_params(cfg))
        self.v0 = torch.zeros(batch, self.num_agents, device=device)
        self.target = torch.zeros(batch, self.num_agents, dtype=torch.long, device=device)
        self.stream = torch.zeros(batch, self.num_agents, dtype=torch.long, device=device)
        self.redraws = torch.zeros(batch, self.num_agents, dtype=torch.long, device=device)
        #: rows whose pedestrians see the robot (all unless ``agents_see_robot_p`` draws them per episode)
        self.sees = torch.ones(batch, dtype=torch.bool, device=device)
        self._sorted_walls = False
        if self.num_agents:
            self.field = WaypointField.for_map(world, cfg.agent_radius, device)
            self.walls = world.segment_index(1.5).to(device)
            # Long, uneven candidate lists (SLAM speckle, pools of maps; the lidar's rule): sorted, trimmed blocks.
            counts = self.walls.counts[self.walls.counts > 0].float()
            k = self.walls.cells.shape[1]
            self._sorted_walls = cfg.lidar_trim and not cfg.compile and k > 128 and k > 2 * float(counts.mean())
        self._sfm = torch.compile(social_force_step, dynamic=False) if cfg.compile else social_force_step

    def reset(self, rows, start, goal, gen):
        """See :meth:`Crowd.reset`."""
        n, p = rows.numel(), self.num_agents
        if not p:
            return
        pos, bad = self._spawn(start, goal, gen, with_bad=True)
        self.pos[rows] = pos
        self.vel[rows] = 0.0
        lo, hi = self.cfg.agent_speed_range
        self.v0[rows] = lo + (hi - lo) * torch.rand(n, p, generator=gen, device=self.device)
        self.target[rows] = self.field.draw_targets(pos, gen)
        self.active[rows] = True if self.cfg.agent_density_range is None else self._density_active(start, bad, gen)
        self.stream[rows] = stream_keys((n, p), gen, self.device)
        self.redraws[rows] = 0
        if self.cfg.agents_see_robot_p is not None:  # drawn last: without it the draws are those of before
            self.sees[rows] = torch.rand(n, generator=gen, device=self.device) < self.cfg.agents_see_robot_p
        return self._crowding(rows, start, goal)

    def step(self, robot_pos, robot_cmd, robot_heading, gen, rows=None):
        """See :meth:`Crowd.step`. Draws nothing from ``gen``: targets come from the agents' own streams."""
        if not self.num_agents:
            return
        if rows is not None and not rows.numel():
            return
        pick = (lambda t: t) if rows is None else (lambda t: t[rows])
        robot = _robot_repeller(self.cfg, robot_pos, robot_cmd, robot_heading)
        if robot is not None:
            robot = (pick(robot[0]), pick(robot[1]))
        pos, vel, v0, active = pick(self.pos), pick(self.vel), pick(self.v0), pick(self.active)
        target, stream, redraws = pick(self.target), pick(self.stream), pick(self.redraws)
        sees = None if self.cfg.agents_see_robot_p is None else pick(self.sees)
        direction, arrived = self.field.direction(pos, target)
        # Only the agents at their target draw a new one (a few per step, not B x P draws every step).
        # (On an accelerator: a dense draw merged in, no host read; trl_nav.sim.device.)
        # A compiled CPU step does the same through one opaque operator (WaypointField.redraw_arrived) once the
        # crowd is large enough for the dense draw in the graph to cost more than that call.
        tries = self.TARGET_TRIES
        if cpu_subsets_ok(arrived) and (not torch.compiler.is_compiling()
                                        or arrived.numel() >= self.REDRAW_SUBSET_MIN_AGENTS):
            target = self.field.redraw_arrived(pos, target, arrived, stream, redraws, tries)
        else:
            u = stream_uniform(stream, redraws, tries)
            target = torch.where(arrived, self.field.draw_targets(pos, tries=tries, u=u), target)
        redraws = redraws + arrived.long()
        sorted_walls = self._sorted_walls and host_reads_ok(pos)
        guard_subset = _guard_subset(pos, self.cfg)

        def block(r):  # rows are independent: cache-sized blocks, bit-identical to one call
            act = active[r]
            walls = functools.partial(nearest_walls_sorted, index=self.walls, mask=act) if sorted_walls \
                else self.walls.candidates(pos[r])
            return self._sfm(pos[r], vel[r], direction[r], v0[r], act, walls,
                             self.params, self.cfg.dt, None if robot is None else (robot[0][r], robot[1][r]),
                             guard_subset, None if sees is None else sees[r])

        # Cache blocks (a CPU matter) of at most sfm_chunk rows and, eager, sfm_block_pairs pairs; a compiled step
        # keeps the row blocks (each block is a copy of the crowd's graph).
        q = pos.shape[1] + (robot is not None)  # the pair sources: the others (and the robot)
        budget = 0 if torch.compiler.is_compiling() else self.cfg.sfm_block_pairs
        chunk = block_rows(pos.shape[0], self.cfg.sfm_chunk, budget, pos.shape[1] * q) if pos.device.type == "cpu" \
            else 0
        pos, vel = in_row_blocks(block, pos.shape[0], chunk)
        if rows is None:
            self.pos, self.vel, self.target, self.redraws = pos, vel, target, redraws
        else:  # the finished rows keep their state
            self.pos, self.vel = self.pos.index_copy(0, rows, pos), self.vel.index_copy(0, rows, vel)
            self.target = self.target.index_copy(0, rows, target)
            self.redraws = self.redraws.index_copy(0, rows, redraws)


class ReplayCrowd(Crowd):
    """Agents playing recorded trajectories (4-column text: frame, id, x, y [m]); inactive off-track.

    Each episode starts at a random time of the recording, drawn among ``replay_start_candidates``
    times so that no pedestrian present then is within ``agent_start_clearance`` of the robot's start
    or goal (rows where none qualifies are reported to the env, which draws another start/goal). The start
    times leave a whole episode (``max_steps``) of recording after them, so a crowd does not vanish before the
    episode's time limit; a recording shorter than one episode is warned about (its start times cover all of it).
    """

    STATE = ("t0", "t")

    def __init__(self, cfg, world, batch, device):
        super().__init__(cfg, world, batch, device)
        self.tracks: ReplayTracks = load_tracks(cfg.replay_file, cfg.replay_fps, cfg.dt, cfg.replay_offset,
                                                max_agents=self.num_agents, device=device)
        self.t = torch.zeros(batch, dtype=torch.long, device=device)
        self.t0 = torch.zeros(batch, dtype=torch.long, device=device)
        # Start times with a whole episode of recording after them (all of it when it is shorter than one).
        steps = self.tracks.num_steps
        self.start_span = steps - cfg.max_steps if steps > cfg.max_steps else max(1, steps)
        if steps < cfg.max_steps:
            log.warning("replay_file %s covers %d steps, fewer than one episode (max_steps = %d): its crowd ends "
                        "before the time limit", cfg.replay_file, self.tracks.num_steps, cfg.max_steps)

    def reset(self, rows, start, goal, gen):
        """See :meth:`Crowd.reset`."""
        n, c = rows.numel(), self.cfg.replay_start_candidates
        span = self.start_span
        cand = torch.randint(0, span, (n, c), generator=gen, device=self.device)
        pos, _, on = self.tracks.at(cand.reshape(-1))
        pos, on = pos.reshape(n, c, -1, 2), on.reshape(n, c, -1)
        ok = ~_crowds(pos, on, start[:, None], goal[:, None], self.cfg.agent_start_clearance)  # (n, c)
        first = ok.float().argmax(-1)  # the first clear candidate (0 when none: reported below)
        self.t0[rows] = cand.gather(1, first[:, None]).squeeze(1)
        self.t[rows] = 0
        self._apply()
        return ~ok.any(-1)

    def step(self, robot_pos, robot_cmd, robot_heading, gen, rows=None):
        """See :meth:`Crowd.step`."""
        prev = self.active
        self.t += 1
        self._apply()
        # A pedestrian entering the recording (or a slot taking its next track) appears; it is not
        # swept from wherever the slot was before. Slots keep a free step between tracks (load_tracks).
        self.teleported = self.active & ~prev

    def _after_reset_where(self) -> None:
        self._apply()

    def _apply(self) -> None:
        pos, vel, active = self.tracks.at(self.t0 + self.t)
        self.pos, self.vel, self.active = pos, vel, active


def crowd_class(cfg) -> type[Crowd]:
    """The crowd class for ``cfg.agent_model`` (the empty :class:`Crowd` when ``cfg.num_agents == 0``)."""
    if cfg.num_agents == 0:
        return Crowd
    return {"sfm": SocialForceCrowd, "cvm": ConstantVelocityCrowd, "replay": ReplayCrowd,
            "crossing": CrossingCrowd}[cfg.agent_model]


def crowd_version(cfg) -> str | None:
    """What a stored evaluation cell records of the crowd's law beyond its scenario and overrides: the crowd
    class's ``VERSION``, plus the robot's force on pedestrians that see it when that is not the HM β term
    (``agent_robot_force``: its default changed, so a cell whose overrides are the same can have other people)."""
    cls = crowd_class(cfg)
    social = cls is SocialForceCrowd or (cls is CrossingCrowd and cfg.crossing_model == "sfm")
    spherical, share = cfg.agent_robot_force == "spherical", cfg.agents_see_robot_p
    if not (social and cfg.agents_see_robot) or (not spherical and share is None):
        return cls.VERSION  # the laws the stored cells were measured with before the option existed
    law = "robot-hm" if not spherical else "robot-spherical({:g},{:g},{:g},{:g})".format(*cfg.agent_robot_sphere)
    return f"{cls.VERSION or 'crossing-sfm'}+{law}" + ("" if share is None else f"-p{share:g}")


def make_crowd(cfg, world: WorldMap, batch: int, device: torch.device) -> Crowd:
    """The crowd for ``cfg.agent_model`` (an empty crowd when ``cfg.num_agents == 0``)."""
    return crowd_class(cfg)(cfg, world, batch, device)
