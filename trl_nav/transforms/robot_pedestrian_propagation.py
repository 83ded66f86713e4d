"""ARP — Anticipative Robot and Pedestrian's Propagation (SPEC §5.2).

Every step: build a local map from the current scan (static polylines + isolated points) and the
tracked agents (CVM discs), roll the robot forward ``horizon`` steps with the same hybrid policy
(actor + SFM delta) batched over envs, and execute now the action the virtual robot took when it
was closest to an obstacle. Reads the scan (``lidar_real`` when APP runs, else ``lidar``), ``goal``,
``robot_vel``, ``agents`` and the hybrid ``action``; writes the action the env receives (inverse
path); the chosen roll-out step of the last call is kept on the transform as ``last_k`` for
inspection. Stateless across steps. Where the input carries ``episode_live`` ``(B,)`` (an evaluation's rows whose
first episode still runs, :func:`~trl_nav.envs.episodes.run_first_episodes`), the other rows keep the hybrid
action and cost no roll-out (the live rows' actions are those of a whole-batch roll-out up to float rounding:
see ``ARP_VERSION``).
"""

from __future__ import annotations

from contextlib import AbstractContextManager, ExitStack, nullcontext
from typing import TYPE_CHECKING

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule
from torch._dynamo import config as dynamo_config
from torch.fx.experimental import _config as fx_config

from trl_nav.envs.episodes import LIVE_KEY
from trl_nav.envs.observation import agent_keys
from trl_nav.sim.collision import point_wall_distance
from trl_nav.sim.device import host_reads_ok, live_rows
from trl_nav.sim.geometry import (
    absolute_agent_velocity,
    forward_velocity,
    noise_gate,
    quiet_scans,
    rotate_to_frame,
    scan_points,
)
from trl_nav.sim.kinematics import step_unicycle
from trl_nav.sim.lidar import beam_angles, cast_rays, cast_rays_windowed
from trl_nav.transforms.action_transform import ActionTransform
from trl_nav.transforms.social_force_delta import SocialForceDelta

#: Part of an evaluation cell's model id: a new version recomputes ARP's stored cells. ``arp-2``: an evaluation's
#: finished rows are not rolled out (the live rows' actions then differ from a whole-batch roll-out in the last
#: bits of float32: the vectorised transcendental kernels round the elements of a tensor's tail differently).
ARP_VERSION = "arp-2"
#: What ``compile="rollout"`` adds to it (its own cells: compiled kernels round otherwise than eager ones).
#: ``rollout-1``: the live rows only, over the compacted local map, with dynamic shapes.
ROLLOUT_VERSION = "rollout-1"
#: A compiled roll-out's rows, local-map columns and tracked agents are padded to at least this many (absent
#: entries, a repeated row): sizes 0 and 1 would each compile a graph of their own (dynamo's 0/1 specialisation).
MIN_COMPILED_SIZE = 2


#: What a gated ARP over people only (``gated``, ``min_over="moving_only"``) adds to it. ``people-rows-1``: the rows
#: that track nobody keep the hybrid action without a roll-out (what the roll-out would give them; the other rows'
#: actions then differ from a roll-out of every row in the last bits of float32, see ``ARP_VERSION``).
PEOPLE_ROWS_VERSION = "people-rows-1"


def arp_version(compile: bool | str = False, gated: bool = False, min_over: str = "any") -> str:
    """Which ARP computed a cell: :data:`ARP_VERSION`, with :data:`ROLLOUT_VERSION` for ``compile="rollout"`` and
    :data:`PEOPLE_ROWS_VERSION` for a gated ARP over people only."""
    v = f"{ARP_VERSION}+{ROLLOUT_VERSION}" if compile == "rollout" else ARP_VERSION
    return f"{v}+{PEOPLE_ROWS_VERSION}" if gated and min_over == "moving_only" else v


def local_map(ranges: torch.Tensor, angles: torch.Tensor, range_max: float, rel_pos: torch.Tensor,
              moving: torch.Tensor, agent_radius: float = 0.3, exclude_margin: float = 0.15, gap_m: float = 0.3,
              point_radius: float = 0.05, compact: bool = True, min_columns: int = 1
              ) -> tuple[torch.Tensor, torch.Tensor]:
    """Static geometry of a scan in the robot frame: segments ``(B, N-1, 4)`` between consecutive returns
    closer than ``gap_m`` and discs ``(B, N, 3)`` for isolated returns (absent entries are far away / r = 0);
    returns near a moving tracked agent are left out (the agent is a disc of its own). ``compact``: the present
    entries first and the columns no row uses dropped, keeping at least ``min_columns`` (where the host may read
    them; False: the fixed shapes)."""
    pts, ret = scan_points(ranges, angles, range_max)
    d = torch.linalg.vector_norm(pts[:, :, None, :] - rel_pos[:, None, :, :], dim=-1)
    ret = ret & ~((d < agent_radius + exclude_margin) & moving[:, None, :]).any(-1)
    link = ret[:, 1:] & ret[:, :-1] & (torch.linalg.vector_norm(pts[:, 1:] - pts[:, :-1], dim=-1) < gap_m)
    far = torch.full_like(pts[:, 1:], 1e6)
    segs = torch.cat((torch.where(link[..., None], pts[:, :-1], far),
                      torch.where(link[..., None], pts[:, 1:], far)), -1)
    linked = torch.zeros_like(ret)
    linked[:, 1:] |= link
    linked[:, :-1] |= link
    iso = ret & ~linked
    discs = torch.cat((pts, torch.where(iso, point_radius, 0.0)[..., None]), -1)
    if not compact:
        return segs, discs
    return _compact(segs, link, min_columns), _compact(discs, iso, min_columns)


def _compact(x: torch.Tensor, keep: torch.Tensor, min_columns: int = 1) -> torch.Tensor:
    """Move the kept entries of ``x`` ``(B, M, F)`` to the front (stable) and drop the columns no row keeps
    (at least ``min_columns`` stay, at most M). The dropped ones are absent padding, so every hit and distance is
    unchanged; the roll-out then casts against the few isolated returns instead of all N beams (one host read: on
    an accelerator all columns stay, trl_nav.sim.device)."""
    if not host_reads_ok(keep):  # the absent entries are already far away / of radius 0
        return x
    n = min(max(int(keep.sum(-1).max()) if keep.numel() else 0, min_columns, 1), x.shape[1])
    order = torch.argsort((~keep).to(torch.int8), dim=1, stable=True)[:, :n]
    return x.gather(1, order[..., None].expand(-1, -1, x.shape[-1]))


class RobotPedestrianPropagation(ActionTransform):
    """ARP on top of the hybrid action (needs the policy to roll the virtual robot forward).

    Args:
        policy: the actor (TensorDict module reading ``lidar``, ``goal``; θ_n = 1).
        sfm: the hybrid correction applied inside the roll-out (default :class:`SocialForceDelta`).
        horizon: n virtual steps (SPEC: 20).
        min_over: ``any`` obstacle (default) or ``moving_only`` (SPEC's name: the tracked people, moving or standing,
            not the walls) define the minimum distance.
        gated: only override when the roll-out predicts a collision or a clearance below R_r + ``gate_margin``.
        gate_margin: the clearance [m] beyond the robot's radius below which a gated ARP overrides (0: only a
            predicted collision) [PROP].
        max_noise_m: stand down above this lidar noise [PROP] (0: never), as AT's gate does: where the scan's own
            noise estimate (:func:`~trl_nav.sim.geometry.scan_noise`) exceeds it, the local map and
            the tracks read from that scan say little, and the hybrid action passes (without a roll-out).
        dt, robot_radius, agent_radius, range_max, num_beams, fov_deg, goal_tolerance: world constants.
        moving_speed: agents faster than this are propagated; slower ones are static obstacles [m/s].
        compile: ``True`` (or ``"casts"``): fuse the roll-out's ray casting with ``torch.compile(dynamic=True)``
            (faster at large B on CPU, slower at B = 1; compiles once, see docs/performance.md); ``"rollout"``: each
            virtual step whole (cast, policy, SFM delta, clearance, kinematics) as one ``torch.compile`` graph with
            dynamic shapes, over the live rows and the compacted local map (padded to :data:`MIN_COMPILED_SIZE`;
            compiles once per configuration and process, and raises rather than fall back to eager at dynamo's
            recompile limit). Not bit-identical to eager (ranges differ by ~1e-5 m: the compiled square root is
            correctly rounded, the eager one is not), so its cells are its own (:func:`arp_version`).
    """

    if TYPE_CHECKING:  # buffers (register_buffer), for the type checker; TorchScript must not see them
        angles: torch.Tensor

    def __init__(self, policy, sfm: SocialForceDelta | None = None, horizon: int = 20, min_over: str = "any",
                 gated: bool = False, dt: float = 0.2, robot_radius: float = 0.3, agent_radius: float = 0.3,
                 range_max: float = 5.0, num_beams: int = 64, fov_deg: float = 220.0, goal_tolerance: float = 0.3,
                 moving_speed: float = 0.1, compile: bool = False, gate_margin: float = 0.3,
                 max_noise_m: float = 0.0) -> None:
        # Reads what the policy reads (its roll-out restarts from the current observation), the scan (the real one
        # under ``lidar_real`` where APP left it), the tracked agents, the robot's velocity and the goal; writes
        # only the action (inv).
        policy_keys = [k for k in getattr(policy, "in_keys", []) if k not in ("lidar", "goal")]
        super().__init__(in_keys=["lidar", "lidar_real", *agent_keys(), "robot_vel", "goal", *policy_keys], out_keys=[],
                         in_keys_inv=["action"], out_keys_inv=["action"])
        if min_over not in ("any", "moving_only"):
            raise ValueError(f"min_over must be 'any' or 'moving_only', got {min_over!r}")
        self.policy = policy
        self.sfm = sfm or SocialForceDelta(dt=dt)
        if gate_margin < 0:
            raise ValueError(f"gate_margin must be >= 0 [m], got {gate_margin}")
        self.max_noise_m = noise_gate(max_noise_m)
        self.horizon, self.min_over, self.gated, self.gate_margin = int(horizon), min_over, gated, float(gate_margin)
        self.dt, self.robot_radius, self.agent_radius, self.range_max = dt, robot_radius, agent_radius, range_max
        self.goal_tolerance, self.moving_speed = goal_tolerance, moving_speed
        self.register_buffer("angles", beam_angles(num_beams, fov_deg))
        self.last_k: torch.Tensor | None = None
        if compile not in (False, True, "casts", "rollout"):
            raise ValueError(f"ARP compile must be false, true / 'casts' or 'rollout', got {compile!r}")
        self._cast = torch.compile(cast_rays, dynamic=True) if compile in (True, "casts") else None
        #: ``compile="rollout"``: one virtual step as one graph (dynamic shapes: live rows, compacted map).
        self._rollout = compile == "rollout"
        self._compiled = torch.compile(self._virtual_step, dynamic=True) if self._rollout else None
        # The roll-out calls a plain (lidar, goal) -> action TensorDictModule's network on tensors (the same
        # forward, without the TensorDict round trip 20 times per step); any other policy gets a TensorDict.
        self._direct = isinstance(policy, TensorDictModule) and list(policy.in_keys) == ["lidar", "goal"] \
            and list(policy.out_keys) == ["action"]

    def _virtual(self, *args):
        """One roll-out step: :meth:`_virtual_step`, compiled under ``compile="rollout"`` (called inside
        :meth:`_compile_settings`)."""
        return self._virtual_step(*args) if self._compiled is None else self._compiled(*args)

    def _compile_settings(self) -> AbstractContextManager:
        """Where the compiled roll-out runs: without duck sizing (dims that happen to be equal would otherwise be
        guarded equal and recompile when they part, so a cell's graph would depend on what the process computed
        before), and with an error where dynamo would give up compiling and run the rest eagerly (other values,
        silently). Entered once per roll-out (~55 µs), not per virtual step."""
        if self._compiled is None:
            return nullcontext()
        stack = ExitStack()
        stack.enter_context(fx_config.patch(use_duck_shape=False))  # type: ignore[attr-defined]  # installed at import
        stack.enter_context(dynamo_config.patch(fail_on_recompile_limit_hit=True))
        return stack

    def _virtual_step(self, apos, pose, vel, live, mask, v_abs, segs, discs, goal):
        """One step of the roll-out: the virtual robot at ``pose`` ``(R, 3)`` (last command ``vel``, still ``live``)
        scans the local map (``segs``, ``discs``) and the tracked agents at ``apos`` ``(R, K, 2)`` (``mask``, absolute
        velocities ``v_abs``), takes the hybrid action toward ``goal`` ``(R, 2)`` and moves. Returns the action, its
        clearance (inf once the roll-out has ended), the next pose and liveness. A function of its arguments alone:
        ``compile="rollout"`` compiles it whole."""
        b, dev = pose.shape[0], pose.device
        # Eager on CPU: each of the local map's short segments and small discs against the few beams that can
        # touch it (the same ranges as every beam; a host read), else every beam (an accelerator, a compiled step).
        cast = self._cast or (cast_rays_windowed if host_reads_ok(pose) else cast_rays)
        agent_discs = torch.cat((apos, torch.where(mask, self.agent_radius, 0.0)[..., None]), -1)
        circles = torch.cat((agent_discs, discs), 1)
        lidar = cast(pose[:, :2], pose[:, 2], self.angles, self.range_max, segs, circles)
        delta = goal - pose[:, :2]
        bearing = torch.atan2(delta[:, 1], delta[:, 0]) - pose[:, 2]
        bearing = torch.atan2(torch.sin(bearing), torch.cos(bearing))
        goal_obs = torch.stack((delta.norm(dim=-1), bearing), -1)
        if self._direct:  # a plain (lidar, goal) -> action module: its network on the tensors
            a = self.policy.module(lidar, goal_obs)
        else:
            a = self.policy(TensorDict._new_unsafe({"lidar": lidar, "goal": goal_obs}, batch_size=torch.Size([b]),
                                                   device=dev))["action"]
        # Hybrid correction from the virtual agents, seen from the virtual robot (and its virtual scan: the
        # obstacle term), from tensors: what the transform's inv writes.
        rel = rotate_to_frame(apos - pose[:, None, :2], pose[:, 2, None])
        va = rotate_to_frame(v_abs, pose[:, 2, None])
        own = forward_velocity(vel[:, 0])[:, None]
        a = self.sfm.corrected(a, rel, va - own, mask, vel, lidar)
        d_agent = torch.linalg.vector_norm(rel, dim=-1) - self.agent_radius
        d_agent = d_agent.masked_fill(~mask, float("inf"))
        d_agent = d_agent.amin(-1) if d_agent.shape[1] else torch.full((b,), float("inf"), device=dev)
        if self.min_over == "any":
            d_static = point_wall_distance(pose[:, :2], segs)
            d_disc = (torch.linalg.vector_norm(discs[..., :2] - pose[:, None, :2], dim=-1) - discs[..., 2])
            d_disc = d_disc.masked_fill(discs[..., 2] <= 0, float("inf")).amin(-1)
            d = torch.minimum(d_agent, torch.minimum(d_static, d_disc))
        else:
            d = d_agent
        d = torch.where(d > 1e5, torch.full_like(d, float("inf")), d)  # only the far-away padding
        clear = torch.where(live, d, torch.full_like(d, float("inf")))
        pose = step_unicycle(pose, a, self.dt)
        reached = torch.linalg.vector_norm(goal - pose[:, :2], dim=-1) <= self.goal_tolerance
        return a, clear, pose, live & (d >= self.robot_radius) & ~reached

    @torch.no_grad()
    def _inv_call(self, td: TensorDictBase) -> TensorDictBase:
        # Rows whose episode is over (``episode_live`` False, written by run_first_episodes) keep the hybrid action:
        # nothing reads what they do, and the roll-out is ARP's whole cost (a host read, so on CPU only).
        live = td.get(LIVE_KEY, None)
        if self.gated and self.min_over == "moving_only":
            # Gated over people only, ARP overrides only where the roll-out comes within the margin of a tracked
            # person: a row that tracks nobody keeps the hybrid action, and needs no roll-out.
            people = td["agents", "mask"].any(-1)
            live = people if live is None else live.reshape(-1) & people
        quiet = None
        if self.max_noise_m > 0:  # too noisy a scan to predict from: the hybrid action (and, on CPU, no roll-out)
            quiet = quiet_scans(self.real_scan(td)[..., -self.angles.shape[0]:], self.range_max, self.max_noise_m)
            live = quiet if live is None else live.reshape(-1) & quiet
        rows = live_rows(live)
        if rows is not None:
            chosen = td["action"].clone()
            kstar = torch.zeros(chosen.shape[0], dtype=torch.long, device=chosen.device)
            if rows.numel():
                c, k = self._choose(td.select(*self.in_keys, "action", strict=False)[rows])  # the declared keys
                chosen, kstar = chosen.index_put((rows,), c), kstar.index_put((rows,), k)
        else:
            chosen, kstar = self._choose(td)
            if quiet is not None:  # every row was rolled out (an accelerator): the noisy ones stand down here
                chosen = torch.where(quiet[:, None], chosen, td["action"])
                kstar = torch.where(quiet, kstar, 0)
        self.last_k = kstar
        td.set("action", chosen)
        return td

    def _choose(self, td: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        """The action ARP executes now ``(R, 2)`` and the roll-out step it was taken from ``(R,)``, for the rows
        of ``td``."""
        scan = self.real_scan(td)
        n = self.angles.shape[0]
        if scan.shape[-1] != n:
            raise ValueError(f"ARP rolls the policy on single scans: needs θ_n = 1 ({n} beams), got {scan.shape[-1]}")
        if self._rollout and 0 < scan.shape[0] < MIN_COMPILED_SIZE:  # one row: rolled out twice, the first kept
            twice, kstar = self._choose(torch.cat([td] * MIN_COMPILED_SIZE))
            return twice[:1], kstar[:1]
        b, dev = scan.shape[0], scan.device
        ag = td["agents"]
        rel_pos, rel_vel, mask = ag["rel_pos"], ag["rel_vel"], ag["mask"]
        if self._rollout and rel_pos.shape[1] < MIN_COMPILED_SIZE:  # absent agents (masked out) up to the minimum
            pad = MIN_COMPILED_SIZE - rel_pos.shape[1]
            rel_pos, rel_vel = (torch.cat((x, x.new_zeros(b, pad, 2)), 1) for x in (rel_pos, rel_vel))
            mask = torch.cat((mask, mask.new_zeros(b, pad)), 1)
        v_r = td["robot_vel"]
        v_abs = absolute_agent_velocity(rel_vel, v_r[:, 0])
        moving = mask & (torch.linalg.vector_norm(v_abs, dim=-1) > self.moving_speed)
        segs, discs = local_map(scan, self.angles, self.range_max, rel_pos, moving, self.agent_radius,
                                min_columns=MIN_COMPILED_SIZE if self._rollout else 1)
        gd, gb = td["goal"][:, -2], td["goal"][:, -1]
        goal = torch.stack((gd * torch.cos(gb), gd * torch.sin(gb)), -1)
        pose = torch.zeros(b, 3, device=dev)
        vel = v_r.clone()
        live = torch.ones(b, dtype=torch.bool, device=dev)
        actions, clear = [], []
        with self._compile_settings():
            for k in range(self.horizon):
                apos = rel_pos + k * self.dt * v_abs * moving[..., None]
                a, d, pose, live = self._virtual(apos, pose, vel, live, mask, v_abs, segs, discs, goal)
                actions.append(a)
                clear.append(d)
                vel = a
        acts = torch.stack(actions, 1)
        dk = torch.stack(clear, 1)
        kstar = dk.argmin(1)  # ties → smallest k
        kstar = torch.where(torch.isfinite(dk.amin(1)), kstar, 0)  # nothing in sight: act now
        chosen = acts.gather(1, kstar[:, None, None].expand(-1, 1, 2)).squeeze(1)
        if self.gated:
            threat = dk.amin(1) < self.robot_radius + self.gate_margin
            chosen = torch.where(threat[:, None], chosen, td["action"])
        return chosen, kstar
