"""The :class:`~torchrl.envs.EnvBase` shell, scenarios, crowds, the gymnasium wrapper."""
