"""ROS 2 node: scan + odometry + goal (+ optional people tracks) → cmd_vel at 5 Hz with the exported pipeline.

A thin shell over :class:`trl_nav.robot.controller.NavController` (tested without ROS).

    trl-nav export checkpoints/op_ddpg.pt --pipeline --out planner.ts
    python scripts/ros2_nav_node.py --pipeline planner.ts --ros-args -r scan:=/front/scan

Topics: ``scan`` (sensor_msgs/LaserScan), ``odom`` (nav_msgs/Odometry), ``goal_pose``
(geometry_msgs/PoseStamped in any frame TF can bring into ``--odom-frame``: a goal in ``map`` goes
through ``map → odom`` at its arrival; one TF cannot transform is refused and the robot stops),
``cmd_vel`` (geometry_msgs/Twist) and, with
``--people-topic``, a people tracker's ``people_msgs/People`` (positions and velocities in the
odometry frame); without it, people come from the lidar-only tracker. Needs rclpy (not installable
in CI).

Safety (:class:`~trl_nav.robot.controller.SafetyLimits`): scans arrive with the sensor-data QoS;
message stamps and the node's clock judge their age; a scan with fewer than ``--min-valid-beams``
returns, a scan older than ``--max-scan-age`` or odometry older than ``--max-odom-age`` publishes a
zero command with a throttled warning; a lidar layout that leaves policy beams uncovered stops the
node at its first scan unless ``--uncovered-fill M`` says what they read. The ego-motion is the
odometry's twist.

Lidar mount: the full ``--base-frame → scan.header.frame_id`` transform (translation and yaw) from TF,
looked up until it is known (zero command meanwhile), or ``--mount-x/--mount-y/--mount-yaw`` when any
is given (then TF is not asked).
"""

from __future__ import annotations

import argparse
import math
import sys


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--pipeline", required=True)
    ap.add_argument("--mount-x", type=float, default=None, help="lidar x in the base frame [m] (default: TF)")
    ap.add_argument("--mount-y", type=float, default=None, help="lidar y in the base frame [m] (default: TF)")
    ap.add_argument("--mount-yaw", type=float, default=None, help="lidar yaw in the base frame [rad] (default: TF)")
    ap.add_argument("--base-frame", default="base_link")
    ap.add_argument("--odom-frame", default="odom")
    ap.add_argument("--rate", type=float, default=5.0)
    ap.add_argument("--people-topic", default=None, help="people_msgs/People topic of an external tracker")
    ap.add_argument("--min-valid-beams", type=int, default=8, help="fewest policy beams with a return to drive")
    ap.add_argument("--max-scan-age", type=float, default=0.5, help="oldest usable scan [s]")
    ap.add_argument("--max-odom-age", type=float, default=0.5, help="oldest usable odometry [s]")
    ap.add_argument("--uncovered-fill", type=float, default=None,
                    help="range [m] of policy beams the lidar does not cover (default: refuse such a lidar)")
    args, ros_args = ap.parse_known_args(argv)

    import rclpy
    from geometry_msgs.msg import PoseStamped, Twist
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from rclpy.time import Time
    from sensor_msgs.msg import LaserScan
    from tf2_ros import Buffer, TransformException, TransformListener

    from trl_nav.robot.controller import GoalFrameError, NavController, SafetyLimits, ScanLayoutError

    def stamp_s(msg) -> float:
        return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec

    def yaw_of(q) -> float:
        return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))

    params_mount = any(v is not None for v in (args.mount_x, args.mount_y, args.mount_yaw))

    class NavNode(Node):
        def __init__(self) -> None:
            super().__init__("trl_nav")
            limits = SafetyLimits(min_valid_beams=args.min_valid_beams, max_scan_age_s=args.max_scan_age,
                                  max_odom_age_s=args.max_odom_age, uncovered_fill_m=args.uncovered_fill)
            self.ctrl = NavController(args.pipeline, mount_yaw=args.mount_yaw or 0.0,
                                      mount_xy=(args.mount_x or 0.0, args.mount_y or 0.0), limits=limits,
                                      clock=lambda: self.get_clock().now().nanoseconds * 1e-9,
                                      odom_frame=args.odom_frame)
            self.tf = Buffer()
            self.tf_listener = TransformListener(self.tf, self)
            self.mount_known = params_mount
            self.create_subscription(LaserScan, "scan", self.on_scan, qos_profile_sensor_data)
            self.create_subscription(Odometry, "odom", self.on_odom, 10)
            self.create_subscription(PoseStamped, "goal_pose", self.on_goal, 10)
            self.pub = self.create_publisher(Twist, "cmd_vel", 10)
            self.create_timer(1.0 / args.rate, self.tick)
            self.pose = (0.0, 0.0, 0.0)
            if args.people_topic:
                from people_msgs.msg import People

                self.create_subscription(People, args.people_topic, self.on_people, 10)

        def lookup(self, target: str, source: str) -> tuple[float, float, float]:
            """Pose ``(x, y, yaw)`` of frame ``source`` in ``target`` (latest TF)."""
            t = self.tf.lookup_transform(target, source, Time()).transform
            return t.translation.x, t.translation.y, yaw_of(t.rotation)

        def on_scan(self, m: LaserScan) -> None:
            if not self.mount_known:
                try:
                    x, y, yaw = self.lookup(args.base_frame, m.header.frame_id)
                except TransformException as err:
                    self.get_logger().warn(f"no TF {args.base_frame} -> {m.header.frame_id} yet ({err}); "
                                           "not driving until the lidar mount is known", throttle_duration_sec=2.0)
                    return  # no scan is taken: the controller's scan-age check stops the robot
                self.ctrl.mount_xy, self.ctrl.mount_yaw = (x, y), yaw
                self.mount_known = True
                self.get_logger().info(f"lidar mount from TF: x {x:.3f} m, y {y:.3f} m, yaw {yaw:.3f} rad")
            try:
                self.ctrl.on_scan(m.ranges, m.angle_min, m.angle_increment, m.range_min, m.range_max,
                                  stamp=stamp_s(m))
            except ScanLayoutError as err:
                self.pub.publish(Twist())
                self.get_logger().fatal(f"refusing this lidar: {err}")
                raise SystemExit(2) from None

        def on_odom(self, m: Odometry) -> None:
            self.pose = (m.pose.pose.position.x, m.pose.pose.position.y, yaw_of(m.pose.pose.orientation))
            tw = m.twist.twist  # in the child (base) frame, REP-105
            self.ctrl.on_odom(*self.pose, v=tw.linear.x, w=tw.angular.z, stamp=stamp_s(m))

        def on_people(self, m) -> None:
            # Odometry frame -> robot frame; velocities relative to the robot's own (last command).
            x, y, yaw = self.pose
            c, s = math.cos(yaw), math.sin(yaw)
            v = self.ctrl.twist[0] if self.ctrl.twist is not None else float(self.ctrl.last_cmd[0])
            rel_pos, rel_vel = [], []
            for p in m.people:
                dx, dy = p.position.x - x, p.position.y - y
                rel_pos.append((c * dx + s * dy, -s * dx + c * dy))
                vx, vy = p.velocity.x, p.velocity.y
                rel_vel.append((c * vx + s * vy - v, -s * vx + c * vy))
            self.ctrl.on_people(rel_pos, rel_vel)

        def on_goal(self, m: PoseStamped) -> None:
            frame = m.header.frame_id
            tf = None
            if frame and frame.lstrip("/") != args.odom_frame:
                try:
                    tf = self.lookup(args.odom_frame, frame)
                except TransformException as err:
                    self.get_logger().error(f"goal in {frame!r}: no TF {args.odom_frame} -> {frame} ({err}); "
                                            "goal refused, stopping")
            try:
                self.ctrl.on_goal(m.pose.position.x, m.pose.position.y, frame_id=frame, transform=tf)
            except GoalFrameError as err:
                self.get_logger().error(str(err))

        def tick(self) -> None:
            v, w = self.ctrl.step()
            t = Twist()
            t.linear.x, t.angular.z = v, w
            self.pub.publish(t)

    rclpy.init(args=[sys.argv[0], *ros_args])
    node = NavNode()
    try:
        rclpy.spin(node)
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    main()
