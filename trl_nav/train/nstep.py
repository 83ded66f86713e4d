"""n-step TD targets for the replay buffer: TorchRL's ``MultiStep`` with the episode end carried along.

``torchrl.data.postprocs.MultiStep`` sums the discounted rewards of up to ``n`` steps, shifts the ``next``
observation to the end of that window and writes ``steps_to_next_obs`` (which TorchRL's TD(0) estimator
turns into ``γ^k``). It does not shift the done flags, though: a window that runs into a terminal step keeps
the ``terminated = False`` of its first step while its ``next`` observation is the terminal one, so the
target would bootstrap from beyond the end of the episode. :class:`NStepTargets` gathers ``done`` /
``terminated`` / ``truncated`` from the window's last step, so a collision or goal inside the window ends
the target there and a timeout (truncation) still bootstraps, as in the one-step case (SPEC §1.7).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.data.postprocs import MultiStep

DONE_KEYS = ("done", "terminated", "truncated")


class NStepTargets(nn.Module):
    """Rewrite a ``[*batch, time]`` collector batch into ``n``-step transitions.

    Args:
        gamma: discount of the value estimator.
        n_steps: window length (1 = the batch unchanged, one-step TD).

    The output has ``("next", "reward")`` = Σ_{i<k} γ^i r_{t+i}, ``("next", obs)`` of step t+k−1,
    the done flags of step t+k−1 and ``steps_to_next_obs`` = k (k ≤ n, shorter at an episode end or the
    end of the batch, where the look-ahead stops: the target is then a shorter, still unbiased one).
    """

    def __init__(self, gamma: float, n_steps: int) -> None:
        super().__init__()
        if n_steps < 1:
            raise ValueError(f"optim.n_steps must be >= 1, got {n_steps}")
        self.n_steps = n_steps
        self.multistep = MultiStep(gamma=gamma, n_steps=n_steps) if n_steps > 1 else None

    def forward(self, batch: TensorDictBase) -> TensorDictBase:
        """Turn a batch of windows into n-step transitions (see the class docstring)."""
        if self.multistep is None:
            return batch
        if batch.ndim < 2:
            raise ValueError(f"n-step targets need a [*batch, time] tensordict, got batch size {batch.batch_size}")
        out = self.multistep(batch)
        last = out.get("steps_to_next_obs") - 1  # offset of the window's last step, (*batch, T)
        t = last.shape[-1]
        idx = (torch.arange(t, device=last.device).expand_as(last) + last).clamp_max(t - 1)
        for key in DONE_KEYS:
            flag = batch.get(("next", key))
            squeeze = flag.ndim == idx.ndim + 1
            src = flag.squeeze(-1) if squeeze else flag
            gathered = src.gather(-1, idx)
            out.set(("next", key), gathered.unsqueeze(-1) if squeeze else gathered)
        return out
