"""ROS 2 node: scan + odometry + goal (+ optional people tracks) → cmd_vel at 5 Hz with the exported pipeline.

A thin shell over :class:`trl_nav.robot.controller.NavController` (tested without ROS).

    trl-nav export checkpoints/op_ddpg.pt --pipeline --out planner.ts
    python scripts/ros2_nav_node.py --pipeline planner.ts --ros-args -r scan:=/front/scan

Topics: ``scan`` (sensor_msgs/LaserScan), ``odom`` (nav_msgs/Odometry), ``goal_pose``
(geometry_msgs/PoseStamped, odometry frame), ``cmd_vel`` (geometry_msgs/Twist) and, with
``--people-topic``, a people tracker's ``people_msgs/People`` (positions and velocities in the
odometry frame); without it, people come from the lidar-only tracker. Needs rclpy (not installable
in CI).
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
    args, ros_args = ap.parse_known_args(argv)

    import rclpy
    from geometry_msgs.msg import PoseStamped, Twist
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from sensor_msgs.msg import LaserScan

    from trl_nav.robot.controller import NavController

    class NavNode(Node):
        def __init__(self) -> None:
            super().__init__("trl_nav")
            self.ctrl = NavController(args.pipeline, mount_yaw=args.mount_yaw)
            self.create_subscription(LaserScan, "scan", self.on_scan, 10)
            self.create_subscription(Odometry, "odom", self.on_odom, 10)
            self.create_subscription(PoseStamped, "goal_pose", self.on_goal, 10)
            self.pub = self.create_publisher(Twist, "cmd_vel", 10)
            self.create_timer(1.0 / args.rate, self.tick)
            self.pose = (0.0, 0.0, 0.0)
            if args.people_topic:
                from people_msgs.msg import People

                self.create_subscription(People, args.people_topic, self.on_people, 10)

        def on_scan(self, m: LaserScan) -> None:
            self.ctrl.on_scan(m.ranges, m.angle_min, m.angle_increment, m.range_min, m.range_max)

        def on_odom(self, m: Odometry) -> None:
            q = m.pose.pose.orientation
            yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
            self.pose = (m.pose.pose.position.x, m.pose.pose.position.y, yaw)
            self.ctrl.on_odom(*self.pose)

        def on_people(self, m) -> None:
            # Odometry frame -> robot frame; velocities relative to the robot's own (last command).
            x, y, yaw = self.pose
            c, s = math.cos(yaw), math.sin(yaw)
            v = float(self.ctrl.last_cmd[0])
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
