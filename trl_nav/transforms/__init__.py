"""Inference-time strategies of the paper as TorchRL transforms (SPEC §4, §5), and the people trackers."""

from trl_nav.transforms.anticipative_turn import AnticipativeTurn
from trl_nav.transforms.collision_monitor import CollisionMonitor
from trl_nav.transforms.pedestrian_propagation import PedestrianPropagation
from trl_nav.transforms.robot_pedestrian_propagation import RobotPedestrianPropagation
from trl_nav.transforms.social_force_delta import SocialForceDelta, collision_prediction_force
from trl_nav.transforms.trackers import LidarTracker, NoisyTracker

__all__ = ["AnticipativeTurn", "CollisionMonitor", "LidarTracker", "NoisyTracker", "PedestrianPropagation",
           "RobotPedestrianPropagation", "SocialForceDelta", "collision_prediction_force"]
