"""Build an inference-time strategy (a transform stack) from a list of names, validating order and combination.

Names, in their pipeline order (SPEC §5.4: APP modifies the lidar → hybrid action → AT check):
``app`` (observation) → ``sfm_delta`` (hybrid action) → ``at`` (override). ``[]`` is OP-DDPG,
``[sfm_delta]`` the hybrid model, ``[sfm_delta, at]`` AT, ``[app, sfm_delta]`` APP,
``[app, sfm_delta, at]`` APP+AT. Beyond the paper, ``global_path`` (first: it rewrites the goal the policy
sees; planned on the map, or map-less with ``source="scan"`` on the robot's own scans,
:mod:`trl_nav.transforms.global_path`) runs with or without the others, and ``track_memory``
(first of all: it keeps the people the tracker stopped reporting, :mod:`trl_nav.transforms.track_memory`) with
any stage that reads the tracks; ``collision_monitor`` (last of all: Nav2's approach check on the command the
robot executes, :mod:`trl_nav.transforms.collision_monitor`) with or without the others.
"""

from __future__ import annotations

from torchrl.envs import CatFrames, Compose, EnvBase, Transform, TransformedEnv

from trl_nav.envs.observation import derived_generator
from trl_nav.transforms.anticipative_turn import AnticipativeTurn
from trl_nav.transforms.collision_monitor import CollisionMonitor
from trl_nav.transforms.global_path import GlobalPathGoal
from trl_nav.transforms.pedestrian_propagation import PedestrianPropagation
from trl_nav.transforms.robot_pedestrian_propagation import RobotPedestrianPropagation
from trl_nav.transforms.social_force_delta import SocialForceDelta
from trl_nav.transforms.track_memory import TrackMemory

FACTORIES = {"track_memory": TrackMemory, "global_path": GlobalPathGoal, "app": PedestrianPropagation,
             "sfm_delta": SocialForceDelta, "arp": RobotPedestrianPropagation, "at": AnticipativeTurn,
             "collision_monitor": CollisionMonitor}
PIPELINE_ORDER = ("track_memory", "global_path", "app", "sfm_delta", "arp", "at", "collision_monitor")
#: They rewrite what the policy (and the later stages) see; the others its action (inv).
OBSERVATION_STAGES = ("track_memory", "global_path", "app")
WHY = {
    ("sfm_delta", "app"): "APP changes the lidar the policy sees, so it must come before the hybrid action",
    ("at", "sfm_delta"): "AT overrides the hybrid action, so it must come after sfm_delta",
    ("at", "app"): "AT checks the action the policy chose from APP's lidar, so APP must come first",
    ("arp", "sfm_delta"): "ARP rolls the hybrid policy forward, so sfm_delta must come first",
    ("at", "arp"): "AT is the last safety check on the action ARP picked",
    ("arp", "app"): "ARP reads the scan APP leaves under lidar_real, so APP must come first",
    **{(n, "global_path"): "global_path rewrites the goal every other stage and the policy read, so it comes first"
       for n in ("app", "sfm_delta", "arp", "at")},
    **{(n, "track_memory"): "track_memory completes the tracker's report that every other stage reads, so it "
       "comes first" for n in ("global_path", "app", "sfm_delta", "arp", "at")},
    **{("collision_monitor", n): "collision_monitor is the last check on the command the robot executes, so it "
       "comes last" for n in ("track_memory", "global_path", "app", "sfm_delta", "arp", "at")},
}

PRESETS = {"op_ddpg": [], "hybrid": ["sfm_delta"], "at": ["sfm_delta", "at"], "arp": ["sfm_delta", "arp"],
           "app": ["app", "sfm_delta"], "app_at": ["app", "sfm_delta", "at"],
           # beyond the paper: the learned policy following a global path on the map (map-based, like NS-DWA)
           "op_ddpg_path": ["global_path"], "app_path": ["global_path", "app", "sfm_delta"]}
#: Map-based planners that replace the learned policy (:mod:`trl_nav.planners`), with the transforms
#: around them: DWA alone, and DWA with APP's circles in its scan (its local costmap; SPEC §6.4).
PLANNER_PRESETS = {"dwa": [], "dwa_app": ["app"]}


def validate_strategy(names: list[str], planner: bool = False) -> list[str]:
    """Check a transform list; raise ``ValueError`` saying what is wrong and why. With ``planner``, the
    list wraps a map-based planner (only ``app`` may: its circles enter the planner's costmap)."""
    if planner:
        bad = [n for n in names if n not in ("track_memory", "app")]
        if bad:
            raise ValueError(f"transform(s) {bad} act on the learned policy's action; around a planner only "
                             "app (circles in its costmap, after track_memory) applies")
        if "track_memory" in names and names != ["track_memory", "app"]:
            raise ValueError("track_memory completes the tracks that app reads: around a planner it comes with "
                             "app, before it ([track_memory, app])")
        return list(names)
    unknown = [n for n in names if n not in FACTORIES]
    if unknown:
        raise ValueError(f"unknown transform(s) {unknown}; valid: {', '.join(PIPELINE_ORDER)}")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"transform(s) {dup} listed twice; each stage runs once per step")
    if "track_memory" in names and "sfm_delta" not in names:
        raise ValueError("track_memory keeps tracks for the stages that read them (sfm_delta and app, arp, at on "
                         "top of it): without sfm_delta nothing reads them")
    if any(n in names for n in ("app", "arp", "at")) and "sfm_delta" not in names:
        raise ValueError("app, arp and at run on top of the hybrid model (SPEC §5: never on OP-DDPG alone); "
                         "add sfm_delta")
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            if PIPELINE_ORDER.index(a) > PIPELINE_ORDER.index(b):
                raise ValueError(f"invalid order: {a} listed before {b}: {WHY.get((a, b), 'see SPEC §5.4')}")
    return list(names)


def check_params(names: list[str], params: dict) -> None:
    """``params`` (``{stage: {kwarg: value}}``) name only stages of ``names``: else ``ValueError`` naming them."""
    unknown = sorted(set(params) - set(names))
    if unknown:
        raise ValueError(f"parameters given for transform(s) {unknown} that are not in the strategy {names}")


def build_strategy(names: list[str], env: EnvBase | None = None, policy=None, planner: bool = False,
                   **params) -> Compose:
    """The transforms of ``names`` as one ``Compose`` in TorchRL order (observations first; actions so
    that the inverse path runs sfm_delta before at). ``params`` = ``{name: {kwarg: value}}``; the env's
    geometry (dt, radii, lidar) fills what is not given. ``planner``: the list wraps a planner
    (:func:`validate_strategy`)."""
    validate_strategy(names, planner)
    geo = {}
    if env is not None:
        base = env.base_env if hasattr(env, "base_env") else env
        c = base.cfg
        geo = {"track_memory": dict(capacity=c.max_tracked, dt=c.dt),
               "app": dict(dt=c.dt, agent_radius=c.agent_radius, robot_radius=c.robot_radius, range_max=c.range_max,
                           num_beams=c.num_beams, fov_deg=c.fov_deg),
               "sfm_delta": dict(dt=c.dt, low=(c.v_min, -c.w_max), high=(c.v_max, c.w_max),
                                 robot_radius=c.robot_radius, num_beams=c.num_beams, fov_deg=c.fov_deg),
               "at": dict(dt=c.dt, robot_radius=c.robot_radius, agent_radius=c.agent_radius, range_max=c.range_max,
                          num_beams=c.num_beams, fov_deg=c.fov_deg)}
        geo["arp"] = {**geo["at"], "goal_tolerance": c.goal_tolerance}
        geo["collision_monitor"] = dict(robot_radius=c.robot_radius, range_max=c.range_max, num_beams=c.num_beams,
                                        fov_deg=c.fov_deg)
    check_params(names, params)
    if "arp" in names and policy is None:
        raise ValueError("arp rolls the policy forward: pass policy=<actor> to build_strategy / with_strategy")
    made: dict[str, Transform] = {}
    for n in names:
        kw = {**geo.get(n, {}), **params.get(n, {})}
        if n == "arp":
            kw = {"policy": policy, "sfm": made.get("sfm_delta"), **kw}
        made[n] = FACTORIES[n](**kw)
    obs = [made[n] for n in names if n in OBSERVATION_STAGES]
    act = [made[n] for n in reversed(names) if n not in OBSERVATION_STAGES]  # inverse runs last-to-first
    return Compose(*obs, *act)


TRACKERS = ("gt", "noisy", "lidar")


#: The lidar tracker's arguments that come from the env (its lidar layout and step).
TRACKER_LAYOUT = ("capacity", "dt", "range_max", "num_beams", "fov_deg")


def check_tracker_options(kind: str, options, where: str = "tracker options") -> None:
    """Raise ``ValueError`` / ``TypeError`` naming what is wrong with a recipe's ``options`` for a ``kind`` tracker
    (``lidar`` or ``noisy``): not a mapping, the layout (the env's) or the scan it reads, an unknown option or a
    bad value. ``where`` names them in the message."""
    from trl_nav.transforms.trackers import LidarTracker, NoisyTracker

    if not isinstance(options, dict):
        raise ValueError(f"{where} must be a mapping of tracker options, got {options!r}")
    layout = sorted(set(options) & {*TRACKER_LAYOUT, "scan_key"})
    if layout:
        raise ValueError(f"{where} {layout}: the tracker's layout comes from the env")
    (LidarTracker if kind == "lidar" else NoisyTracker)(**options)  # an unknown option or a bad value raises


def make_tracker(kind: str, env: EnvBase | None = None, **options):
    """The tracker transform for ``kind`` (``gt`` = the env's own ground truth: None, and ``options`` do not
    apply); ``options``: keyword arguments of :class:`~trl_nav.transforms.trackers.LidarTracker` (beyond the
    lidar layout, which comes from the env) or of :class:`~trl_nav.transforms.trackers.NoisyTracker`."""
    if kind not in TRACKERS:
        raise ValueError(f"unknown tracker {kind!r}; valid: {', '.join(TRACKERS)}")
    if kind == "gt":
        return None
    from trl_nav.transforms.trackers import LidarTracker, NoisyTracker

    if kind == "noisy":
        return NoisyTracker(**options)
    if env is None:
        raise ValueError("the lidar tracker is sized from the env (beams, FOV, range): pass env=<the env>")
    base = env.base_env if hasattr(env, "base_env") else env
    c = base.cfg
    given = sorted(set(TRACKER_LAYOUT) & set(options))
    if given:
        raise ValueError(f"tracker options {given} come from the env (its lidar layout and step); give only the "
                         "tracker's own options (gate_m, max_misses, confirm_hits, meas_std, accel_std, "
                         "scan_noise_weight, foreground_m)")
    return LidarTracker(capacity=c.max_tracked, dt=c.dt, range_max=c.range_max, num_beams=c.num_beams,
                        fov_deg=c.fov_deg, **options)


def with_strategy(env: EnvBase, names: list[str] | str, policy=None, tracker: str = "gt", planner: bool = False,
                  **params) -> EnvBase:
    """``env`` wrapped with a tracker and a strategy (a preset name or a list of transform names);
    ``planner``: the transforms wrap a map-based planner (``PLANNER_PRESETS``). ``params``: ``{stage: {kwarg:
    value}}``; under ``lidar_tracker`` / ``noisy_tracker`` the options of that tracker (:func:`make_tracker`),
    used where ``tracker`` names it.

    With an observation history (θ_n > 1: ``env`` is a ``TransformedEnv`` holding a ``CatFrames``), the tracker
    and the strategy are inserted into ``env``'s own transforms just before the history
    (``TransformedEnv.insert_transform``) and ``env`` is returned: they see each step's own scan and goal, and
    every frame the policy sees carries APP's circles of its own step, as when it was the newest."""
    if isinstance(names, str):
        presets = PLANNER_PRESETS if planner else PRESETS
        if names not in presets:
            raise ValueError(f"unknown strategy {names!r}; presets: {', '.join(presets)}")
        names = presets[names]
    parts = []
    options = {kind: params.pop(f"{kind}_tracker", {}) for kind in ("lidar", "noisy")}
    t = make_tracker(tracker, env, **options.get(tracker, {}))
    if t is not None:
        parts.append(t)
    if names:
        parts.extend(list(build_strategy(list(names), env, policy=policy, planner=planner, **params)))
    base = env.base_env if hasattr(env, "base_env") else env
    for p in parts:  # each randomised transform draws from a stream of its own, fixed by the env seed (CRN)
        p.to(base.device)  # its buffers where the env runs
        p.env_rng = derived_generator(base.rng, type(p).__name__)
    at = _history_index(env)
    if parts and at is not None:
        for j, p in enumerate(parts):
            env.insert_transform(at + j, p)
        return env
    return TransformedEnv(env, Compose(*parts)) if parts else env


def _history_index(env: EnvBase) -> int | None:
    """Where ``env``'s θ_n history (a ``CatFrames`` among its own transforms) sits, or None."""
    if not isinstance(env, TransformedEnv):
        return None
    ts = list(env.transform) if isinstance(env.transform, Compose) else [env.transform]
    return next((i for i, t in enumerate(ts) if isinstance(t, CatFrames)), None)
