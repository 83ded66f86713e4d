"""ROS 2 node: scan + odometry + goal (+ optional people tracks) → cmd_vel at 5 Hz with the exported pipeline.

A thin shell over :class:`trl_nav.robot.controller.NavController` (tested without ROS).

    trl-nav export checkpoints/op_ddpg.pt --pipeline --out planner.ts
    python scripts/ros2_nav_node.py --pipeline planner.ts --ros-args -r scan:=/front/scan

Topics: ``scan`` (sensor_msgs/LaserScan), ``odom`` (nav_msgs/Odometry), ``goal_pose``
(geometry_msgs/PoseStamped, odometry frame), ``cmd_vel`` (geometry_msgs/Twist). Without a people
tracker topic, people come from the lidar-only tracker. Needs rclpy (not installable in CI).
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

        def on_scan(self, m: LaserScan) -> None:
            self.ctrl.on_scan(m.ranges, m.angle_min, m.angle_increment, m.range_min, m.range_max)

        def on_odom(self, m: Odometry) -> None:
            q = m.pose.pose.orientation
            yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
            self.ctrl.on_odom(m.pose.pose.position.x, m.pose.pose.position.y, yaw)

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
