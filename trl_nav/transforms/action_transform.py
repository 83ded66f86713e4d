"""The base of the transforms that act on the action on its way into the env (TorchRL's ``inv`` path)."""

from __future__ import annotations

from tensordict import TensorDictBase
from torchrl.envs import Transform


class ActionTransform(Transform):
    """A transform that rewrites ``action`` in :meth:`~torchrl.envs.Transform.inv` from observation keys.

    Subclasses declare the observation keys they read as ``in_keys`` (as TorchRL's ``ActionMask`` does) and
    ``action`` as ``in_keys_inv`` / ``out_keys_inv``, and implement ``_inv_call``. On the way out (step,
    reset, ``forward``) nothing is written: the declared ``in_keys`` are read, not transformed.
    """

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        return next_tensordict

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Leave a standalone TensorDict unchanged: this transform acts through :meth:`inv`."""
        return tensordict

    @staticmethod
    def real_scan(td: TensorDictBase):
        """The sensor's scan in ``td``: ``lidar_real`` where APP left it (``lidar`` then holds its circles), else
        ``lidar``."""
        scan = td.get("lidar_real", None)
        return td["lidar"] if scan is None else scan
