"""ROS 2 node: scan + odometry + goal (+ optional people tracks) → cmd_vel at 5 Hz with the exported pipeline.

A thin shell over :class:`trl_nav.robot.controller.NavController` (tested without ROS).

    trl-nav export checkpoints/op_ddpg.pt --pipeline --out planner.ts
    python scripts/ros2_nav_node.py --pipeline planner.ts --ros-args -r scan:=/front/scan

Topics: ``scan`` (sensor_msgs/LaserScan), ``odom`` (nav_msgs/Odometry), ``goal_pose``
(geometry_msgs/PoseStamped, odometry frame), ``cmd_vel`` (geometry_msgs/Twist) and, with
``--people-topic``, a people tracker's ``people_msgs/People`` (positions and velocities in the
odometry frame); without it, people come from the lidar-only tracker. Needs rclpy (not installable
in CI).

Safety (:class:`~trl_nav.robot.controller.SafetyLimits`): scans arrive with the sensor-data QoS;
message stamps and the node's clock judge their age; a scan with fewer than ``--min-valid-beams``
returns, a scan older than ``--max-scan-age`` or odometry older than ``--max-odom-age`` publishes a
zero command with a throttled warning; a lidar layout that leaves policy beams uncovered stops the
node at its first scan unless ``--uncovered-fill M`` says what they read. The ego-motion is the
odometry's twist.
"""

from __future__ import annotations

import argparse
import math
import sys


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--pipeline", required=True)
    ap.add_argument("--mount-yaw", type=float, default=0.0)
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
    from sensor_msgs.msg import LaserScan

    from trl_nav.robot.controller import NavController, SafetyLimits, ScanLayoutError

    def stamp_s(msg) -> float:
        return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec

    class NavNode(Node):
        def __init__(self) -> None:
            super().__init__("trl_nav")
            limits = SafetyLimits(min_valid_beams=args.min_valid_beams, max_scan_age_s=args.max_scan_age,
                                  max_odom_age_s=args.max_odom_age, uncovered_fill_m=args.uncovered_fill)
            self.ctrl = NavController(args.pipeline, mount_yaw=args.mount_yaw, limits=limits,
                                      clock=lambda: self.get_clock().now().nanoseconds * 1e-9)
            self.create_subscription(LaserScan, "scan", self.on_scan, qos_profile_sensor_data)
            self.create_subscription(Odometry, "odom", self.on_odom, 10)
            self.create_subscription(PoseStamped, "goal_pose", self.on_goal, 10)
            self.pub = self.create_publisher(Twist, "cmd_vel", 10)
            self.create_timer(1.0 / args.rate, self.tick)
            self.pose = (0.0, 0.0, 0.0)
            if args.people_topic:
                from people_msgs.msg import People

                self.create_subscription(People, args.people_topic, self.on_people, 10)

        def on_scan(self, m: LaserScan) -> None:
            try:
                self.ctrl.on_scan(m.ranges, m.angle_min, m.angle_increment, m.range_min, m.range_max,
                                  stamp=stamp_s(m))
            except ScanLayoutError as err:
                self.pub.publish(Twist())
                self.get_logger().fatal(f"refusing this lidar: {err}")
                raise SystemExit(2) from None

        def on_odom(self, m: Odometry) -> None:
            q = m.pose.pose.orientation
            yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
            self.pose = (m.pose.pose.position.x, m.pose.pose.position.y, yaw)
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
            self.ctrl.on_goal(m.pose.position.x, m.pose.position.y)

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
