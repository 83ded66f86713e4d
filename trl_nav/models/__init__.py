"""Actor and critic networks of the paper's OP-DDPG (SPEC §2.1)."""

from trl_nav.models.networks import ActorNet, CriticNet, ObservationEncoder, make_actor, make_critic

__all__ = ["ActorNet", "CriticNet", "ObservationEncoder", "make_actor", "make_critic"]
