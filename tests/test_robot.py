"""Robot runtime: LaserScan conversion, MCAP reading errors, replay over the real recording."""

import math

import pytest
import torch

from trl_nav.io.mcap import BagError, iter_messages
from trl_nav.robot.scan import ScanLayout, goal_polar, laserscan_to_policy

BAG = "scans/leg_tracker_positive_1/positive_1.mcap"


def test_laserscan_resampling_invalid_returns_and_mount_yaw():
    n = 720
    inc = 2 * math.pi / n
    ranges = [8.0] * n
    for i in range(n):
        a = -math.pi + i * inc
        if abs(a) < 0.05:
            ranges[i] = 2.0  # an object straight ahead
    ranges[10] = float("inf")
    ranges[11] = float("nan")
    ranges[12] = 0.0
    scan, covered = laserscan_to_policy(ranges, -math.pi, inc, 0.05, 10.0)
    assert scan.shape == (64,) and covered.all()
    assert float(scan[31]) == pytest.approx(2.0) and float(scan[32]) == pytest.approx(2.0)
    assert float(scan.max()) == 5.0 and float(scan.min()) == pytest.approx(2.0)
    # Mounted 90° to the left: the object ahead of the sensor is at +90° for the robot (beam ~ 58).
    scan, _ = laserscan_to_policy(ranges, -math.pi, inc, 0.05, 10.0, mount_yaw=math.pi / 2)
    assert float(scan[31]) == 5.0 and float(scan.min()) == pytest.approx(2.0)
    assert int(scan.argmin()) == 57  # round((90 + 110) / (220 / 63))
    # A reversed scan (negative increment) gives the same result as the forward one.
    fwd, _ = laserscan_to_policy(ranges, -math.pi, inc, 0.05, 10.0)
    rev, _ = laserscan_to_policy(ranges[::-1], -math.pi + (n - 1) * inc, -inc, 0.05, 10.0)
    assert torch.equal(fwd, rev)


def test_narrow_sensor_reports_uncovered_beams():
    scan, covered = laserscan_to_policy([3.0] * 91, -math.pi / 4, math.pi / 180, 0.1, 10.0)
    assert 0 < int(covered.sum()) < 64 and float(scan[~covered].min()) == 5.0
    with pytest.raises(ValueError, match="angle_increment"):
        laserscan_to_policy([1.0], 0.0, 0.0, 0.1, 10.0)


def test_goal_polar():
    d, b = goal_polar((1.0, 1.0), (0.0, 0.0, math.pi / 2))
    assert d == pytest.approx(math.sqrt(2)) and b == pytest.approx(-math.pi / 4)


def test_real_recording_reads_and_converts(real_data):
    msgs = list(iter_messages(real_data / BAG, "/right_scan"))
    assert len(msgs) == 400
    _, m = msgs[0]
    assert len(m.ranges) == 768
    scan, covered = laserscan_to_policy(m.ranges, m.angle_min, m.angle_increment, m.range_min, m.range_max,
                                        ScanLayout())
    assert covered.all() and (scan > 0).all() and (scan <= 5.0).all()


def test_broken_bags_fail_clearly(real_data, tmp_path):
    data = (real_data / BAG).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 3])  # inside the first (compressed) chunk: nothing to recover
    with pytest.raises(BagError, match="truncated or corrupt.*no message on topic 'right_scan' could be recovered"):
        list(iter_messages(cut, "right_scan"))
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 100)
    with pytest.raises(BagError):
        list(iter_messages(junk, "right_scan"))
    with pytest.raises(BagError, match="no topic '/scan'; topics: right_scan"):
        list(iter_messages(real_data / BAG, "/scan"))
    with pytest.raises(BagError, match="not found"):
        list(iter_messages(tmp_path / "none.mcap", "/scan"))


def test_replay_over_the_real_recording(real_data, tmp_path):
    from trl_nav.io.export import DeployableActor
    from trl_nav.models.networks import ActorNet
    from trl_nav.robot.replay import replay_bag

    torch.manual_seed(0)
    model = DeployableActor(ActorNet(), 64, 1)
    rows = replay_bag(real_data / BAG, "right_scan", (4.0, 0.0), model, out_csv=tmp_path / "c.csv",
                      gif=tmp_path / "r.gif", max_frames=10)
    assert len(rows) == 400
    assert all(-0.2 <= r["v_mps"] <= 1.0 and -1.0 <= r["omega_radps"] <= 1.0 for r in rows)
    assert (tmp_path / "c.csv").read_text().count("\n") == 401 and (tmp_path / "r.gif").exists()


def test_controller_runs_the_exported_pipeline_on_real_scans(real_data, tmp_path):
    from trl_nav.io.export import PlannerPipeline
    from trl_nav.models.networks import ActorNet
    from trl_nav.robot.controller import NavController

    torch.manual_seed(0)
    torch.jit.save(torch.jit.script(PlannerPipeline(ActorNet())), str(tmp_path / "p.ts"))
    ctrl = NavController(tmp_path / "p.ts")
    assert ctrl.step() == (0.0, 0.0)  # nothing received yet
    ctrl.on_goal(3.0, 1.0)
    cmds = []
    for i, (t, m) in enumerate(iter_messages(real_data / BAG, "right_scan")):
        ctrl.on_odom(0.0, 0.0, 0.0, v=0.0, w=0.0, stamp=t * 1e-9)
        ctrl.on_scan(m.ranges, m.angle_min, m.angle_increment, m.range_min, m.range_max, stamp=t * 1e-9)
        cmds.append(ctrl.step(now=t * 1e-9))
        assert ctrl.stop_reason is None  # a live sensor: the policy drives
        if i == 60:
            break
    assert all(-0.2 <= v <= 1.0 and -1.0 <= w <= 1.0 for v, w in cmds)
    ctrl.on_odom(3.0, 1.0, 0.0, stamp=t * 1e-9)
    assert ctrl.step(now=t * 1e-9) == (0.0, 0.0) and ctrl.stop_reason == "at the goal"


def test_robot_side_runs_without_torchrl(real_data, tmp_path):
    """The controller, scan conversion and replay import and run with TorchRL and TensorDict blocked."""
    import subprocess
    import sys

    from trl_nav.io.export import PlannerPipeline
    from trl_nav.models.networks import ActorNet

    torch.jit.save(torch.jit.script(PlannerPipeline(ActorNet())), str(tmp_path / "p.ts"))
    code = f"""
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('torchrl', 'tensordict'):
            raise ImportError('blocked ' + name)
sys.meta_path.insert(0, Block())
from trl_nav.io.mcap import iter_messages
from trl_nav.robot.controller import NavController
c = NavController({str(tmp_path / "p.ts")!r})
c.on_goal(3.0, 0.0)
for i, (t, m) in enumerate(iter_messages({str(real_data / BAG)!r}, 'right_scan')):
    c.on_odom(0.0, 0.0, 0.0, stamp=t * 1e-9)
    c.on_scan(m.ranges, m.angle_min, m.angle_increment, m.range_min, m.range_max, stamp=t * 1e-9)
    v, w = c.step(now=t * 1e-9)
    assert c.stop_reason is None, c.stop_reason
    if i == 20:
        break
print('ok', v, w)
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and res.stdout.startswith("ok"), res.stderr[-2000:]


def test_cli_replay_runs_the_exported_pipeline(real_data, tmp_path):
    import json

    from trl_nav.cli import main
    from trl_nav.io.export import PlannerPipeline
    from trl_nav.models.networks import ActorNet

    torch.manual_seed(1)
    torch.jit.save(torch.jit.script(PlannerPipeline(ActorNet())), str(tmp_path / "p.ts"))
    (tmp_path / "p.ts.json").write_text(json.dumps({"format": "torchscript-pipeline", "dt_s": 0.2,
                                                   "input": {"beams": 64, "fov_deg": 220.0, "range_max_m": 5.0}}))
    main(["replay", str(real_data / BAG), "--topic", "right_scan", "--goal", "3,1", "--model",
          str(tmp_path / "p.ts"), "--out", str(tmp_path / "c.csv")])
    lines = (tmp_path / "c.csv").read_text().splitlines()
    # Paced at the 0.2 s control period over the 53 s recording (400 scans at 7.5 Hz), not once per scan.
    times = [float(x.split(",")[0]) for x in lines[1:]]
    stamps = [t for t, _ in iter_messages(real_data / BAG, "right_scan")]
    assert len(times) == int((stamps[-1] - stamps[0]) * 1e-9 / 0.2 + 1e-6) + 1
    assert all(abs(b - a - 0.2) < 1e-3 for a, b in zip(times, times[1:]))
    assert lines[0].startswith("t_s,v_mps,omega_radps") and lines[0].endswith("stop_reason")
    assert all(x.endswith(",") for x in lines[1:])  # a live sensor: no stop reasons


def test_controller_with_external_people_tracks(tmp_path):
    from trl_nav.io.export import PlannerPipeline
    from trl_nav.models.networks import ActorNet
    from trl_nav.robot.controller import NavController

    torch.manual_seed(2)
    torch.jit.save(torch.jit.script(PlannerPipeline(ActorNet())), str(tmp_path / "p.ts"))
    ctrl = NavController(tmp_path / "p.ts")
    ctrl.on_goal(3.0, 0.0)
    ctrl.on_odom(0.0, 0.0, 0.0)
    ctrl.on_scan([4.0] * 360, -math.pi, 2 * math.pi / 360, 0.1, 10.0)
    ctrl.on_people([], [])
    free = ctrl.step()
    ctrl.last_cmd = torch.tensor([free[0], free[1]])
    ctrl.on_people([(1.0, 0.0)], [(-1.5, 0.0)])  # a person closing in head-on
    assert ctrl.step() != free  # the SFM delta (and APP) react to the external track


class _FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _controller(tmp_path, **limits):
    from trl_nav.io.export import PlannerPipeline
    from trl_nav.models.networks import ActorNet
    from trl_nav.robot.controller import NavController, SafetyLimits

    torch.manual_seed(0)
    torch.jit.save(torch.jit.script(PlannerPipeline(ActorNet())), str(tmp_path / "p.ts"))
    clock = _FakeClock()
    ctrl = NavController(tmp_path / "p.ts", limits=SafetyLimits(**limits), clock=clock)
    ctrl.on_goal(3.0, 0.0)
    ctrl.on_odom(0.0, 0.0, 0.0, v=0.0, w=0.0)
    return ctrl, clock


FULL = (-math.pi, 2 * math.pi / 360, 0.1, 10.0)  # a 360-beam 360° lidar


@pytest.mark.parametrize("dead", [float("nan"), float("inf"), 0.0])
def test_a_dead_sensor_stops_the_robot_with_a_throttled_warning(tmp_path, caplog, dead):
    import logging

    ctrl, clock = _controller(tmp_path)
    ctrl.on_scan([3.0] * 360, *FULL)
    assert ctrl.step() != (0.0, 0.0) and ctrl.stop_reason is None  # a live scan drives
    with caplog.at_level(logging.WARNING, logger="trl_nav.robot.controller"):
        for _ in range(5):  # 5 control periods of 0.2 s, inside one warn period
            clock.t += 0.2
            ctrl.on_odom(0.0, 0.0, 0.0, v=0.0, w=0.0)
            ctrl.on_scan([dead] * 360, *FULL)
            assert ctrl.step() == (0.0, 0.0)
    assert ctrl.stop_reason.startswith("invalid scan: 0 of 64 beams")
    assert caplog.text.count("stopping, invalid scan") == 1
    assert float(ctrl.last_cmd.abs().sum()) == 0.0


def test_stale_or_missing_scan_and_odometry_stop_the_robot(tmp_path):
    ctrl, clock = _controller(tmp_path, max_scan_age_s=0.5, max_odom_age_s=0.3)
    ctrl.on_scan([3.0] * 360, *FULL)
    assert ctrl.step() != (0.0, 0.0)
    clock.t += 0.4  # odometry 0.4 s old, scan 0.4 s old
    assert ctrl.step() == (0.0, 0.0) and ctrl.stop_reason.startswith("stale odometry")
    ctrl.on_odom(0.0, 0.0, 0.0)
    clock.t += 0.2  # scan 0.6 s old
    assert ctrl.step() == (0.0, 0.0) and ctrl.stop_reason.startswith("stale scan")
    ctrl.on_scan([3.0] * 360, *FULL, stamp=clock.t)
    assert ctrl.step() != (0.0, 0.0)
    from trl_nav.robot.controller import NavController

    fresh = NavController(tmp_path / "p.ts", clock=clock)
    fresh.on_goal(3.0, 0.0)
    fresh.on_scan([3.0] * 360, *FULL)
    assert fresh.step() == (0.0, 0.0) and fresh.stop_reason == "no odometry received"


def test_uncovered_beams_are_refused_unless_a_fill_is_chosen(tmp_path):
    from trl_nav.robot.controller import ScanLayoutError

    half = (-math.pi / 2, math.pi / 180, 0.1, 10.0)  # a 180° lidar: 12 of the policy's 64 beams uncovered
    ctrl, _ = _controller(tmp_path)
    with pytest.raises(ScanLayoutError, match="covers 52 of the policy's 64 beams"):
        ctrl.on_scan([3.0] * 181, *half)
    backwards, _ = _controller(tmp_path)
    backwards.mount_yaw = math.pi
    with pytest.raises(ScanLayoutError):
        backwards.on_scan([3.0] * 181, *half)
    filled, _ = _controller(tmp_path, uncovered_fill_m=0.5)
    filled.on_scan([3.0] * 181, *half)
    assert int((filled.scan == 0.5).sum()) == 12 and int((filled.scan == 3.0).sum()) == 52
    assert filled.step() != (0.0, 0.0)


def test_non_finite_policy_output_publishes_zero(tmp_path):
    ctrl, _ = _controller(tmp_path)
    ctrl.on_scan([3.0] * 360, *FULL)

    class NaNPolicy(torch.nn.Module):
        def forward(self, *inputs):
            return torch.full((1, 2), float("nan"))

    ctrl.model = NaNPolicy()
    assert ctrl.step() == (0.0, 0.0) and ctrl.stop_reason.startswith("non-finite policy output")


def test_minus_inf_is_an_object_too_close_not_free_space():
    from trl_nav.robot.scan import resample_scan

    r = resample_scan([float("-inf")] * 360, *FULL)
    assert r.returns.all() and float(r.ranges.max()) == pytest.approx(0.1)


def test_a_truncated_bag_yields_the_messages_before_the_cut(real_data, tmp_path, caplog):
    import logging

    data = (real_data / BAG).read_bytes()
    full = list(iter_messages(real_data / BAG, "right_scan"))
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.9)])  # a recording killed before its summary was written
    with caplog.at_level(logging.WARNING, logger="trl_nav.io.mcap"):
        got = list(iter_messages(cut, "right_scan"))
    assert 0 < len(got) < len(full)
    assert [t for t, _ in got] == [t for t, _ in full[: len(got)]]
    assert list(got[-1][1].ranges) == list(full[len(got) - 1][1].ranges)
    assert f"recovered the {len(got)} message(s) of right_scan before the cut" in caplog.text


def test_a_topic_of_the_wrong_type_is_a_named_error(tmp_path):
    from mcap_ros2.writer import Writer

    from trl_nav.robot.replay import replay_bag

    path = tmp_path / "s.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        schema = w.register_msgdef("std_msgs/msg/String", "string data")
        for i in range(3):
            w.write_message("/scan", schema, {"data": f"hello {i}"}, log_time=i * 10**8, publish_time=i * 10**8)
        w.finish()
    assert [m.data for _, m in iter_messages(path, "/scan")] == ["hello 0", "hello 1", "hello 2"]
    with pytest.raises(BagError, match="topic '/scan' carries std_msgs/msg/String, expected sensor_msgs/msg/LaserScan"):
        replay_bag(path, "/scan", (1.0, 0.0), model=None)


def test_lidar_mount_translation_reprojects_returns_to_the_robot_centre():
    """A lidar 0.3 m ahead of the centre sees a wall 2 m ahead of it: the policy beam straight ahead reads
    2.3 m, and a point at 1 m on the sensor's left is seen from the centre at atan2(1, 0.3)."""
    n = 1440
    inc = 2 * math.pi / n
    ranges = [float("inf")] * n
    ahead = round(math.pi / inc)  # angle_min = -pi: index of 0 rad
    left = round((math.pi + math.pi / 2) / inc)
    for i in range(ahead - 8, ahead + 9):  # an arc 2 m from the sensor, +-2 degrees around straight ahead
        ranges[i] = 2.0
    ranges[left] = 1.0
    base, _ = laserscan_to_policy(ranges, -math.pi, inc, 0.05, 10.0)
    fwd, covered = laserscan_to_policy(ranges, -math.pi, inc, 0.05, 10.0, mount_xy=(0.3, 0.0))
    assert covered.all()
    mid = torch.tensor([31, 32])
    assert float(base[mid].min()) == pytest.approx(2.0) and float(fwd[mid].min()) == pytest.approx(2.3, abs=2e-3)
    step = math.radians(220) / 63
    k_left = round((math.atan2(1.0, 0.3) + math.radians(110)) / step)
    assert float(fwd[k_left]) == pytest.approx(math.hypot(1.0, 0.3), abs=1e-5)
    assert float(base[round((math.pi / 2 + math.radians(110)) / step)]) == pytest.approx(1.0)
    # mounted backwards 0.2 m behind the centre and turned by pi: the same wall read through the yaw
    back, _ = laserscan_to_policy(ranges[ahead:] + ranges[:ahead], 0.0, inc, 0.05, 10.0, mount_yaw=math.pi,
                                  mount_xy=(-0.2, 0.0))
    # The sensor's 0 rad points backwards: the arc is behind the robot, outside the 220 degree view; the 1 m
    # return on the sensor's left lies at (-0.2, -1.0) in the robot frame, seen from the centre at -101 degrees.
    k_right = round((math.atan2(-1.0, -0.2) + math.radians(110)) / step)
    assert float(back[k_right]) == pytest.approx(math.hypot(1.0, 0.2), abs=1e-5)
    assert int((back < 5.0).sum()) == 1
    with pytest.raises(ValueError, match="mount"):
        laserscan_to_policy(ranges, -math.pi, inc, 0.05, 10.0, mount_xy=(float("nan"), 0.0))


def test_goal_frames_go_through_their_transform_or_are_refused(tmp_path):
    from trl_nav.io.export import PlannerPipeline
    from trl_nav.models.networks import ActorNet
    from trl_nav.robot.controller import GoalFrameError, NavController, transform_point

    torch.jit.save(torch.jit.script(PlannerPipeline(ActorNet())), str(tmp_path / "p.ts"))
    ctrl = NavController(tmp_path / "p.ts", odom_frame="odom")
    ctrl.on_goal(1.0, 2.0, frame_id="odom")
    assert ctrl.goal == (1.0, 2.0)
    # map -> odom: the map frame's origin at (10, 0) in odom, turned by +90 degrees
    ctrl.on_goal(1.0, 0.0, frame_id="map", transform=(10.0, 0.0, math.pi / 2))
    assert ctrl.goal == pytest.approx((10.0, 1.0))
    assert transform_point(0.0, 1.0, (0.0, 0.0, math.pi / 2)) == pytest.approx((-1.0, 0.0))
    with pytest.raises(GoalFrameError, match="'map'"):
        ctrl.on_goal(1.0, 0.0, frame_id="map")
    assert ctrl.goal is None and ctrl.step() == (0.0, 0.0)  # a goal it cannot place: the robot stops
    with pytest.raises(GoalFrameError, match="finite"):
        ctrl.on_goal(float("nan"), 0.0)
