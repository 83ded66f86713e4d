"""Typed configuration of the navigation env (every constant with its unit and SPEC section)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from trl_nav.sim.crossings import CROSSING_CASES, MAX_CROSSING_AGENTS
from trl_nav.sim.pedestrians import ROBOT_FORCES
from trl_nav.sim.reward import RewardWeights
from trl_nav.typed_config import check_types, require

#: Bump when dynamics, observations or reward semantics change; stored in every checkpoint.
ENV_VERSION = "nav-v1"

AGENT_MODELS = ("sfm", "cvm", "replay", "crossing")
GOAL_MODES = ("ed", "pd")


@dataclass
class NavEnvConfig:
    """Configuration of :class:`~trl_nav.envs.nav_env.NavEnv`.

    Attributes mirror SPEC §1 (robot, lidar, episode), §3 (pedestrians) and §7.2 (goals).
    """

    map: str = "train"  # built-in name, a .yaml / .geojson path or "procedural:KIND:SEED"
    map_pool: tuple[str, ...] = ()  # more maps tiled with `map` into one atlas: episodes on every map [PROP]
    procedural_maps: int = 0  # procedurally generated floor plans added to the pool (trl_nav.maps.procedural)
    procedural_seed: int = 0  # seed of the first generated plan (the i-th has procedural_seed + i)
    procedural_kinds: tuple[str, ...] = ("office", "corridors", "hall", "open", "clutter")
    v_max_scale_range: tuple[float, float] = (1.0, 1.0)  # per-episode speed limit × v_max (domain randomisation)
    unknown_is_free: bool = False  # ROS maps: unknown cells are obstacles by default
    dt: float = 0.2  # [s] SPEC §1.1
    max_steps: int = 500  # SPEC §1.7
    robot_radius: float = 0.3  # [m]
    agent_radius: float = 0.3  # [m]
    goal_tolerance: float = 0.3  # [m] SPEC §1.7 / O-1
    v_min: float = -0.2  # [m/s] SPEC §1.3
    v_max: float = 1.0  # [m/s]
    w_max: float = 1.0  # [rad/s]
    num_beams: int = 64  # SPEC §1.4
    fov_deg: float = 220.0
    range_max: float = 5.0  # [m]
    # Rays cast per beam, min-pooled over the beam's sector (± half a beam spacing): what the deployed
    # controller does with a dense real scan (trl_nav.robot.scan: each policy beam takes the minimum return
    # within half a spacing). 1: one ray per beam (SPEC §1.4, the paper's simulator): an obstacle narrower than
    # the spacing (3.5° at 64 beams over 220°: 6 cm at 1 m) can sit unseen between beams [PROP].
    lidar_subrays: int = 1
    goal_mode: str = "ed"  # "ed" (Euclidean) or "pd" (RRT path length), SPEC §7.2
    goal_dist_range: tuple[float, float] = (5.0, 10.0)  # [m]
    start_clearance: float = 0.5  # [m] start and goal clearance from walls
    agent_start_clearance: float = 1.0  # [m] start/goal to any pedestrian at t = 0
    agent_respawn_clearance: float = 1.0  # [m] a respawned CVM agent from the robot [PROP]
    replay_start_candidates: int = 16  # recording start times tried per episode for a clear start/goal
    num_agents: int = 0
    agent_model: str = "sfm"  # "sfm", "cvm", "replay" or "crossing" (E5 forced CVM crossings)
    max_tracked: int = 10  # K, agents reported under ("agents", ...)
    agent_speed_range: tuple[float, float] = (0.6, 1.2)  # [m/s] desired speed v0, SPEC §3.2
    agent_max_speed: float = 1.2  # [m/s] hard cap, SPEC §3.2
    # SPEC §3.3 / O-17 [PROP, decided by evidence: docs/environment.md "Pedestrians and the robot"]: pedestrians
    # see the robot and give way to it by Ferrer's person-robot force ("spherical", SPEC §3.2, parameters
    # agent_robot_sphere = (A [m/s²], B [m], d0 [m], λ): the person-robot values of the IRI people-prediction library);
    # "hm": the robot as one more HM pedestrian (SPEC §3.1: point bodies, ~1 m/s² at contact against a drive of up
    # to 2.4 m/s², so people walk into it); agents_see_robot = False: blind pedestrians (the earlier default)
    agents_see_robot: bool = True
    agent_robot_force: str = "spherical"
    agent_robot_sphere: tuple[float, float, float, float] = (2.66, 0.79, 0.4, 0.59)
    # [PROP] domain randomisation of the crowd's behaviour (training): per episode, the probability that a row's
    # social-force pedestrians see the robot (drawn at its reset); None: agents_see_robot for every row
    agents_see_robot_p: float | None = None
    # [PROP] SFM crowds of random density: per episode ρ ~ U[low, high] agents per 100 m² of the start's free
    # part, at most num_agents (slots); None: every slot walks (the paper's fixed counts)
    agent_density_range: tuple[float, float] | None = None
    sfm_tau: float = 0.5  # [s] relaxation time τ, SPEC §3.2
    sfm_v0_ped: float = 2.1  # [m²/s²] ped-ped potential strength V⁰
    sfm_sigma_ped: float = 0.3  # [m] ped-ped range σ
    sfm_neighbours: int = 0  # [PROP] 0 = exact pair sum; k > 0 = the k nearest others within sfm_cutoff_m
    sfm_cutoff_m: float = 4.5  # [m] pair cut-off of the neighbour list
    replay_file: str | None = None  # 4-column text (frame id x y), 2.5 Hz
    replay_offset: tuple[float, float] = (0.0, 0.0)  # [m] added to the recorded positions
    replay_fps: float = 2.5  # [Hz]
    actuator_noise_std: float = 0.0  # [m/s], [rad/s] added before integration, SPEC §1.9
    goal_noise_std: tuple[float, float] = (0.0, 0.0)  # ([m], [rad]) on the observed goal, SPEC §1.9
    reward: RewardWeights = field(default_factory=RewardWeights)
    fixed_start: tuple[float, float, float] | None = None  # (x, y, heading) for scripted encounters
    fixed_goal: tuple[float, float] | None = None  # (x, y) [m]
    cvm_agents: tuple[tuple[float, float, float, float], ...] | None = None  # CVM initial (x, y, vx, vy)
    crossing_speed: float = 1.0  # [m/s] agent speed of the "crossing" model (E5, SPEC §7.4)
    crossing_jitter: tuple[float, float] = (0.3, 0.5)  # ([m] lateral, [s] timing) uniform half-widths
    crossing_cases: tuple[int, ...] | None = None  # indices into sim.crossings.CROSSING_CASES (None: the 12 of E5)
    crossing_nominal_speed: float = 0.8  # [m/s] robot speed the crossings are timed for (E5 0.8; E6 0.5)
    crossing_model: str = "cvm"  # "cvm": crossing agents keep their velocity (E5); "sfm": social-force people
    # who keep to their crossing velocity unless pushed off it (walls, others, the robot if agents_see_robot)
    compile: bool = False  # fuse the lidar kernel with torch.compile (faster steps, ~30 s first compile)
    # [PROP] The whole world step (crowd, kinematics, collisions, lidar, reward, observation) as one torch.compile
    # graph: no per-kernel Python and dispatch, the thin step of small batches (issue 13; ~40 s first compile).
    # Every row is stepped (finished rows too, as with ``compile``); results agree with eager to float rounding.
    compile_step: bool = False
    lidar_chunk: int = 64  # rows per ray-casting block (cache-sized; bit-identical to one call; 0 = one call; CPU only)
    lidar_trim: bool = True  # eager lidar on long, uneven candidate lists (> 128, > 2x the mean): rows in blocks of 4
    # sorted by list length, each over its own longest list; on any map, more rows than lidar_chunk: blocks of
    # lidar_chunk sorted the same way (bit-identical; False: the padded lists)
    sfm_chunk: int = 256  # rows per pedestrian-step block (the same; 0 = one call; CPU only)
    # ... at most this many pedestrian pairs (rows x P x Q) per block, in whole multiples of 32 rows (at least 32;
    # 0 = sfm_chunk rows whatever the crowd): a crowd of 100 keeps its pair terms in the caches (1.3x per step at
    # B = 100, docs/performance.md); bit-identical to one call; eager only (a compiled step keeps sfm_chunk)
    sfm_block_pairs: int = 131072
    # PD start/goal pairs cached on disk ($TRL_NAV_CACHE or ~/.cache/trl_nav; trl_nav.envs.pd_cache): a hit is
    # bit-identical to planning them again.
    pd_cache: bool = True
    # [PROP] Episodes (start, goal, heading; with geodesic shaping their distance fields) drawn once per seed and
    # goal range on the env's device and indexed by the partial resets of a roll-out, so that they make no host
    # synchronisation (issue 16); a reset of every row (no ``_reset`` mask) draws afresh. None: 4096 (ED) / 1024
    # (PD) on an accelerator, 0 on CPU (a fresh draw per reset, as every table is measured).
    episode_pool: int | None = None
    flush_denormal: bool = True  # torch.set_flush_denormal(True) when the env is built (float32 subnormals are slow)

    @property
    def map_names(self) -> tuple[str, ...]:
        """Every map of the episode pool: ``map``, ``map_pool`` and the procedural plans."""
        from trl_nav.maps import procedural_names

        return (self.map, *self.map_pool, *procedural_names(self.procedural_maps, self.procedural_seed,
                                                            tuple(self.procedural_kinds)))

    def __post_init__(self) -> None:
        if isinstance(self.reward, dict):
            self.reward = RewardWeights(**self.reward)
        check_types(self)  # wrong types (e.g. num_agents='abc') are named errors, lists become tuples
        finite = math.isfinite
        for key in ("dt", "robot_radius", "agent_radius", "goal_tolerance", "v_max", "w_max", "range_max",
                    "fov_deg", "replay_fps", "agent_max_speed", "sfm_tau", "sfm_v0_ped", "sfm_sigma_ped"):
            v = getattr(self, key)
            require(finite(v) and v > 0, key, "a finite number > 0", v)
        for key in ("start_clearance", "agent_start_clearance", "agent_respawn_clearance", "actuator_noise_std"):
            v = getattr(self, key)
            require(finite(v) and v >= 0, key, "a finite number >= 0", v)
        require(all(finite(v) and v >= 0 for v in self.goal_noise_std), "goal_noise_std", "two numbers >= 0",
                self.goal_noise_std)
        require(self.fov_deg <= 360, "fov_deg", "in (0, 360] degrees", self.fov_deg)
        require(finite(self.v_min) and self.v_min <= self.v_max, "v_min", f"<= v_max = {self.v_max}", self.v_min)
        require(finite(self.sfm_cutoff_m) and self.sfm_cutoff_m > 0, "sfm_cutoff_m", "a finite number > 0 [m]",
                self.sfm_cutoff_m)
        for key, low in (("num_beams", 1), ("max_steps", 1), ("max_tracked", 0), ("replay_start_candidates", 1),
                         ("sfm_neighbours", 0), ("lidar_chunk", 0), ("lidar_subrays", 1),
                         ("sfm_chunk", 0), ("sfm_block_pairs", 0)):
            v = getattr(self, key)
            require(v >= low, key, f"an integer >= {low}", v)
        require(self.episode_pool is None or self.episode_pool >= 0, "episode_pool",
                "None (4096 on an accelerator, 0 on CPU) or an integer >= 0 (episodes)", self.episode_pool)
        require(self.agent_robot_force in ROBOT_FORCES, "agent_robot_force", f"one of {ROBOT_FORCES}",
                self.agent_robot_force)
        a, b_, _d0, lam = self.agent_robot_sphere
        require(all(finite(v) for v in self.agent_robot_sphere) and a >= 0 and b_ > 0 and 0 <= lam <= 1,
                "agent_robot_sphere", "(A >= 0 [m/s^2], B > 0 [m], d0 [m], 0 <= lambda <= 1)", self.agent_robot_sphere)
        if self.agents_see_robot_p is not None:
            q = self.agents_see_robot_p
            require(finite(q) and 0 <= q <= 1, "agents_see_robot_p", "None or a probability in [0, 1]", q)
            require(self.agents_see_robot, "agents_see_robot_p",
                    "None unless agents_see_robot is true (the robot's force: agent_robot_force)", q)
            require(self.agent_model == "sfm", "agents_see_robot_p", "None unless agent_model is 'sfm'", q)
        lo, hi = self.agent_speed_range
        require(finite(lo) and finite(hi) and 0 <= lo <= hi, "agent_speed_range", "(low, high) with 0 <= low <= high",
                self.agent_speed_range)
        if self.goal_mode not in GOAL_MODES:
            raise ValueError(f"goal_mode must be one of {GOAL_MODES}, got {self.goal_mode!r}")
        if self.agent_model not in AGENT_MODELS:
            raise ValueError(f"agent_model must be one of {AGENT_MODELS}, got {self.agent_model!r}")
        if self.num_agents < 0:
            raise ValueError(f"num_agents must be >= 0, got {self.num_agents}")
        require(self.crossing_model in ("cvm", "sfm"), "crossing_model", "'cvm' or 'sfm'", self.crossing_model)
        if self.agent_density_range is not None:
            lo, hi = self.agent_density_range
            require(finite(lo) and finite(hi) and 0 <= lo <= hi, "agent_density_range",
                    "(low, high) agents per 100 m² with 0 <= low <= high", self.agent_density_range)
            require(self.agent_model == "sfm", "agent_density_range", "agent_model 'sfm'", self.agent_model)
        if self.agent_model == "replay" and self.num_agents and not self.replay_file:
            raise ValueError("agent_model='replay' needs replay_file (4-column text: frame id x y)")
        lo, hi = self.v_max_scale_range
        require(finite(lo) and finite(hi) and 0 < lo <= hi <= 1, "v_max_scale_range",
                "(low, high) with 0 < low <= high <= 1 (fractions of v_max)", self.v_max_scale_range)
        require(self.procedural_maps >= 0, "procedural_maps", "an integer >= 0", self.procedural_maps)
        from trl_nav.maps.procedural import KINDS

        require(len(self.procedural_kinds) > 0 and all(k in KINDS for k in self.procedural_kinds),
                "procedural_kinds", f"a non-empty list of {KINDS}", self.procedural_kinds)
        lo, hi = self.goal_dist_range
        if not 0 < lo <= hi:
            raise ValueError(f"goal_dist_range must satisfy 0 < low <= high, got {self.goal_dist_range}")
        if self.cvm_agents is not None and (self.agent_model != "cvm" or len(self.cvm_agents) != self.num_agents):
            raise ValueError("cvm_agents needs agent_model='cvm' and one (x, y, vx, vy) per agent (num_agents)")
        if self.agent_model == "crossing":
            if self.fixed_start is None or self.num_agents != MAX_CROSSING_AGENTS:
                raise ValueError(f"agent_model='crossing' needs fixed_start/fixed_goal and num_agents = "
                                 f"{MAX_CROSSING_AGENTS} (got num_agents={self.num_agents})")
            if self.crossing_speed <= 0:
                raise ValueError(f"crossing_speed must be > 0 m/s, got {self.crossing_speed}")
            require(finite(self.crossing_nominal_speed) and self.crossing_nominal_speed > 0, "crossing_nominal_speed",
                    "a finite number > 0 [m/s]", self.crossing_nominal_speed)
            bad = [c for c in (self.crossing_cases or ()) if not 0 <= c < len(CROSSING_CASES)]
            if bad or self.crossing_cases == ():
                raise ValueError(f"crossing_cases must be a non-empty list of indices in [0, {len(CROSSING_CASES)}),"
                                 f" got {self.crossing_cases}")
        if (self.fixed_start is None) != (self.fixed_goal is None):
            raise ValueError("fixed_start and fixed_goal go together (a scripted episode needs both)")
