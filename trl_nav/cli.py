"""``trl-nav``: demo, map rendering, training and evaluation from the command line."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

import yaml

from trl_nav.eval.metrics import sr_cr_tr
from trl_nav.train.checkpoint import default_checkpoint

DEFAULT_CHECKPOINT = default_checkpoint()


def key_values(items: list[str]) -> dict:
    """``["k=v", ...]`` → ``{k: v}``, each value read as YAML (``3`` an int, ``0.5`` a float, ``[1, 2]`` a list);
    an item without ``=`` exits naming it."""
    out = {}
    for item in items:
        if "=" not in item:
            raise SystemExit(f"error: override {item!r} must be key=value")
        k, v = item.split("=", 1)
        out[k] = yaml.safe_load(v)
    return out


def _tuplify(d: dict) -> dict:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}


def cmd_map_show(args) -> None:
    """``trl-nav map show``: render a map (built-in, ROS .yaml, GeoJSON or procedural) to a PNG."""
    import torch

    from trl_nav.envs.config import NavEnvConfig
    from trl_nav.envs.render import atomic_save, draw_disc, draw_map, map_view
    from trl_nav.maps import load_map
    from trl_nav.sim.sampling import FreeSpaceSampler, sample_start_goal_ed

    cfg = NavEnvConfig()
    world = load_map(args.map)
    view = map_view(world, args.px)
    img = draw_map(world, view)
    from PIL import ImageDraw

    draw = ImageDraw.Draw(img)
    gen = torch.Generator().manual_seed(args.seed)
    # The env's sampler (its start clearance, connected at the robot's radius + 5 cm) and ED goal range.
    sampler = FreeSpaceSampler(world, cfg.start_clearance, cfg.robot_radius + 0.05)
    s, g = sample_start_goal_ed(sampler, args.pairs, gen, cfg.goal_dist_range)
    for (sx, sy), (gx, gy) in zip(s.tolist(), g.tolist()):
        draw.line([view.px(sx, sy), view.px(gx, gy)], fill=(200, 0, 200), width=1)
        draw_disc(draw, view, sx, sy, cfg.robot_radius, fill=(30, 80, 200))
        draw_disc(draw, view, gx, gy, cfg.robot_radius, outline=(230, 0, 200), width=2)
    out = Path(args.out or f"outputs/map_{Path(str(args.map)).stem}.png")
    atomic_save(img, out)
    print(f"{world.name}: {world.size_m[0]:.1f} x {world.size_m[1]:.1f} m, {len(world.segments)} wall segments, "
          f"free {100 * world.free.mean():.1f} % -> {out}")


def cmd_map_check(args) -> None:
    """``trl-nav map check``: can a robot of this radius drive the map's episodes? Its free components at the
    robot's clearance, and over ED start/goal pairs drawn as the env draws them, the space to spare each side at
    the narrowest passage of the widest route between them (``WorldMap.passage_clearance_m``)."""
    import numpy as np
    import torch

    from trl_nav.envs.config import NavEnvConfig
    from trl_nav.maps import load_map
    from trl_nav.sim.sampling import FreeSpaceSampler, SamplingError, sample_start_goal_ed

    cfg = NavEnvConfig()
    radius = cfg.robot_radius if args.robot_radius is None else args.robot_radius
    lo, hi = cfg.goal_dist_range if args.goal_dist is None else args.goal_dist
    if not (radius > 0 and 0 <= lo <= hi and args.pairs > 0 and args.tight >= 0):
        raise SystemExit(f"error: map check needs --robot-radius > 0, 0 <= LO <= HI for --goal-dist, --pairs > 0 and "
                         f"--tight >= 0; got {radius}, {(lo, hi)}, {args.pairs}, {args.tight}")
    world = load_map(args.map)
    # The env's sampler: start and goal cells with the start clearance, connected at the robot's radius + 5 cm.
    connect = radius + 0.05
    sampler = FreeSpaceSampler(world, cfg.start_clearance, connect)
    labels = world.components(connect)
    areas = np.sort(np.bincount(labels.ravel())[1:])[::-1] * world.raster_res_m ** 2
    free_m2 = world.free.sum() * world.raster_res_m ** 2
    print(f"{world.name}: {world.size_m[0]:.1f} x {world.size_m[1]:.1f} m, free {free_m2:.1f} m²; "
          f"robot radius {radius:.2f} m: {len(areas)} free component(s) at clearance >= {connect:.2f} m "
          f"(largest {', '.join(f'{a:.1f}' for a in areas[:3])} m²)")
    gen = torch.Generator().manual_seed(args.seed)
    try:
        s, g = sample_start_goal_ed(sampler, args.pairs, gen, (lo, hi))
    except SamplingError as e:
        raise SystemExit(f"error: {world.name}: no ED pairs {lo}-{hi} m for a robot of radius {radius} m: "
                         f"{e}") from None
    spare = world.passage_clearance_m(s.double().numpy(), g.double().numpy(), connect) - radius
    q10, q50, q90 = np.nanpercentile(spare, [10, 50, 90])
    print(f"{args.pairs} ED pairs {lo:g}-{hi:g} m (seed {args.seed}): space to spare each side at the narrowest "
          f"passage of the widest route: median {q50:.2f} m (10 % {q10:.2f}, 90 % {q90:.2f}); "
          f"{100 * np.mean(spare < args.tight):.0f} % of the pairs under {args.tight:g} m")


def _with_device(args) -> list[str]:
    """The dotted recipe overrides of a command, with ``--device`` as the recipe's ``device`` when given."""
    return [*args.overrides, *([f"device={args.device}"] if args.device else [])]


def cmd_train(args) -> None:
    """``trl-nav train RECIPE``: train (or resume) a DDPG policy from a recipe."""
    from trl_nav.train.config import TrainConfig
    from trl_nav.train.ddpg import export_policy, resume_or_start
    from trl_nav.typed_config import load_config

    cfg = load_config(TrainConfig, args.recipe, _with_device(args))
    trainer = resume_or_start(cfg, args.resume, fresh_if_missing=args.fresh_if_missing)
    metrics = trainer.train()
    # The run's own frame count; the last held-out evaluation may be older (its frames kept apart).
    last = {k: v for k, v in metrics.items() if k != "frames"}
    print(json.dumps({"frames": trainer.frames, "updates": trainer.updates,
                      "last_eval_frames": metrics.get("frames"), **last}))
    if args.export:
        export_policy(trainer.state_dict(), args.export)
        print(f"policy written to {args.export}")


def cmd_sweep(args) -> None:
    """``trl-nav sweep RECIPE``: a grid of training runs (reward weights, seeds) to one results table."""
    from trl_nav.train.sweep import load_sweep, run_sweep

    if args.workers < 1:
        raise SystemExit(f"error: --workers must be >= 1, got {args.workers}")
    sweep = load_sweep(args.recipe, args.overrides)
    run_sweep(sweep, ray=args.ray or args.ray_address is not None, workers=args.workers,
              ray_address=args.ray_address)
    print((Path(sweep.out) / "table.md").read_text())


def _load_policy(path):
    from trl_nav.train.policy import load_actor

    actor, cfg, ckpt = load_actor(path)
    return actor, cfg


def cmd_eval_recipe(args) -> None:
    """``trl-nav eval RECIPE``: run an evaluation recipe's cells and write its tables."""
    from trl_nav.eval.harness import Harness, load_recipe

    recipe = load_recipe(args.recipe, _with_device(args))
    if args.workers < 1:
        raise SystemExit(f"error: --workers must be >= 1, got {args.workers}")
    out = args.out or f"outputs/eval/{recipe.name}"
    h = Harness(recipe, out, checkpoint=args.checkpoint)  # --checkpoint: the weights of models naming none
    if args.episode:
        try:
            cell, model, index = args.episode.rsplit(":", 2)
            index = int(index)
        except ValueError:
            raise SystemExit(f"error: --episode must be CELL:MODEL:INDEX, got {args.episode!r}") from None
        path, outcome = h.replay(cell, model, index, args.gif or f"{out}/{cell}_{model}_{index}.gif")
        print(f"{cell} / {model} / episode {index}: {outcome} -> {path}")
        return
    if args.verify is not None:
        if args.verify < 1:
            raise SystemExit(f"error: --verify must be >= 1, got {args.verify}")
        checks = h.verify(args.verify)
        for c in checks:
            print(f"{c['cell']}: {'identical' if c['identical'] else 'DIFFERENT'} (stored SR {c['stored_SR']:.0f}, "
                  f"now {c['SR']:.0f})")
        stale = sum(not c["identical"] for c in checks)
        if stale:
            raise SystemExit(f"{stale} of {len(checks)} checked cells of {out} differ from this checkout's: re-run it "
                             f"(delete {Path(out) / 'results.json'} or the cells)")
        return
    h.run(workers=args.workers, ray=args.ray or args.ray_address is not None, ray_address=args.ray_address)
    print((Path(out) / "table.md").read_text())


def cmd_eval(args) -> None:
    """``trl-nav eval --scenario S``: one scenario, one strategy; SR-CR-TR and driving metrics."""
    import torch

    if args.recipe and "=" in args.recipe:  # a key=value override, not a recipe
        args.overrides.insert(0, args.recipe)
        args.recipe = None
    if args.recipe:
        return cmd_eval_recipe(args)
    if not args.scenario:
        raise SystemExit("error: give an eval RECIPE, or --scenario NAME with --checkpoint")
    if args.episodes < 1:
        raise SystemExit(f"error: --episodes must be >= 1, got {args.episodes}")

    from trl_nav.envs.episodes import run_first_episodes
    from trl_nav.envs.recording import record_episode_gif
    from trl_nav.envs.scenarios import make_env
    from trl_nav.eval.difficulty import shortest_path_m
    from trl_nav.eval.metrics import driving_quality

    torch.set_num_threads(1)
    actor, cfg = _load_policy(args.checkpoint)
    device = args.device or "cpu"
    from trl_nav.typed_config import require_device

    require_device("--device", device)
    actor = actor.to(device)
    overrides = _tuplify(key_values(args.overrides))
    overrides.setdefault("history", cfg.env.history)
    from trl_nav.train.policy import with_policy_strategy

    def build(batch):
        return with_policy_strategy(make_env(args.scenario, batch_size=batch, seed=args.seed, device=device,
                                             **overrides), args.strategy, actor, cfg, args.tracker)

    env = build(args.episodes)
    res = run_first_episodes(env, actor)
    base = env.base_env
    shortest = shortest_path_m(base.world, res.start.cpu().numpy(), res.goal.cpu().numpy(), base.cfg.robot_radius)
    quality = driving_quality(res.outcome.tolist(), res.steps.tolist(), res.path_length.tolist(), shortest.tolist(),
                              res.dv_sum.tolist(), res.dw_sum.tolist())
    rates = {**res.rates(), **quality}
    ratio = "—" if quality["path_ratio"] is None else f"{quality['path_ratio']:.2f}"
    print(f"{args.scenario} [{args.strategy}, tracker {args.tracker}]: SR-CR-TR = "
          f"{sr_cr_tr(rates)}, SPL {quality['SPL']:.2f}, path/shortest {ratio}, mean |dw| "
          f"{quality['dw_mean']:.3f} rad/s per step ({args.episodes} episodes, seed {args.seed})")
    if args.json:
        from trl_nav.atomic import atomic_write_text

        atomic_write_text(args.json, json.dumps({**rates, "episodes": args.episodes, "scenario": args.scenario,
                                                 "strategy": args.strategy, "tracker": args.tracker,
                                                 "seed": args.seed, "checkpoint": str(args.checkpoint),
                                                 "overrides": {k: list(v) if isinstance(v, tuple) else v
                                                               for k, v in overrides.items()},
                                                 "outcomes": res.outcome.tolist()}, indent=1))
    if args.gif:
        path, outcome = record_episode_gif(build(1), actor, args.gif)
        print(f"episode GIF ({outcome}) -> {path}")


def cmd_demo(args) -> None:
    """``trl-nav demo``: a short evaluation of the shipped policy and a GIF."""
    import torch

    from trl_nav.envs.episodes import run_first_episodes
    from trl_nav.envs.recording import GoalSeeker, record_episode_gif
    from trl_nav.envs.scenarios import make_env

    torch.set_num_threads(1)
    if args.scripted:
        policy, history, name = GoalSeeker(), 1, "scripted goal-seeker (--scripted)"
    else:  # a missing policy is an error naming where to get one, never a silent fallback
        policy, cfg = _load_policy(args.checkpoint)
        history, name = cfg.env.history, f"trained OP-DDPG ({Path(args.checkpoint).name})"
    env = make_env(args.scenario, batch_size=args.episodes, seed=args.seed, history=history)
    res = run_first_episodes(env, policy)
    r = res.rates()
    print(f"policy: {name}")
    print(f"scenario {args.scenario}: {args.episodes} episodes, SR-CR-TR = {sr_cr_tr(r)}")
    print("outcomes:", " ".join("SCT"[int(o)] for o in res.outcome))
    path, outcome = record_episode_gif(make_env(args.scenario, batch_size=1, seed=args.seed, history=history),
                                       policy, args.gif)
    print(f"episode GIF ({outcome}) -> {path}")


def cmd_export(args) -> None:
    """``trl-nav export``: the actor (or the whole pipeline) to TorchScript / torch.export."""
    from trl_nav.io.export import SUFFIX, export_actor

    if args.model_from and not args.pipeline:
        raise SystemExit("--model-from selects the stages of a --pipeline export; add --pipeline")
    if args.pipeline:
        from trl_nav.io.export import export_pipeline, pipeline_options

        options: dict = {}
        if args.model_from:  # checked before anything is written
            from trl_nav.eval.harness import _strategy_names, load_recipe

            recipe_path, name = args.model_from
            recipe = load_recipe(recipe_path)
            if name not in recipe.models:
                raise SystemExit(f"{recipe_path}: no model {name!r}; models: {', '.join(recipe.models)}")
            model = recipe.models[name]
            try:
                options = pipeline_options(_strategy_names(model), model.params)
            except ValueError as err:
                raise SystemExit(f"{recipe_path}: models.{name}: {err}") from None
        out = args.out or str(Path(args.checkpoint).with_suffix(".pipeline.ts"))
        path, side = export_pipeline(args.checkpoint, out, **options)
        stages = " + ".join(["APP"] * options.get("app", True) + ["actor"] + ["SFM delta"] * options.get("sfm", True)
                            + ["collision monitor"] * (options.get("monitor") is not None))
        print(f"pipeline ({stages}, TorchScript): {path} (+ {side})")
        return
    out = args.out or str(Path(args.checkpoint).with_suffix(SUFFIX.get(args.format, "")))
    path, side = export_actor(args.checkpoint, args.format, out)
    print(f"{args.format}: {path} (+ {side})")


def cmd_replay(args) -> None:
    """``trl-nav replay BAG``: run a policy or the deployed controller over a bag's LaserScans."""
    import torch

    from trl_nav.robot.replay import replay_bag

    torch.set_num_threads(1)
    try:
        gx, gy = (float(v) for v in args.goal.split(","))
    except ValueError:
        raise SystemExit(f"error: --goal must be X,Y in metres, got {args.goal!r}") from None
    controller = None
    model, history = None, 1
    side = Path(args.model + ".json") if args.model else None
    meta = json.loads(side.read_text()) if side is not None and side.exists() else {}
    if args.model and meta.get("format") == "torchscript-pipeline":
        from trl_nav.robot.controller import NavController

        controller = NavController(args.model, mount_yaw=args.mount_yaw, mount_xy=(args.mount_x, args.mount_y))
    elif args.model:
        model = torch.jit.load(args.model)
        history = meta.get("input", {}).get("history", 1)
    else:
        from trl_nav.io.export import DeployableActor

        actor, cfg = _load_policy(args.checkpoint)
        model, history = DeployableActor(actor.module, 64, cfg.env.history), cfg.env.history
    rows = replay_bag(args.bag, args.topic, (gx, gy), model, history=history, out_csv=args.out, gif=args.gif,
                      mount_yaw=args.mount_yaw, mount_xy=(args.mount_x, args.mount_y), controller=controller)
    v = [r["v_mps"] for r in rows]
    print(f"{len(rows)} scans from {args.bag}:{args.topic}; mean v {sum(v) / len(v):.2f} m/s; commands -> {args.out}"
          + (f", GIF -> {args.gif}" if args.gif else ""))


def cmd_record(args) -> None:
    """``trl-nav record``: simulate episodes and write them as an MCAP bag (ROS 2 messages)."""
    import torch

    from trl_nav.envs.scenarios import make_env
    from trl_nav.io.recorder import record_episodes
    from trl_nav.train.policy import with_policy_strategy

    torch.set_num_threads(1)
    if args.scenario.endswith((".yaml", ".yml")):  # an eval recipe: one bag per scenario x model
        from trl_nav.eval.harness import Harness, load_recipe

        recipe = load_recipe(args.scenario)
        h = Harness(recipe, Path(args.out).parent / "_record")
        out_dir = Path(args.out).with_suffix("")
        for s in recipe.scenarios:
            for m in recipe.models:
                env, actor = h.env_for(recipe.scenarios[s], recipe.models[m], recipe.trackers[0], batch=1)
                safe = "".join(ch if ch.isalnum() else "_" for ch in f"{s}__{m}")
                path = record_episodes(env, actor, out_dir / f"{safe}.mcap", recipe.scenarios[s].scenario,
                                       recipe.seed)
                print(f"{s} / {m} -> {path}")
        return
    actor, cfg = _load_policy(args.checkpoint)
    overrides = _tuplify(key_values(args.overrides))
    env = with_policy_strategy(make_env(args.scenario, batch_size=1, seed=args.seed, history=cfg.env.history,
                                        **overrides), args.strategy, actor, cfg, args.tracker)
    path = record_episodes(env, actor, args.out, args.scenario, args.seed)
    print(f"episode of {args.scenario} [{args.strategy}] -> {path}")


def build_parser() -> argparse.ArgumentParser:
    """The ``trl-nav`` argument parser (one sub-command per ``cmd_*``)."""
    p = argparse.ArgumentParser(prog="trl-nav", description=__doc__)
    sub = p.add_subparsers(dest="cmd", required=True)

    d = sub.add_parser("demo", help="short evaluation of the shipped policy + an episode GIF")
    d.add_argument("--scenario", default="train")
    d.add_argument("--episodes", type=int, default=20)
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--gif", default="outputs/demo.gif")
    d.add_argument("--checkpoint", default=str(DEFAULT_CHECKPOINT), help="policy weights (default: the shipped one)")
    d.add_argument("--scripted", action="store_true", help="run the scripted goal-seeker instead of a policy")
    d.set_defaults(func=cmd_demo)

    m = sub.add_parser("map", help="map tools")
    msub = m.add_subparsers(dest="map_cmd", required=True)
    ms = msub.add_parser("show", help="render a map (PNG) with sample start/goal pairs")
    ms.add_argument("map", help="built-in name or a .yaml / .geojson path")
    ms.add_argument("--out", default=None)
    ms.add_argument("--pairs", type=int, default=8)
    ms.add_argument("--seed", type=int, default=0)
    ms.add_argument("--px", type=int, default=900)
    ms.set_defaults(func=cmd_map_show)
    mc = msub.add_parser("check", help="can a robot of this radius pass? free components and the narrowest "
                                       "passage of ED start/goal pairs")
    mc.add_argument("map", help="built-in name or a .yaml / .geojson path")
    mc.add_argument("--robot-radius", type=float, default=None, help="[m] (default: the env's)")
    mc.add_argument("--goal-dist", type=float, nargs=2, metavar=("LO", "HI"), default=None,
                    help="ED goal distance range [m] (default: the env's)")
    mc.add_argument("--pairs", type=int, default=200)
    mc.add_argument("--seed", type=int, default=0)
    mc.add_argument("--tight", type=float, default=0.1, help="report the share of pairs with less to spare [m]")
    mc.set_defaults(func=cmd_map_check)

    t = sub.add_parser("train", help="train OP-DDPG from a recipe")
    t.add_argument("recipe")
    t.add_argument("overrides", nargs="*", help="dotted overrides, e.g. reward.col=-80")
    t.add_argument("--resume", action="store_true",
                   help="continue from <logger.dir>/checkpoint.pt (an error if none, unless --fresh-if-missing)")
    t.add_argument("--fresh-if-missing", action="store_true",
                   help="with --resume: start a fresh run when <logger.dir> holds no checkpoint (e.g. restart loops)")
    t.add_argument("--export", default=None, help="also write the small policy checkpoint here")
    t.add_argument("--device", default=None, help="cpu | cuda | cuda:N (the recipe's `device`; default: the recipe's)")
    t.set_defaults(func=cmd_train)

    w = sub.add_parser("sweep", help="a grid of training recipes (reward weights, seeds) -> one results table")
    w.add_argument("recipe", help="sweep recipe YAML (recipes/sweep_*.yaml)")
    w.add_argument("overrides", nargs="*", help="dotted overrides of the sweep recipe, e.g. out=runs/s2")
    w.add_argument("--ray", action="store_true", help="runs as Ray tasks (a local cluster of --workers CPUs)")
    w.add_argument("--workers", type=int, default=2, help="CPUs of the local Ray cluster (one run each)")
    w.add_argument("--ray-address", default=None, help="an existing Ray cluster, e.g. ray://head:10001 or auto")
    w.set_defaults(func=cmd_sweep)

    e = sub.add_parser("eval", help="an eval recipe (tables), or SR-CR-TR of a checkpoint on one scenario")
    e.add_argument("recipe", nargs="?", default=None, help="eval recipe YAML (recipes/eval_*.yaml)")
    e.add_argument("--out", default=None, help="recipe mode: output folder (default outputs/eval/<name>)")
    e.add_argument("--episode", default=None, help="recipe mode: CELL:MODEL:INDEX to re-play one episode (--gif)")
    e.add_argument("--workers", type=int, default=1,
                   help="recipe mode: cells in this many processes, one torch thread each (same per-cell results)")
    e.add_argument("--ray", action="store_true",
                   help="recipe mode: cells as Ray tasks (a local cluster of --workers CPUs, or --ray-address)")
    e.add_argument("--ray-address", default=None, help="an existing Ray cluster, e.g. ray://head:10001 or auto")
    e.add_argument("--verify", type=int, default=None, metavar="N",
                   help="recipe mode: recompute N stored cells and check they equal the stored ones bit for bit "
                        "(exit 1 if not: the table came from other code); writes nothing")
    e.add_argument("--checkpoint", default=str(DEFAULT_CHECKPOINT),
                   help="policy weights (recipe mode: of every model that names no checkpoint)")
    e.add_argument("--scenario", default=None)
    e.add_argument("--episodes", type=int, default=100)
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--json", default=None)
    e.add_argument("--gif", default=None)
    e.add_argument("--strategy", default="op_ddpg",
                   help="op_ddpg | hybrid | at | arp | app | app_at (transform stacks of SPEC §4-5)")
    e.add_argument("--tracker", default="gt", help="gt (simulator truth) | noisy | lidar (lidar-only tracker)")
    e.add_argument("--device", default=None, help="cpu | cuda | cuda:N: where env, transforms and policy run "
                   "(recipe mode: the recipe's `device`)")
    e.add_argument("overrides", nargs="*", help="env overrides key=value (e.g. lidar_noise_std=0.2)")
    e.set_defaults(func=cmd_eval)

    x = sub.add_parser("export", help="export the deterministic actor (TorchScript / torch.export / ONNX)")
    x.add_argument("checkpoint")
    x.add_argument("--format", default="torchscript", help="torchscript | export | onnx")
    x.add_argument("--out", default=None)
    x.add_argument("--pipeline", action="store_true", help="export APP + actor + SFM delta as one TorchScript module")
    x.add_argument("--model-from", nargs=2, metavar=("RECIPE", "MODEL"), default=None,
                   help="with --pipeline: the stages and options of MODEL in eval RECIPE (e.g. "
                   "recipes/eval_table2.yaml APP: the hybrid model's obstacle term as the tables ran it); default: "
                   "APP + the paper's delta")
    x.set_defaults(func=cmd_export)

    rc = sub.add_parser("record", help="record an episode as a ROS 2 bag (MCAP) for Foxglove / ROS 2 tools")
    rc.add_argument("scenario", help="a scenario name, or an eval recipe (.yaml): one bag per scenario x model")
    rc.add_argument("--out", default="outputs/episode.mcap")
    rc.add_argument("--checkpoint", default=str(DEFAULT_CHECKPOINT))
    rc.add_argument("--strategy", default="app")
    rc.add_argument("--tracker", default="gt")
    rc.add_argument("--seed", type=int, default=0)
    rc.add_argument("overrides", nargs="*")
    rc.set_defaults(func=cmd_record)

    r = sub.add_parser("replay", help="run the exported actor over a recorded LaserScan stream (MCAP)")
    r.add_argument("bag")
    r.add_argument("--topic", default="/scan")
    r.add_argument("--goal", required=True, help="X,Y in the sensor frame [m]")
    r.add_argument("--model", default=None,
                   help="exported TorchScript actor, or a --pipeline export (then the deployed controller runs: "
                        "lidar-only tracker, APP, actor, SFM delta); default: the actor of --checkpoint")
    r.add_argument("--checkpoint", default=str(DEFAULT_CHECKPOINT))
    r.add_argument("--mount-yaw", type=float, default=0.0, help="sensor yaw in the robot frame [rad]")
    r.add_argument("--mount-x", type=float, default=0.0, help="sensor x in the robot frame [m]")
    r.add_argument("--mount-y", type=float, default=0.0, help="sensor y in the robot frame [m]")
    r.add_argument("--out", default="outputs/replay_commands.csv")
    r.add_argument("--gif", default=None)
    r.set_defaults(func=cmd_replay)
    return p


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``trl-nav`` command."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("torchrl").setLevel(logging.WARNING)  # its INFO chatter drowns the tables
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    # Dotted overrides may come before or after the flags (``train R --resume a.b=1``): argparse only
    # gathers those before the first flag into the positional list; the rest are taken here.
    stray = [x for x in extra if x.startswith("-") or "=" not in x or not hasattr(args, "overrides")]
    if stray:
        parser.error(f"unrecognized arguments: {' '.join(stray)}")
    if extra:
        args.overrides = list(args.overrides) + extra
    try:
        args.func(args)
    except (ValueError, RuntimeError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
