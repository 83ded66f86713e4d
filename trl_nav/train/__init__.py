"""OP-DDPG training with TorchRL (SPEC §2)."""
