"""Env throughput: env-steps/s (B × steps/s) of the bare NavEnv with lidar, by batch, map and crowd.

Usage: python scripts/bench_env.py [--quick] [--threads N] [--batches 1 64 1024 4096] [--agents 0 20 100]
                                   [--compile] [--geodesic] [--episode-pool N]

``--compile`` also times the torch.compile'd kernels, ``--compile-step`` the whole step as one compiled graph
(``NavEnvConfig.compile_step``), ``--geodesic`` the env with the geodesic progress
reward (a path-distance field per reset goal, a lookup per step), ``--sfm-neighbours K`` the SFM with a
neighbour list (the K nearest within 4.5 m) instead of the exact pair sum, ``--denormal`` the env with
float32 subnormals kept (``flush_denormal=False``, "plain") against flushed to zero (the default),
``--lidar-chunk N`` one ray-casting call over the batch ("plain", ``lidar_chunk=0``) against blocks of N
rows, ``--sfm-chunk N`` the same for the pedestrian step, ``--episode-pool N`` partial resets from a pool of N
episodes (``NavEnvConfig.episode_pool``; with ``--geodesic`` both sides have the geodesic reward) against a fresh
draw per reset, each in the same run as the plain env, with the ratio.

``--paper-style`` also times :class:`PaperStyleEnv` (a single-robot Gym-style env on Shapely, the way such envs are
usually written) on each map and crowd, and adds the NavEnv rows' ratios to it (plain / compared).

``--against REV`` times every configuration with this checkout's ``trl_nav`` and with the one of git revision
REV (a temporary worktree), each in a fresh process, alternating, ``--rounds`` times (best of them): the
same-run ratio of a change that keeps the results bit-identical, so has no switch of its own.

Random actions (drawn outside the timed region), auto-reset of finished rows included, as in a
collector. Prints a markdown table; run it alone on the machine for stable figures.
"""

from __future__ import annotations

import argparse
import contextlib
import pathlib
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np
import shapely
import torch
from tensordict import TensorDict

from trl_nav.envs.config import NavEnvConfig
from trl_nav.envs.nav_env import NavEnv
from trl_nav.envs.scenarios import SCENARIOS
from trl_nav.sim.reward import RewardWeights


def bench(map_name: str, batch: int, agents: int, steps: int, device: str, compile: bool = False,
          geodesic: bool = False, sfm_neighbours: int = 0, flush_denormal: bool = True, lidar_chunk: int = 64,
          sfm_chunk: int = 256, lidar_trim: bool = True, episode_pool: int | None = None, compile_step: bool = False,
          rounds: int = 1):
    """Env-steps/s and ms per step of ``steps`` random-command steps (``step_and_maybe_reset``) after 3 warm-up
    steps; the best of ``rounds`` timed rounds."""
    if compile or compile_step:
        # Each config compiles anew; without a reset dynamo's per-function cache limit (8) is hit after a
        # few configs and later ones silently run eager with guard overhead.
        torch._dynamo.reset()
    reward = RewardWeights(distg=8.0, distg_mode="geodesic") if geodesic else RewardWeights()
    torch.set_flush_denormal(flush_denormal)
    # A scenario with a pool of maps (e.g. ``mixed``) benches its whole atlas.
    pool = {k: v for k, v in SCENARIOS.get(map_name, {}).items() if k in ("map", "map_pool", "procedural_maps",
                                                                         "procedural_seed")}
    env = NavEnv(NavEnvConfig(**{"map": map_name, **pool}, num_agents=agents, agent_model="sfm", compile=compile,
                              reward=reward, sfm_neighbours=sfm_neighbours, flush_denormal=flush_denormal,
                              lidar_chunk=lidar_chunk, sfm_chunk=sfm_chunk, lidar_trim=lidar_trim,
                              episode_pool=episode_pool, compile_step=compile_step),
                 batch_size=batch, device=device, seed=0)
    td = env.reset()
    if env.pool_size:  # the pool is drawn at the first partial reset: before the timed region
        env._reset(TensorDict({"_reset": torch.zeros(batch, 1, dtype=torch.bool, device=device)}, batch_size=[batch],
                              device=device))
    gen = torch.Generator(device=device).manual_seed(0)
    low, high = env.action_spec.space.low, env.action_spec.space.high
    actions = [low + (high - low) * torch.rand(batch, 2, generator=gen, device=device) for _ in range(steps + 3)]
    for i in range(3):  # warm-up
        td = env.step_and_maybe_reset(TensorDict({"action": actions[i]}, batch_size=[batch], device=device))[1]
    dt = float("inf")
    for _ in range(rounds):
        t0 = time.perf_counter()
        for i in range(steps):
            td.set("action", actions[i + 3])
            _, td = env.step_and_maybe_reset(td)
        if device.startswith("cuda"):
            torch.cuda.synchronize()
        dt = min(dt, time.perf_counter() - t0)
    return batch * steps / dt, 1e3 * dt / steps


class PaperStyleEnv:
    """The baseline: a single-robot env written the way such envs usually are (a Gym ``step``, Shapely geometry,
    Python loops), on the same map segments as :class:`NavEnv` — 64 beams to 5 m cast one by one against the walls
    and the pedestrians' discs, Helbing–Molnár pedestrians (elliptic pair forces in numpy over all pairs, the
    nearest wall's repulsion by one Shapely query per pedestrian, desired velocity toward another pedestrian's
    position), the robot's collisions by Shapely distances. Starts and goals are drawn by ``NavEnv``'s own sampler.
    Only for timing: not a model of record."""

    def __init__(self, map_name: str, agents: int, seed: int = 0):
        self.nav = NavEnv(NavEnvConfig(map=map_name, num_agents=agents, agent_model="sfm"), batch_size=1, seed=seed)
        segs = self.nav.world.segments
        self.walls = shapely.MultiLineString([((a, b), (c, d)) for a, b, c, d in segs])
        self.angles = self.nav.beam_angles.double().numpy()
        self.rng = np.random.default_rng(seed)
        self.agents = agents
        self.reset()

    def reset(self):
        self.nav.reset()
        self.pose = self.nav.pose[0].double().numpy().copy()
        self.goal = self.nav.goal_pos[0].double().numpy().copy()
        self.ped = self.nav.crowd.pos[0].double().numpy().copy() if self.agents else np.zeros((0, 2))
        self.ped_vel = np.zeros_like(self.ped)
        self.ped_goal = self.ped[self.rng.permutation(len(self.ped))] if self.agents else self.ped
        self.steps = 0
        return self._scan()

    def _scan(self):
        x, y, th = self.pose
        discs = [shapely.Point(px, py).buffer(0.3) for px, py in self.ped]
        obstacles = shapely.union_all([self.walls, *[d.exterior for d in discs]])
        ranges = np.full(len(self.angles), 5.0)
        origin = shapely.Point(x, y)
        for i, a in enumerate(self.angles):
            beam = shapely.LineString([(x, y), (x + 5.0 * np.cos(th + a), y + 5.0 * np.sin(th + a))])
            hit = beam.intersection(obstacles)
            if not hit.is_empty:
                ranges[i] = min(ranges[i], origin.distance(hit))
        return ranges

    def _pedestrians(self, dt=0.2, tau=0.5, v0=1.2, a_ped=2.1, b_ped=0.3, a_wall=10.0, b_wall=0.2):
        """One SFM step: the pair forces in numpy over all pairs at once, the nearest wall by Shapely per agent."""
        n = len(self.ped)
        if not n:
            return
        to_goal = self.ped_goal - self.ped
        dist = np.linalg.norm(to_goal, axis=1, keepdims=True)
        arrived = dist[:, 0] < 0.5
        self.ped_goal[arrived] = self.ped[self.rng.integers(n, size=int(arrived.sum()))]
        force = (v0 * to_goal / np.maximum(dist, 1e-6) - self.ped_vel) / tau
        r = self.ped[:, None] - self.ped[None]  # (n, n, 2)
        speed = np.linalg.norm(self.ped_vel, axis=1)
        e = self.ped_vel / np.maximum(speed, 1e-6)[:, None]
        step = (2.0 * speed)[None, :, None]
        r2 = r - step * e[None]
        nr = np.maximum(np.linalg.norm(r, axis=-1), 1e-6)
        nr2 = np.maximum(np.linalg.norm(r2, axis=-1), 1e-6)
        b = 0.5 * np.sqrt(np.maximum((nr + nr2) ** 2 - step[..., 0] ** 2, 1e-8))
        f = (a_ped / b_ped * np.exp(-b / b_ped) * (nr + nr2) / (4 * np.maximum(b, 1e-3)))[..., None] * (
            r / nr[..., None] + r2 / nr2[..., None])
        f[np.arange(n), np.arange(n)] = 0.0
        force += f.sum(1)
        for i in range(n):  # the nearest wall point, one Shapely query per agent
            wall_pt = shapely.shortest_line(shapely.Point(*self.ped[i]), self.walls).coords[1]
            away = self.ped[i] - np.array(wall_pt)
            d = max(np.linalg.norm(away), 1e-6)
            force[i] += a_wall / b_wall * np.exp(-d / b_wall) * away / d
        vel = self.ped_vel + dt * force
        speed = np.linalg.norm(vel, axis=1, keepdims=True)
        self.ped_vel = vel * np.minimum(1.0, 1.5 / np.maximum(speed, 1e-6))
        self.ped = self.ped + dt * self.ped_vel

    def step(self, action, dt=0.2):
        v, w = float(action[0]), float(action[1])
        self._pedestrians()
        x, y, th = self.pose
        self.pose = np.array([x + v * np.cos(th) * dt, y + v * np.sin(th) * dt, th + w * dt])
        robot = shapely.Point(*self.pose[:2])
        collided = robot.distance(self.walls) < 0.3 or any(robot.distance(shapely.Point(*q)) < 0.6 for q in self.ped)
        reached = np.linalg.norm(self.goal - self.pose[:2]) < 0.3
        self.steps += 1
        obs = self._scan()
        done = collided or reached or self.steps >= 500
        if done:
            obs = self.reset()
        return obs, 0.0, done, False, {}


def bench_paper_style(map_name: str, agents: int, steps: int) -> tuple[float, float]:
    """Env-steps/s and ms per step of :class:`PaperStyleEnv` under random actions."""
    env = PaperStyleEnv(map_name, agents)
    gen = torch.Generator().manual_seed(0)
    actions = (torch.rand(steps + 3, 2, generator=gen) * torch.tensor([1.2, 2.0]) - torch.tensor([0.2, 1.0])).numpy()
    for a in actions[:3]:
        env.step(a)
    t0 = time.perf_counter()
    for a in actions[3:]:
        env.step(a)
    dt = time.perf_counter() - t0
    return steps / dt, 1e3 * dt / steps


def bench_in(tree: pathlib.Path, map_name: str, batch: int, agents: int, steps: int, device: str,
             threads: int, compile_step: bool = False) -> tuple[float, float]:
    """:func:`bench` in a fresh process whose ``trl_nav`` is the one under ``tree`` (``compile_step``: both trees'
    steps compiled)."""
    here = pathlib.Path(__file__).resolve().parent
    code = (f"import sys; sys.path[:0] = [{str(tree)!r}, {str(here)!r}]; import torch; "
            f"torch.set_num_threads({threads}); import trl_nav; "
            f"assert trl_nav.__file__.startswith({str(tree)!r}), trl_nav.__file__; "
            f"from bench_env import bench; print(*bench({map_name!r}, {batch}, {agents}, {steps}, {device!r}"
            f"{', compile_step=True' if compile_step else ''}))")
    sps, ms = run_code(code, tree).split()[-2:]
    return float(sps), float(ms)


def run_code(code: str, tree: pathlib.Path) -> str:
    """stdout of ``python -c code`` in a fresh process started outside the checkout (whose ``trl_nav`` must not
    shadow ``tree``'s); its stderr's end in the error when it fails."""
    with tempfile.TemporaryDirectory() as cwd:
        out = subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True)
    if out.returncode:
        raise RuntimeError(f"bench in {tree} failed:\n{out.stderr[-2000:]}")
    return out.stdout


@contextlib.contextmanager
def worktree(rev: str):
    """A temporary detached git worktree of ``rev`` (removed afterwards)."""
    repo = pathlib.Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / "tree"
        subprocess.run(["git", "-C", str(repo), "worktree", "add", "--detach", "-q", str(path), rev], check=True)
        try:
            yield path
        finally:
            subprocess.run(["git", "-C", str(repo), "worktree", "remove", "--force", str(path)], check=False)


def compare_revisions(args) -> None:
    """``--against REV``: this checkout vs REV, alternating fresh processes, best of ``--rounds`` (with
    ``--compile-step``: both compiled steps)."""
    here = pathlib.Path(__file__).resolve().parents[1]
    print(f"| map | agents | B | {args.against} env-steps/s | {args.against} ms/step | this checkout env-steps/s | "
          "this checkout ms/step | ratio |")
    print("|---|---|---|---|---|---|---|---|")
    with worktree(args.against) as base:
        for m in args.maps:
            for a in args.agents:
                for b in args.batches:
                    work = b * max(1, a) ** 1.3
                    steps = max(3, min(200, int(2e6 / max(1.0, work)))) if not args.quick else 3 if b >= 1024 else 20
                    best = {"base": float("inf"), "new": float("inf")}
                    for _ in range(args.rounds):
                        for key, tree in (("base", base), ("new", here)):
                            best[key] = min(best[key], bench_in(tree, m, b, a, steps, args.device, args.threads,
                                                                     args.compile_step)[1])
                    sps0, sps1 = 1e3 * b / best["base"], 1e3 * b / best["new"]
                    print(f"| {m} | {a} | {b} | {sps0:,.0f} | {best['base']:.2f} | {sps1:,.0f} | {best['new']:.2f} | "
                          f"{best['base'] / best['new']:.2f}x |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 64, 1024, 4096])
    ap.add_argument("--maps", nargs="+", default=["train", "building2"])
    ap.add_argument("--agents", type=int, nargs="+", default=[0, 20, 100])
    ap.add_argument("--threads", type=int, default=torch.get_num_threads())
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--quick", action="store_true", help="fewer steps per configuration")
    ap.add_argument("--compile", action="store_true", help="also time the torch.compile'd kernels (same run)")
    ap.add_argument("--compile-step", action="store_true",
                    help="also time the whole step as one compiled graph (same run)")
    ap.add_argument("--geodesic", action="store_true", help="also time the geodesic progress reward (same run)")
    ap.add_argument("--sfm-neighbours", type=int, default=0, help="also time the SFM neighbour list (same run)")
    ap.add_argument("--denormal", action="store_true", help="time subnormals kept (plain) vs flushed (same run)")
    ap.add_argument("--lidar-chunk", type=int, default=0, help="time one ray cast (plain) vs blocks of N rows")
    ap.add_argument("--sfm-chunk", type=int, default=0, help="time one pedestrian step (plain) vs blocks of N rows")
    ap.add_argument("--lidar-trim", action="store_true",
                    help="time every row over the padded candidate lists (plain) vs sorted blocks over their own "
                         "(the ray cast and the pedestrians' wall distances)")
    ap.add_argument("--episode-pool", type=int, default=0,
                    help="time per-reset draws (plain) vs a pool of N episodes (with --geodesic: both geodesic)")
    ap.add_argument("--paper-style", action="store_true",
                    help="also time PaperStyleEnv (Gym + Shapely, one robot) per map and crowd; a column of ratios")
    ap.add_argument("--against", metavar="REV", help="time this checkout against git revision REV (same run)")
    ap.add_argument("--rounds", type=int, default=3, help="with --against: alternating rounds (best of)")
    args = ap.parse_args()
    if args.against:
        torch.set_num_threads(args.threads)
        print(f"device {args.device} ({platform.processor() or platform.machine()}), torch {torch.__version__}, "
              f"threads {args.threads}", flush=True)
        return compare_revisions(args)
    if sum((args.compile, args.compile_step, args.geodesic and not args.episode_pool, args.episode_pool > 0,
            args.sfm_neighbours > 0, args.denormal, args.lidar_chunk > 0, args.sfm_chunk > 0, args.lidar_trim)) > 1:
        ap.error("--compile, --compile-step, --geodesic, --episode-pool, --sfm-neighbours, --denormal, --lidar-chunk, "
                 "--sfm-chunk: one comparison per run")
    torch.set_num_threads(args.threads)
    print(f"device {args.device} ({platform.processor() or platform.machine()}), torch {torch.__version__}, "
          f"threads {torch.get_num_threads()}", flush=True)
    other = f"pool of {args.episode_pool}" if args.episode_pool else "compiled" if args.compile else \
        "compiled step" if args.compile_step else \
        "geodesic reward" if args.geodesic else \
        f"SFM k = {args.sfm_neighbours}" if args.sfm_neighbours else "flush-to-zero" if args.denormal else \
        f"lidar blocks of {args.lidar_chunk}" if args.lidar_chunk else \
        f"SFM blocks of {args.sfm_chunk}" if args.sfm_chunk else "sorted lidar blocks" if args.lidar_trim else None
    paper = " vs paper-style |" if args.paper_style else ""
    if other:
        print(f"| map | agents | B | plain env-steps/s | plain ms/step | {other} env-steps/s | {other} ms/step | "
              "ratio |" + paper)
        print("|---|---|---|---|---|---|---|---|" + "---|" * args.paper_style)
    else:
        print("| map | agents | B | env-steps/s | ms / step |" + paper)
        print("|---|---|---|---|---|" + "---|" * args.paper_style)
    for m in args.maps:
        for a in args.agents:
            if args.paper_style:  # the baseline, once per map and crowd (one robot: B does not apply)
                ref, ref_ms = bench_paper_style(m, a, 30 if args.quick else 100)
                print(f"| {m} | {a} | paper-style (1 robot) | {ref:,.0f} | {ref_ms:.2f} |", flush=True)
            for b in args.batches:
                work = b * max(1, a) ** 1.3
                steps = max(3, min(200, int(2e6 / max(1.0, work)))) if not args.quick else 3 if b >= 1024 else 20
                sps, ms = bench(m, b, a, steps, args.device, flush_denormal=not args.denormal,
                                lidar_chunk=0 if args.lidar_chunk else 64, sfm_chunk=0 if args.sfm_chunk else 256,
                                lidar_trim=not args.lidar_trim, geodesic=args.geodesic and args.episode_pool > 0,
                                episode_pool=0 if args.episode_pool else None)
                if not other:
                    print(f"| {m} | {a} | {b} | {sps:,.0f} | {ms:.2f} |" + (f" {sps / ref:,.0f}x |" if paper else ""),
                          flush=True)
                    continue
                csps, cms = bench(m, b, a, steps, args.device, compile=args.compile, compile_step=args.compile_step,
                                  geodesic=args.geodesic,
                                  sfm_neighbours=args.sfm_neighbours,  # flush-to-zero: the default
                                  lidar_chunk=args.lidar_chunk or 64, sfm_chunk=args.sfm_chunk or 256,
                                  episode_pool=args.episode_pool or None)
                print(f"| {m} | {a} | {b} | {sps:,.0f} | {ms:.2f} | {csps:,.0f} | {cms:.2f} | {csps / sps:.1f}x |"
                      + (f" {sps / ref:,.0f}x / {csps / ref:,.0f}x |" if paper else ""), flush=True)


if __name__ == "__main__":
    main()
