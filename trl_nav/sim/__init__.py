"""Pure batched torch kernels of the navigation world (no TorchRL, no I/O)."""
