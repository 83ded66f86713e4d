"""Inference-time strategies of the paper as TorchRL transforms (SPEC §4, §5)."""

from trl_nav.transforms.pedestrian_propagation import PedestrianPropagation
from trl_nav.transforms.social_force_delta import SocialForceDelta, collision_prediction_force

__all__ = ["PedestrianPropagation", "SocialForceDelta", "collision_prediction_force"]

from trl_nav.transforms.anticipative_turn import AnticipativeTurn

__all__ += ["AnticipativeTurn"]
