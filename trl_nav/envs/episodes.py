"""Run a policy for exactly one episode per env row and collect each row's outcome."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

from trl_nav.sim.geometry import point_segment_distance, unit_vector, wrap_angle

OUTCOMES = ("success", "collision", "timeout")
#: ``(B,)`` bool written into the input of every step by :func:`run_first_episodes`: rows whose first episode
#: still runs. Nothing a finished row does reaches another row (the pedestrians draw from per-agent streams), so
#: the env's crowd steps only these rows and transforms may skip the others' work (ARP's roll-out does).
LIVE_KEY = "episode_live"


@dataclass
class EpisodeResults:
    """Per-episode outcome of a batch of first episodes.

    Attributes:
        outcome: ``(B,)`` 0 success, 1 collision, 2 timeout.
        steps: ``(B,)`` episode length [steps].
        ret: ``(B,)`` undiscounted return.
        collision_agent: ``(B,)`` the collision was with an agent (else wall, when outcome == 1).
        min_agent_dist: ``(B,)`` minimum robot–agent centre distance [m] (inf without agents).
        path_length: ``(B,)`` distance driven [m].
        intrusions: ``{"0.45": (B,), "1.2": (B,)}`` steps with an agent closer than that (centre to centre) [m].
        start: ``(B, 2)`` start position [m]; goal: ``(B, 2)`` goal position [m].
        dv_sum, dw_sum: ``(B,)`` sums over the episode's steps of |Δv| [m/s] and |Δω| [rad/s] of the
            executed command (the robot starts at rest), for smoothness per step.
        contact: collision forensics of episodes that ended in an agent collision (NaN / False elsewhere),
            about the agent nearest the robot at contact, each ``(B,)``: ``bearing`` [rad] in the robot
            frame, ``robot_closing`` / ``agent_closing`` [m/s] each one's speed toward the other, and
            ``seen_last_s`` whether it was inside the lidar's range and field of view at any step of the
            last second before contact. Of episodes that ended against the map (NaN / False elsewhere), about
            the map point nearest the robot at contact: ``wall_bearing`` [rad] from the robot's heading before
            the step, ``wall_area_m2`` the size of the blocked region hit (a wall or a post; :meth:`~trl_nav.sim.
            world_map.WorldMap.obstacle_area_m2`), ``wall_in_scan`` whether the last noise-free scan before the
            step showed it (a beam within one spacing of its bearing returning within 0.25 m of its distance),
            ``wall_in_fov`` whether its bearing lies inside the lidar's field of view, and ``wall_speed`` the
            commanded forward speed [m/s].
    """

    outcome: torch.Tensor
    steps: torch.Tensor
    ret: torch.Tensor
    collision_agent: torch.Tensor
    min_agent_dist: torch.Tensor
    path_length: torch.Tensor
    intrusions: dict
    start: torch.Tensor
    goal: torch.Tensor
    dv_sum: torch.Tensor
    dw_sum: torch.Tensor
    contact: dict

    def rates(self) -> dict[str, float]:
        """SR, CR, TR in percent."""
        n = max(1, self.outcome.numel())
        return {k: 100.0 * float((self.outcome == i).sum()) / n for k, i in zip(("SR", "CR", "TR"), range(3))}


@torch.no_grad()
def run_first_episodes(env: EnvBase, policy, max_steps: int | None = None, on_step=None) -> EpisodeResults:
    """Step ``env`` (B rows) with ``policy`` until every row finished its first episode.

    Args:
        env: a (transformed) :class:`NavEnv`, already seeded.
        policy: a TensorDict module writing ``action`` (run in deterministic mode).
        max_steps: safety bound (default: the env's ``max_steps``).
        on_step: optional callable ``(tensordict_after_step, finished_mask)`` per step (rendering, logging).
    """
    base = env.base_env if hasattr(env, "base_env") else env
    b = env.batch_size[0]
    dev = env.device
    limit = max_steps or base.cfg.max_steps
    outcome = torch.full((b,), -1, dtype=torch.long, device=dev)
    steps = torch.zeros(b, dtype=torch.long, device=dev)
    ret = torch.zeros(b, device=dev)
    col_agent = torch.zeros(b, dtype=torch.bool, device=dev)
    min_d = torch.full((b,), float("inf"), device=dev)
    path = torch.zeros(b, device=dev)
    intr = {"0.45": torch.zeros(b, dtype=torch.long, device=dev), "1.2": torch.zeros(b, dtype=torch.long, device=dev)}
    dv = torch.zeros(b, device=dev)
    dw = torch.zeros(b, device=dev)
    td: TensorDictBase = env.reset()
    start = td["truth", "robot_pose"][:, :2].clone()
    goal = td["truth", "goal_pos"].clone()
    prev_cmd = td["robot_vel"].clone()
    cfg = base.cfg
    p = td["truth", "agent_pos"].shape[1]
    window = max(1, int(round(1.0 / cfg.dt)))  # steps in the last second
    seen = torch.zeros(b, p, window, dtype=torch.bool, device=dev)  # ring of per-agent visibility
    nan = torch.full((b,), float("nan"), device=dev)
    contact = {"bearing": nan.clone(), "robot_closing": nan.clone(), "agent_closing": nan.clone(),
               "seen_last_s": torch.zeros(b, dtype=torch.bool, device=dev),
               "wall_bearing": nan.clone(), "wall_area_m2": nan.clone(), "wall_speed": nan.clone(),
               "wall_in_scan": torch.zeros(b, dtype=torch.bool, device=dev),
               "wall_in_fov": torch.zeros(b, dtype=torch.bool, device=dev)}
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(limit + 1):
            live = outcome < 0
            prev_pose = td["truth", "robot_pose"]
            prev_xy = prev_pose[:, :2]
            prev_scan = base.ranges
            td.set(LIVE_KEY, live)
            td = policy(td)
            # No resets: finished rows keep stepping with frozen outcomes (their pedestrians stand still), so every
            # model consumes the env's generator identically (paired evaluation: same noise draws per episode).
            td = env.step(td)
            nxt = td["next"]
            if on_step is not None:
                on_step(td, ~live)
            done = nxt["done"].reshape(b)
            ret += torch.where(live, nxt["reward"].reshape(b), 0.0)
            steps += live.long()
            cmd = nxt["robot_vel"]  # the executed (v, ω) after transforms, saturation and actuator noise
            change = (cmd - prev_cmd).abs()
            dv += torch.where(live, change[:, 0], 0.0)
            dw += torch.where(live, change[:, 1], 0.0)
            prev_cmd = cmd
            path += torch.where(live, torch.linalg.vector_norm(nxt["truth", "robot_pose"][:, :2] - prev_xy, dim=-1),
                                0.0)
            apos = nxt["truth", "agent_pos"]
            if apos.shape[1]:
                pose = nxt["truth", "robot_pose"]
                rel = apos - pose[:, None, :2]
                dist = torch.linalg.vector_norm(rel, dim=-1)
                bearing = wrap_angle(torch.atan2(rel[..., 1], rel[..., 0]) - pose[:, None, 2])
                visible = (dist <= cfg.range_max + cfg.agent_radius) & \
                    (bearing.abs() <= math.radians(cfg.fov_deg) / 2)
                seen = torch.cat((seen[..., 1:], visible[..., None]), -1)
                d = dist.amin(-1)
                min_d = torch.where(live, torch.minimum(min_d, d), min_d)
                for k, v in intr.items():
                    v += (live & (d < float(k))).long()
            ev = nxt["events"]
            this = torch.where(ev["success"], 0, torch.where(ev["collision_wall"] | ev["collision_agent"], 1, 2))
            finish = live & done
            outcome = torch.where(finish, this, outcome)
            col_agent = torch.where(finish, ev["collision_agent"], col_agent)
            if apos.shape[1]:
                hit = finish & ev["collision_agent"]
                j = dist.argmin(-1, keepdim=True)  # the agent nearest at contact
                unit = rel.gather(1, j[..., None].expand(-1, -1, 2))[:, 0] / \
                    dist.gather(1, j).clamp_min(1e-6)
                heading = unit_vector(pose[:, 2])
                v_robot = nxt["robot_vel"][:, :1] * heading
                v_agent = nxt["truth", "agent_vel"].gather(1, j[..., None].expand(-1, -1, 2))[:, 0]
                for key, value in (("bearing", bearing.gather(1, j)[:, 0]),
                                   ("robot_closing", (v_robot * unit).sum(-1)),
                                   ("agent_closing", -(v_agent * unit).sum(-1)),
                                   ("seen_last_s", seen.gather(1, j[..., None].expand(-1, -1, window))[:, 0]
                                    .any(-1))):
                    contact[key] = torch.where(hit, value, contact[key])
            wall_hit = finish & ev["collision_wall"] & ~ev["collision_agent"]
            if bool(wall_hit.any()):
                _wall_contact(base, wall_hit, prev_pose, nxt["truth", "robot_pose"], prev_scan, nxt["robot_vel"],
                              contact)
            if bool((outcome >= 0).all()):
                break
            td = step_mdp(td)
    outcome = torch.where(outcome < 0, 2, outcome)
    return EpisodeResults(outcome.cpu(), steps.cpu(), ret.cpu(), col_agent.cpu(), min_d.cpu(), path.cpu(),
                          {k: v.cpu() for k, v in intr.items()}, start.cpu(), goal.cpu(), dv.cpu(), dw.cpu(),
                          {k: v.cpu() for k, v in contact.items()})


def _wall_contact(base, hit: torch.Tensor, prev_pose: torch.Tensor, pose: torch.Tensor, scan: torch.Tensor,
                  cmd: torch.Tensor, contact: dict) -> None:
    """Fill ``contact``'s wall entries for the rows ``hit`` (see :class:`EpisodeResults`): the map point nearest
    the robot after the step, seen from the pose before it."""
    rows = hit.nonzero().flatten()
    segs = torch.as_tensor(base.world.segments, dtype=torch.float32, device=pose.device)
    dist_to_seg, closest = point_segment_distance(pose[rows, None, :2], segs)
    point = closest.gather(1, dist_to_seg.argmin(-1)[:, None, None].expand(-1, 1, 2))[:, 0]
    rel = point - prev_pose[rows, :2]
    bearing = wrap_angle(torch.atan2(rel[:, 1], rel[:, 0]) - prev_pose[rows, 2])
    dist = torch.linalg.vector_norm(rel, dim=-1)
    angles = base.beam_angles
    spacing = (angles[1] - angles[0]).abs() if angles.numel() > 1 else torch.tensor(math.pi)
    near = (wrap_angle(angles[None, :] - bearing[:, None]).abs() <= spacing)
    in_scan = ((scan[rows] <= dist[:, None] + 0.25) & near).any(-1)
    in_fov = bearing.abs() <= math.radians(base.cfg.fov_deg) / 2
    area = torch.as_tensor(base.world.obstacle_area_m2(point.double().cpu().numpy()), dtype=torch.float32,
                           device=pose.device)
    for key, value in (("wall_bearing", bearing), ("wall_area_m2", area), ("wall_in_scan", in_scan),
                       ("wall_in_fov", in_fov), ("wall_speed", cmd[rows, 0])):
        contact[key] = contact[key].index_put((rows,), value.to(contact[key].dtype))
