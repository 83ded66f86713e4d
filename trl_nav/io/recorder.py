"""Record episodes as a ROS 2 bag in MCAP storage (opens in Foxglove and ROS 2 tools).

Topics (frames: ``map`` world, ``base_link`` robot):
``/scan`` (sensor_msgs/LaserScan, what the robot's lidar gave), ``/scan_app`` (the scan with APP
circles, when APP runs), ``/odom`` (nav_msgs/Odometry), ``/cmd_vel`` (geometry_msgs/Twist),
``/agents``, ``/app_circles``, ``/goal``, ``/map_walls`` (visualization_msgs/MarkerArray), ``/tf``
(tf2_msgs/TFMessage) and ``/trl_nav/episode`` (std_msgs/String, JSON: scenario, seed, outcome).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from mcap_ros2.writer import Writer

from trl_nav.atomic import atomic_write
from trl_nav.envs.episodes import OUTCOMES, run_first_episodes
from trl_nav.io.ros_msgs import MSGDEFS

DT_NS = 200_000_000


def _stamp(t_ns: int, frame: str) -> dict:
    return {"stamp": {"sec": t_ns // 1_000_000_000, "nanosec": t_ns % 1_000_000_000}, "frame_id": frame}


def _quat(yaw: float) -> dict:
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}


def _twist(v: float, w: float) -> dict:
    return {"linear": {"x": v, "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": w}}


def _marker(t_ns, frame, ns, mid, mtype, x=0.0, y=0.0, scale=(0.6, 0.6, 0.1), color=(0.2, 0.7, 0.2, 0.9),
            points=(), yaw=0.0, text=""):
    return {"header": _stamp(t_ns, frame), "ns": ns, "id": mid, "type": mtype, "action": 0,
            "pose": {"position": {"x": x, "y": y, "z": 0.0}, "orientation": _quat(yaw)},
            "scale": dict(zip("xyz", scale)), "color": dict(zip("rgba", color)),
            "lifetime": {"sec": 0, "nanosec": 300_000_000}, "frame_locked": False,
            "points": [{"x": float(px), "y": float(py), "z": 0.0} for px, py in points], "colors": [],
            "texture_resource": "", "texture": {"header": _stamp(t_ns, frame), "format": "", "data": b""},
            "uv_coordinates": [], "text": text, "mesh_resource": "", "mesh_file": {"filename": "", "data": b""},
            "mesh_use_embedded_materials": False}


def record_episodes(env, policy, out: str | Path, scenario: str, seed: int) -> Path:
    """Run the first episode of row 0 of ``env`` with ``policy`` and write it to ``out`` atomically."""
    base = env.base_env
    cfg = base.cfg
    angles = base.beam_angles.cpu()
    steps: list[dict] = []

    def grab(td, finished):
        if bool(finished[0]):
            return
        n = td["next"]
        steps.append({"pose": n["truth", "robot_pose"][0].tolist(), "goal": n["truth", "goal_pos"][0].tolist(),
                      "scan": n.get("lidar_real", n["lidar"])[0, -cfg.num_beams:].tolist(),
                      "scan_app": n["lidar"][0, -cfg.num_beams:].tolist() if "lidar_real" in n.keys() else None,
                      "cmd": base.commanded[0].tolist(), "executed": n["robot_vel"][0].tolist(),
                      "agents": n["truth", "agent_pos"][0].tolist(),
                      "circles": n["app_circles"][0].tolist() if "app_circles" in n.keys() else []})

    res = run_first_episodes(env, policy, on_step=grab)
    outcome = OUTCOMES[int(res.outcome[0])]
    def write(tmp: str) -> None:
        with open(tmp, "wb") as f:
            w = Writer(f)
            schemas = {k: w.register_msgdef(k, v) for k, v in MSGDEFS.items()}
            scan_kw = dict(angle_min=float(angles[0]), angle_max=float(angles[-1]),
                           angle_increment=float(angles[1] - angles[0]), time_increment=0.0, scan_time=cfg.dt,
                           range_min=0.0, range_max=cfg.range_max, intensities=[])
            walls = [p for s in base.world.segments.tolist() for p in ((s[0], s[1]), (s[2], s[3]))]
            w.write_message("/map_walls", schemas["visualization_msgs/msg/MarkerArray"],
                            {"markers": [_marker(0, "map", "walls", 0, 5, scale=(0.05, 0.05, 0.05),
                                                 color=(0.1, 0.1, 0.1, 1.0), points=walls)]}, 0, 0)
            for i, s in enumerate(steps):
                t = (i + 1) * DT_NS
                x, y, yaw = s["pose"]
                w.write_message("/scan", schemas["sensor_msgs/msg/LaserScan"],
                                {"header": _stamp(t, "base_link"), **scan_kw, "ranges": s["scan"]}, t, t)
                if s["scan_app"] is not None:
                    w.write_message("/scan_app", schemas["sensor_msgs/msg/LaserScan"],
                                    {"header": _stamp(t, "base_link"), **scan_kw, "ranges": s["scan_app"]}, t, t)
                # REP-105: map -> odom (identity: the simulator's odometry does not drift) -> base_link;
                # /cmd_vel is the policy's command, /trl_nav/executed_vel what the robot did (saturated,
                # actuator noise), which is also the odometry's twist.
                twist = _twist(*s["cmd"])
                executed = _twist(*s["executed"])
                w.write_message("/cmd_vel", schemas["geometry_msgs/msg/Twist"], twist, t, t)
                w.write_message("/trl_nav/executed_vel", schemas["geometry_msgs/msg/Twist"], executed, t, t)
                w.write_message("/odom", schemas["nav_msgs/msg/Odometry"], {
                    "header": _stamp(t, "odom"), "child_frame_id": "base_link",
                    "pose": {"pose": {"position": {"x": x, "y": y, "z": 0.0}, "orientation": _quat(yaw)},
                             "covariance": [0.0] * 36},
                    "twist": {"twist": executed, "covariance": [0.0] * 36}}, t, t)
                w.write_message("/tf", schemas["tf2_msgs/msg/TFMessage"], {"transforms": [
                    {"header": _stamp(t, "map"), "child_frame_id": "odom",
                     "transform": {"translation": {"x": 0.0, "y": 0.0, "z": 0.0}, "rotation": _quat(0.0)}},
                    {"header": _stamp(t, "odom"), "child_frame_id": "base_link",
                     "transform": {"translation": {"x": x, "y": y, "z": 0.0}, "rotation": _quat(yaw)}}]}, t, t)
                agents = [_marker(t, "map", "agents", j, 3, ax, ay, (2 * cfg.agent_radius,) * 2 + (1.7,))
                          for j, (ax, ay) in enumerate(s["agents"])]
                w.write_message("/agents", schemas["visualization_msgs/msg/MarkerArray"], {"markers": agents}, t, t)
                c, sn = math.cos(yaw), math.sin(yaw)
                circles = [_marker(t, "map", "app", j, 3, x + c * cx - sn * cy, y + sn * cx + c * cy,
                                   (2 * r, 2 * r, 0.05), (1.0, 0.6, 0.0, 0.5))
                           for j, (cx, cy, r) in enumerate(s["circles"]) if r > 0]
                w.write_message("/app_circles", schemas["visualization_msgs/msg/MarkerArray"], {"markers": circles},
                                t, t)
                gx, gy = s["goal"]
                w.write_message("/goal", schemas["visualization_msgs/msg/MarkerArray"], {"markers": [
                    _marker(t, "map", "goal", 0, 3, gx, gy, (0.6, 0.6, 0.05), (0.9, 0.0, 0.8, 0.8))]}, t, t)
            meta = {"scenario": scenario, "seed": seed, "outcome": outcome, "steps": len(steps),
                    "env_version": base.version}
            w.write_message("/trl_nav/episode", schemas["std_msgs/msg/String"], {"data": json.dumps(meta)},
                            (len(steps) + 1) * DT_NS, (len(steps) + 1) * DT_NS)
            w.finish()

    return atomic_write(out, write, suffix=".mcap.tmp")


