"""``NavEnv``: the batched point-to-point navigation task of the paper as a TorchRL ``EnvBase``.

The env is a thin shell: it keeps the world state as tensors and calls the kernels of
:mod:`trl_nav.sim` (kinematics, lidar, collision, reward, sampling) and a crowd model.
"""

from __future__ import annotations

import math
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from trl_nav.envs.config import ENV_VERSION, NavEnvConfig
from trl_nav.envs.crowds import make_crowd
from trl_nav.envs.episodes import LIVE_KEY
from trl_nav.envs.pd_cache import DiskPairStore
from trl_nav.maps import load_pool
from trl_nav.sim.collision import swept_disc_distance, swept_wall_distance
from trl_nav.sim.device import host_reads_ok, live_rows
from trl_nav.sim.geodesic import GeodesicDistance
from trl_nav.sim.geometry import heading_velocity, point_segment_distance, rotate_to_frame, wrap_angle
from trl_nav.sim.goals import GoalSampler
from trl_nav.sim.kinematics import step_unicycle
from trl_nav.sim.lidar import beam_angles, cast_rays, cast_rays_chunked, cast_rays_sorted, make_ray_caster
from trl_nav.sim.reward import TERMS, p2p_reward
from trl_nav.sim.sampling import SamplingError
from trl_nav.typed_config import require

TRUTH_KEYS = ("robot_pose", "goal_pos", "agent_pos", "agent_vel")
#: [PROP] Episodes of a pool on an accelerator (``NavEnvConfig.episode_pool = None``), per goal mode: a PD pool is
#: planned with the RRT once per seed and goal range.
POOL_DEFAULT = {"ed": 4096, "pd": 1024}


class NavEnv(EnvBase):
    """Batched P2P navigation among pedestrians (SPEC §1, §3, §7).

    Observation keys: ``lidar`` (B, N) [m]; ``goal`` (B, 2) = (distance [m], bearing [rad]) in the
    robot frame; ``robot_vel`` (B, 2) last executed (v, ω); ``("agents", "rel_pos" | "rel_vel")``
    (B, K, 2) robot frame and ``("agents", "mask")`` (B, K) for agents inside the lidar's range
    and field of view; privileged world-frame ``("truth", ...)``; weighted ``("reward_terms", ...)``
    summing to the reward; ``("events", "success" | "collision_wall" | "collision_agent")``.

    Args:
        config: a :class:`NavEnvConfig` (defaults: the training map, static, ED goals).
        batch_size: number of robots B.
        device: torch device.
        seed: optional seed (else call :meth:`set_seed`).
    """

    batch_locked = True

    def __init__(self, config: NavEnvConfig | None = None, batch_size: int = 1,
                 device: torch.device | str = "cpu", seed: int | None = None) -> None:
        require(isinstance(batch_size, int) and not isinstance(batch_size, bool) and batch_size >= 1, "batch_size",
                "an integer >= 1 (robots)", batch_size)
        super().__init__(device=device, batch_size=torch.Size([batch_size]))
        self.cfg = cfg = config or NavEnvConfig()
        if cfg.flush_denormal:
            # exp(−d/B) of far pedestrian pairs and walls underflows to float32 subnormals, which this CPU
            # handles far more slowly; flushing them to zero changes no sum they enter (they lie far below
            # one ulp of it). Process-wide, like every torch float mode.
            torch.set_flush_denormal(True)
        self.version = ENV_VERSION
        self.world = load_pool(cfg.map_names, unknown_is_free=cfg.unknown_is_free)
        self.beam_angles = beam_angles(cfg.num_beams, cfg.fov_deg).to(self.device)
        # The angles actually cast: ``lidar_subrays`` per beam, evenly over its sector, min-pooled in _scan.
        self._cast_angles = self.beam_angles
        if cfg.lidar_subrays > 1:
            spacing = math.radians(cfg.fov_deg) / max(cfg.num_beams - 1, 1)
            offs = ((torch.arange(cfg.lidar_subrays, device=self.device) + 0.5) / cfg.lidar_subrays - 0.5) * spacing
            self._cast_angles = (self.beam_angles[:, None] + offs).reshape(-1)
        step_reach = max(abs(cfg.v_min), cfg.v_max) * cfg.dt
        self.far_index = self.world.segment_index(cfg.range_max).to(self.device)
        # Sorted, trimmed ray-casting blocks pay where the lists are long and uneven (SLAM maps, pools of maps);
        # on a plain plan (train: 60 segments at most) the extra calls cost more than the padding they skip.
        counts = self.far_index.counts[self.far_index.counts > 0].float()
        k = self.far_index.cells.shape[1]
        self._trim = cfg.lidar_trim and not cfg.compile and k > 128 and k > 2 * float(counts.mean())
        self.near_index = self.world.segment_index(cfg.robot_radius + step_reach + 0.5).to(self.device)
        store = DiskPairStore(version=ENV_VERSION) if cfg.pd_cache and cfg.goal_mode == "pd" else None
        self.goals = GoalSampler(self.world, cfg, self.device, store=store)
        self.crowd = make_crowd(cfg, self.world, batch_size, self.device)
        b = batch_size
        self.pose = torch.zeros(b, 3, device=self.device)
        self.goal_pos = torch.zeros(b, 2, device=self.device)
        self.vel = torch.zeros(b, 2, device=self.device)
        self.v_cap = torch.full((b,), cfg.v_max, device=self.device)  # this episode's speed limit (randomised)
        self.commanded = torch.zeros(b, 2, device=self.device)  # last action received (see _step)
        self.steps = torch.zeros(b, dtype=torch.long, device=self.device)
        self.goal_dist = torch.zeros(b, device=self.device)
        # Path distance to the goal, only for the ``geodesic`` progress reward (never observed).
        self.geodesic = None
        if cfg.reward.distg_mode == "geodesic":
            # Cells a robot centre can be in without colliding keep R_r; their bilinear corners lie
            # within √2 cells, hence the margin.
            margin = max(cfg.robot_radius - 1.5 * self.world.raster_res_m, 0.0)
            self.geodesic = GeodesicDistance(self.world, b, margin, self.device, cfg.reward.path_inflation_m,
                                             cfg.reward.path_inflation_cost)
            self.path_dist = torch.zeros(b, device=self.device)
        self.rng = torch.Generator(device=self.device)
        self._cast = make_ray_caster(cfg.compile)
        # Row blocks keep a CPU core's caches warm; on an accelerator they would only add kernel launches.
        self._lidar_chunk = cfg.lidar_chunk if self.device.type == "cpu" else 0
        self._swept = torch.compile(swept_wall_distance, dynamic=False) if cfg.compile else swept_wall_distance
        self.ranges = torch.full((b, cfg.num_beams), cfg.range_max, device=self.device)  # last noise-free scan
        self._last_tracked: tuple[torch.Tensor, ...] | None = None  # the last step's tracked people (see _reset)
        # Episodes drawn once on the device and indexed by resets (NavEnvConfig.episode_pool; see _reset_where).
        self.pool_size = cfg.episode_pool if cfg.episode_pool is not None else \
            0 if self.device.type == "cpu" else POOL_DEFAULT[cfg.goal_mode]
        self._pool: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None
        #: Reset rows that found no episode clear of the crowd (pooled resets count them on the device instead
        #: of raising at once; :meth:`check_resets` raises).
        self.unresolved_resets = torch.zeros((), dtype=torch.long, device=self.device)
        self._make_spec()
        # The whole step as one graph (a bound method: dynamo reads and writes the state tensors as graph inputs and
        # outputs; shapes are fixed by the batch, hence ``dynamic=False``). On CPU with inductor's C++ wrapper: the
        # Python one costs more per call than the graph's kernels at B = 1 (0.97 against 0.67 ms per env step on the
        # empty map with 20 people; docs/performance.md).
        self._goal_noisy = cfg.goal_noise_std[0] > 0 or cfg.goal_noise_std[1] > 0
        self._fused = None
        if cfg.compile_step:
            options: dict[str, Any] | None = {"cpp_wrapper": True} if self.device.type == "cpu" else None
            self._fused = torch.compile(self._world_step, dynamic=False, options=options)
        self.set_seed(0 if seed is None else seed)

    # ----------------------------------------------------------------- specs
    def _make_spec(self) -> None:
        cfg, b, dev = self.cfg, self.batch_size, self.device
        n, k, p = cfg.num_beams, cfg.max_tracked, cfg.num_agents
        diag = math.hypot(*self.world.size_m)
        vec = lambda *s: Unbounded(shape=(*b, *s), device=dev)
        self.observation_spec = Composite(
            lidar=Bounded(0.0, cfg.range_max, shape=(*b, n), device=dev),
            goal=Bounded(torch.tensor([0.0, -math.pi], device=dev).expand(*b, 2),
                         torch.tensor([diag * 2, math.pi], device=dev).expand(*b, 2), shape=(*b, 2), device=dev),
            robot_vel=Bounded(torch.tensor([cfg.v_min, -cfg.w_max], device=dev).expand(*b, 2),
                              torch.tensor([cfg.v_max, cfg.w_max], device=dev).expand(*b, 2), shape=(*b, 2),
                              device=dev),
            agents=Composite(rel_pos=Bounded(-cfg.range_max - cfg.agent_radius, cfg.range_max + cfg.agent_radius,
                                             shape=(*b, k, 2), device=dev),
                             rel_vel=vec(k, 2), mask=Binary(n=k, shape=(*b, k), device=dev, dtype=torch.bool),
                             shape=b, device=dev),
            truth=Composite(robot_pose=vec(3), goal_pos=vec(2), agent_pos=vec(p, 2), agent_vel=vec(p, 2),
                            shape=b, device=dev),
            reward_terms=Composite({t: vec() for t in TERMS}, shape=b, device=dev),
            events=Composite({e: Binary(shape=(*b,), device=dev, dtype=torch.bool)
                              for e in ("success", "collision_wall", "collision_agent")}, shape=b, device=dev),
            shape=b, device=dev,
        )
        low = torch.tensor([cfg.v_min, -cfg.w_max], device=dev)
        high = torch.tensor([cfg.v_max, cfg.w_max], device=dev)
        self.action_spec = Bounded(low.expand(*b, 2), high.expand(*b, 2), shape=(*b, 2), device=dev)
        self.reward_spec = Unbounded(shape=(*b, 1), device=dev)
        flag = lambda: Binary(n=1, shape=(*b, 1), device=dev, dtype=torch.bool)
        self.done_spec = Composite(done=flag(), terminated=flag(), truncated=flag(), shape=b, device=dev)

    def set_goal_distance_range(self, low_m: float, high_m: float) -> None:
        """Draw the next episodes' goals at a distance in ``[low_m, high_m]`` (Euclidean for ED goals, along
        the path for PD goals): a training curriculum; the scenario's own range otherwise."""
        if not 0 < low_m <= high_m:
            raise ValueError(f"goal distance range must satisfy 0 < low <= high [m], got ({low_m}, {high_m})")
        self.goals.dist_range = (float(low_m), float(high_m))
        self._pool = None  # a pool of episodes is drawn again for the new range at the next reset

    def check_resets(self) -> None:
        """Raise :class:`SamplingError` if a pooled reset left rows with a start or goal crowded by pedestrians
        (a host read: call it outside the step loop, e.g. where a trainer logs)."""
        n = int(self.unresolved_resets)
        if n:
            raise SamplingError(f"map {self.world.name!r}: {n} pooled reset(s) found no episode of the pool with "
                                f"start and goal {self.cfg.agent_start_clearance} m (agent_start_clearance) clear "
                                f"of every pedestrian; the crowd is too dense for this clearance")

    def _set_seed(self, seed: int | None) -> None:
        self.rng.manual_seed(int(seed) if seed is not None else 0)
        self._pool = None  # same seed, same pool of episodes

    # ----------------------------------------------------------------- core
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        b, cfg = self.batch_size[0], self.cfg
        mask = tensordict["_reset"].reshape(b) if tensordict is not None and "_reset" in tensordict.keys() else None
        if mask is not None and self.pool_size:  # the resets inside a roll-out: no host read (a first one: afresh)
            return self._reset_where(mask)
        if mask is not None:
            rows = mask.nonzero().squeeze(-1)
        else:
            rows = torch.arange(b, device=self.device)
        if rows.numel():
            start, goal, heading = self._draw_episodes(rows.numel())
            self._reset_crowd(rows, start, goal, heading)
            self.pose[rows] = torch.cat((start, heading[:, None]), -1)
            self.goal_pos[rows] = goal
            self.vel[rows] = 0.0
            self.steps[rows] = 0
            lo, hi = cfg.v_max_scale_range
            if (lo, hi) != (1.0, 1.0):  # domain randomisation of the speed limit (no draw when off)
                u = torch.rand(rows.numel(), generator=self.rng, device=self.device)
                self.v_cap[rows] = cfg.v_max * (lo + (hi - lo) * u)
            self.goal_dist[rows] = torch.linalg.vector_norm(goal - start, dim=-1)
            if self.geodesic is not None:
                self.geodesic.set_goals(rows, goal)
                self.path_dist[rows] = self.geodesic(self.pose[:, :2])[rows]
            # Only the reset rows need a new scan; the others keep theirs. Out of place: the scan
            # returned by the step that ended these episodes must keep describing its own state.
            self.ranges = self.ranges.index_put((rows,), self._scan(rows))
        return self._reset_observation(
            (lambda old: tuple(t.index_put((rows,), n) for t, n in zip(old, self._tracked(rows))))
            if rows.numel() < b else None)

    def _reset_observation(self, merge) -> TensorDictBase:
        """What a reset returns. The rows that keep their episode keep the people they tracked at the step just
        before (their state has not changed since): ``merge(last_tracked)`` puts in the reset rows' people tracked
        anew (None: every row is tracked anew)."""
        b = self.batch_size[0]
        zeros = torch.zeros(b, device=self.device)
        false = torch.zeros(b, dtype=torch.bool, device=self.device)
        tracked, self._last_tracked = self._last_tracked, None
        tracked = merge(tracked) if tracked is not None and merge is not None and self.crowd.num_agents else None
        return self._observation(self.ranges, {t: zeros for t in TERMS}, false, false, false, tracked)

    def _reset_where(self, mask: torch.Tensor, rounds: int = 16) -> TensorDictBase:
        """Reset the rows where ``mask`` ``(B,)`` with episodes of the pool, making no host read (issue 16): every
        row draws an entry (uniformly, with replacement) and the same kernels run for all rows, merged with
        ``torch.where``; a row whose start or goal the new crowd crowds draws other entries for a fixed number of
        ``rounds`` (those left are counted in :attr:`unresolved_resets`). The pool is drawn at the first such
        reset after a new seed or goal range, by the host sampler (the law of a fresh draw)."""
        b, cfg, dev = self.batch_size[0], self.cfg, self.device
        if self._pool is None:  # once per seed and goal range (host-side planning, outside the step loop)
            self._pool = self._draw_episodes(self.pool_size)
            if self.geodesic is not None:
                self.geodesic.use_pool(self._pool[1])
        n = self._pool[0].shape[0]
        entry = torch.randint(0, n, (b,), generator=self.rng, device=dev)
        start, goal, heading = (t[entry] for t in self._pool)
        crowded = self.crowd.reset_where(mask, start, goal, self.rng)
        if crowded is not None:
            for _ in range(rounds):  # a fixed count: no host read decides when to stop
                entry = torch.where(crowded, torch.randint(0, n, (b,), generator=self.rng, device=dev), entry)
                start, goal, heading = (t[entry] for t in self._pool)
                crowded = crowded & self.crowd.crowding(start, goal)
            self.unresolved_resets += crowded.sum()
        m2 = mask[:, None]
        self.pose = torch.where(m2, torch.cat((start, heading[:, None]), -1), self.pose)
        self.goal_pos = torch.where(m2, goal, self.goal_pos)
        self.vel = torch.where(m2, 0.0, self.vel)
        self.steps = torch.where(mask, 0, self.steps)
        lo, hi = cfg.v_max_scale_range
        if (lo, hi) != (1.0, 1.0):
            u = torch.rand(b, generator=self.rng, device=dev)
            self.v_cap = torch.where(mask, cfg.v_max * (lo + (hi - lo) * u), self.v_cap)
        self.goal_dist = torch.where(mask, torch.linalg.vector_norm(goal - start, dim=-1), self.goal_dist)
        if self.geodesic is not None:
            self.geodesic.assign(mask, entry)
            self.path_dist = torch.where(mask, self.geodesic(self.pose[:, :2]), self.path_dist)
        if host_reads_ok(mask):  # on CPU only the reset rows are cast (the same ranges; the draws are the same)
            rows = mask.nonzero().squeeze(-1)
            if rows.numel():
                self.ranges = self.ranges.index_put((rows,), self._scan(rows))  # out of place, as in _reset
        else:
            self.ranges = torch.where(m2, self._scan(), self.ranges)
        return self._reset_observation(lambda old: tuple(torch.where(mask.view(-1, *(1,) * (t.dim() - 1)), n, t)
                                                         for t, n in zip(old, self._tracked())))

    def _draw_episodes(self, n: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``n`` (start, goal, heading) episodes: the scripted one, or sampled from the goal sampler."""
        if self.cfg.fixed_start is not None:
            fs = torch.tensor(self.cfg.fixed_start, device=self.device).expand(n, 3)
            goal = torch.tensor(self.cfg.fixed_goal, device=self.device).expand(n, 2)
            return fs[:, :2].clone(), goal.clone(), fs[:, 2].clone()
        start, goal = self.goals.sample(n, self.rng)
        heading = (torch.rand(n, generator=self.rng, device=self.device) * 2 - 1) * math.pi
        return start, goal, heading

    def _reset_crowd(self, rows: torch.Tensor, start: torch.Tensor, goal: torch.Tensor, heading: torch.Tensor,
                    rounds: int = 16) -> None:
        """Reset the crowd of ``rows``; rows whose start or goal a pedestrian crowds draw new episodes
        (bounded rounds; ``start``/``goal``/``heading`` are updated in place)."""
        crowded = self.crowd.reset(rows, start, goal, self.rng)
        for _ in range(rounds):
            if crowded is None or not bool(crowded.any()):
                return
            sub = crowded.nonzero().squeeze(-1)
            s, g, h = self._draw_episodes(sub.numel())
            start[sub], goal[sub], heading[sub] = s, g, h
            again = self.crowd.reset(rows[sub], s, g, self.rng)
            crowded = torch.zeros_like(crowded) if again is None else torch.zeros_like(crowded).index_put((sub,), again)
        if crowded is not None and bool(crowded.any()):
            raise SamplingError(f"map {self.world.name!r}: {int(crowded.sum())} episode(s) found no start and goal "
                                f"{self.cfg.agent_start_clearance} m (agent_start_clearance) clear of every "
                                f"pedestrian after {rounds} rounds; the crowd is too dense for this clearance")

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        cfg = self.cfg
        action = tensordict["action"].detach().to(self.device)
        # The step's draws, in their order (actuator, then observed-goal noise), before the world moves: the world
        # step itself draws nothing, so that it compiles as one graph (a generator breaks a graph).
        act_noise = self._standard_normal() if cfg.actuator_noise_std > 0 else None
        goal_noise = self._standard_normal() if self._goal_noisy else None
        if self._fused is not None:  # NavEnvConfig.compile_step: one graph, every row
            return self._fused(action, None, act_noise, goal_noise)
        # An evaluation's unfinished rows (one host read; not compiled: a kernel per subset shape): the others need
        # no crowd or lidar.
        rows = None if cfg.compile else live_rows(tensordict.get(LIVE_KEY, None))
        return self._world_step(action, rows, act_noise, goal_noise)

    def _world_step(self, action: torch.Tensor, rows: torch.Tensor | None = None, act_noise: torch.Tensor | None = None,
                    goal_noise: torch.Tensor | None = None) -> TensorDictBase:
        """One step of the world for the command ``action`` (B, 2): the crowd (of ``rows`` only, default all), the
        robot, collisions, the scan, the reward and the next observation, with the step's standard-normal draws
        ``act_noise`` and ``goal_noise`` (B, 2) when those noises are on. A function of the env's state tensors and
        its arguments alone, so that :attr:`NavEnvConfig.compile_step` compiles it whole."""
        cfg = self.cfg
        self.commanded = action  # the command as sent (after any strategy), before actuator noise and limits
        if act_noise is not None:
            action = action + cfg.actuator_noise_std * act_noise
        low, high = self.action_spec.space.low, self.action_spec.space.high
        action = torch.maximum(torch.minimum(action, high), low)  # the actuators saturate
        if cfg.v_max_scale_range != (1.0, 1.0):  # this episode's (randomised) speed limit
            action = torch.stack((torch.minimum(action[:, 0], self.v_cap), action[:, 1]), -1)

        p0 = self.pose[:, :2]
        q0 = self.crowd.pos.clone()
        self.crowd.step(p0, self.vel, self.pose[:, 2], self.rng, rows)
        new_pose = step_unicycle(self.pose, action, cfg.dt)
        p1 = new_pose[:, :2]

        walls = self.near_index.candidates(p0)
        col_wall = self._swept(p0, p1, walls) < cfg.robot_radius
        if self.crowd.num_agents:
            # Respawned / newly appearing agents did not travel from q0: they stand at their new position.
            q0 = torch.where(self.crowd.teleported[..., None], self.crowd.pos, q0)
            dmin = swept_disc_distance(p0, p1, q0, self.crowd.pos)
            col_agent = ((dmin < cfg.robot_radius + cfg.agent_radius) & self.crowd.active).any(-1)
        else:
            col_agent = torch.zeros_like(col_wall)
        collided = col_wall | col_agent
        path = torch.cat((p0, p1), -1)
        reached = (point_segment_distance(self.goal_pos, path)[0] <= cfg.goal_tolerance) & ~collided

        self.pose = new_pose
        prev_omega = self.vel[:, 1]
        self.vel = action
        self.steps += 1
        prev = self.goal_dist
        self.goal_dist = torch.linalg.vector_norm(self.goal_pos - p1, dim=-1)
        # Finished rows keep their last scan (the same ranges for the others: rows are cast independently).
        self.ranges = ranges = self._scan() if rows is None else self.ranges.index_copy(0, rows, self._scan(rows))
        if self.geodesic is None:
            dist, prev_dist = self.goal_dist, prev
        else:  # progress along the shortest path; no shaping on a step that ends inside an obstacle
            prev_dist = self.path_dist
            d = self.geodesic(p1)
            self.path_dist = dist = torch.where(torch.isfinite(d), d, prev_dist)
        terms = p2p_reward(cfg.reward, dist, prev_dist, ranges.amin(-1), action[:, 1], collided, reached,
                           prev_omega)
        terminated = collided | reached
        truncated = (self.steps >= cfg.max_steps) & ~terminated
        out = self._observation(ranges, terms, reached, col_wall, col_agent, noise=goal_noise)
        self._last_tracked = tuple(out["agents", k].clone() for k in ("rel_pos", "rel_vel", "mask"))
        out.set("reward", torch.stack(list(terms.values()), 0).sum(0)[:, None])
        out.set("terminated", terminated[:, None])
        out.set("truncated", truncated[:, None])
        out.set("done", (terminated | truncated)[:, None])
        return out

    # ----------------------------------------------------------------- helpers
    def _scan(self, rows: torch.Tensor | None = None) -> torch.Tensor:
        """Noise-free lidar at the current poses (of ``rows``, default all) against walls and active agents."""
        cfg = self.cfg
        pose = self.pose if rows is None else self.pose[rows]
        circles = None
        if self.crowd.num_agents:
            pos, active = (self.crowd.pos, self.crowd.active) if rows is None else \
                (self.crowd.pos[rows], self.crowd.active[rows])
            r = torch.where(active, cfg.agent_radius, 0.0)
            circles = torch.cat((pos, r[..., None]), -1)
        cast = self._cast if rows is None else cast_rays
        host = host_reads_ok(pose)
        chunk = self._lidar_chunk
        # Eager on CPU: rows ordered by their list's length, each block over its longest list and the pedestrians
        # its robots can reach (the same ranges) — blocks of 4 on long, uneven lists (``_trim``), else blocks of
        # ``chunk`` once there are several (1.2-1.5x on the cast at B >= 256).
        several = cfg.lidar_trim and cast is cast_rays and 0 < chunk < pose.shape[0]
        if host and (self._trim or several):
            r = cast_rays_sorted(pose[:, :2], pose[:, 2], self._cast_angles, cfg.range_max, self.far_index, circles,
                                 chunk, block=4 if self._trim else chunk, cull=True)
        else:  # one block, the fused kernel or an accelerator: every cell's full list
            segs = self.far_index.candidates(pose[:, :2])
            r = cast_rays_chunked(cast, pose[:, :2], pose[:, 2], self._cast_angles, cfg.range_max, segs,
                                  circles, chunk, cull=cast is cast_rays and host)
        if cfg.lidar_subrays > 1:  # each beam: the nearest return in its sector
            r = r.reshape(r.shape[0], cfg.num_beams, cfg.lidar_subrays).amin(-1)
        return r

    def _tracked(self, rows: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Up to K active agents inside range and FOV, nearest first, in the robot frame (of ``rows``, default all)."""
        cfg, k = self.cfg, self.cfg.max_tracked
        b = self.batch_size[0] if rows is None else rows.numel()
        if not self.crowd.num_agents:
            z = torch.zeros(b, k, 2, device=self.device)
            return z, z.clone(), torch.zeros(b, k, dtype=torch.bool, device=self.device)
        pose, pos, avel, active = self.pose, self.crowd.pos, self.crowd.vel, self.crowd.active
        robot_vel = self._robot_world_vel()
        if rows is not None:
            pose, pos, avel, active, robot_vel = pose[rows], pos[rows], avel[rows], active[rows], robot_vel[rows]
        phi = pose[:, 2]
        rel = rotate_to_frame(pos - pose[:, None, :2], phi[:, None])
        rvel = rotate_to_frame(avel - robot_vel[:, None], phi[:, None])
        dist = torch.linalg.vector_norm(rel, dim=-1)
        bearing = torch.atan2(rel[..., 1], rel[..., 0])
        visible = active & (dist <= cfg.range_max + cfg.agent_radius) & \
            (bearing.abs() <= math.radians(cfg.fov_deg) / 2)
        key = torch.where(visible, dist, torch.full_like(dist, float("inf")))
        kk = min(k, key.shape[1])
        order = key.topk(kk, dim=-1, largest=False).indices
        mask = visible.gather(1, order)
        rel_k = rel.gather(1, order[..., None].expand(-1, -1, 2)) * mask[..., None]
        vel_k = rvel.gather(1, order[..., None].expand(-1, -1, 2)) * mask[..., None]
        if kk < k:
            pad = torch.zeros(b, k - kk, 2, device=self.device)
            rel_k, vel_k = torch.cat((rel_k, pad), 1), torch.cat((vel_k, pad), 1)
            mask = torch.cat((mask, torch.zeros(b, k - kk, dtype=torch.bool, device=self.device)), 1)
        return rel_k, vel_k, mask

    def _standard_normal(self) -> torch.Tensor:
        """A ``(B, 2)`` standard-normal draw from the env's generator (the actuator and the observed-goal noise)."""
        return torch.randn(self.batch_size[0], 2, generator=self.rng, device=self.device)

    def _robot_world_vel(self) -> torch.Tensor:
        phi = self.pose[:, 2]
        return heading_velocity(self.vel[:, 0], phi)

    def _observation(self, ranges, terms, success, col_wall, col_agent, tracked=None, noise=None) -> TensorDict:
        """The observation TensorDict; ``noise`` (B, 2): the standard-normal draw of the observed goal's noise
        (drawn here when it is on and not given)."""
        cfg, b = self.cfg, self.batch_size
        delta = self.goal_pos - self.pose[:, :2]
        dist = torch.linalg.vector_norm(delta, dim=-1)
        bearing = wrap_angle(torch.atan2(delta[:, 1], delta[:, 0]) - self.pose[:, 2])
        if self._goal_noisy:
            if noise is None:
                noise = self._standard_normal()
            dist = (dist + cfg.goal_noise_std[0] * noise[:, 0]).clamp_min(0.0)
            bearing = wrap_angle(bearing + cfg.goal_noise_std[1] * noise[:, 1])
        rel, rvel, mask = self._tracked() if tracked is None else tracked
        # Every value above already has the batch shape and the env's device: the TensorDicts skip their
        # per-entry validation (``_new_unsafe``, as TorchRL's own gym wrapper builds its outputs), a large
        # share of a small batch's step.
        new, dev = TensorDict._new_unsafe, self.device
        return new({
            "lidar": ranges,
            "goal": torch.stack((dist, bearing), -1),
            "robot_vel": self.vel.clone(),
            "agents": new({"rel_pos": rel, "rel_vel": rvel, "mask": mask}, batch_size=b, device=dev),
            "truth": new({"robot_pose": self.pose.clone(), "goal_pos": self.goal_pos.clone(),
                          "agent_pos": self.crowd.pos.clone(), "agent_vel": self.crowd.vel.clone()},
                         batch_size=b, device=dev),
            "reward_terms": new(dict(terms), batch_size=b, device=dev),
            "events": new({"success": success, "collision_wall": col_wall, "collision_agent": col_agent},
                          batch_size=b, device=dev),
        }, batch_size=b, device=dev)
