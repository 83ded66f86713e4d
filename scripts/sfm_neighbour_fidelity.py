"""How far the SFM neighbour list (``sfm_neighbours = k``) is from the exact pair sum.

Per-step force error on dense crowd states, and how far whole crowd trajectories part over time (crowds
are chaotic: any difference grows). Standing robot, B = 64, seed 0.

    python scripts/sfm_neighbour_fidelity.py --k 16
"""

from __future__ import annotations

import argparse

import torch

from trl_nav import make_env
from trl_nav.sim.pedestrians import SocialForceParams, _ped_ped_forces


def _stand(env, steps: int):
    td = env.reset()
    out = []
    for _ in range(steps):
        td["action"] = torch.zeros(env.batch_size[0], 2)
        td = env.step(td)["next"].clone()
        out.append(env.base_env.crowd.pos.clone())
    return torch.stack(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--k", type=int, default=16)
    ap.add_argument("--scenarios", nargs="+", default=["empty_ed_70", "building2_pd_20", "building2_pd_100"])
    a = ap.parse_args()
    torch.set_num_threads(1)
    for scen in a.scenarios:
        env = make_env(scen, batch_size=64, seed=0)
        _stand(env, 40)
        c = env.base_env.crowd
        exact = _ped_ped_forces(c.pos, c.vel, c.active, SocialForceParams()).sum(2)
        near = _ped_ped_forces(c.pos, c.vel, c.active, SocialForceParams(neighbours=a.k)).sum(2)
        err, mag = (near - exact).norm(dim=-1), exact.norm(dim=-1)
        paths = [_stand(make_env(scen, batch_size=64, seed=0, sfm_neighbours=k), 100) for k in (0, a.k)]
        d = (paths[0] - paths[1]).norm(dim=-1)
        print(f"{scen}: force error median {err.median():.1e}, max {err.max():.1e} m/s^2 (median |F| "
              f"{mag.median():.2f}); positions apart after 10 / 50 / 100 steps: mean {d[9].mean():.1e} / "
              f"{d[49].mean():.1e} / {d[99].mean():.1e} m")


if __name__ == "__main__":
    main()
