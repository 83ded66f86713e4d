"""Evaluation harness: statistics, determinism, resume, validation before running, replay."""

import json

import numpy as np
import pytest
import torch
import yaml
from conftest import write_tiny_eval_recipe

from trl_nav import make_env
from trl_nav.cli import main
from trl_nav.eval.harness import Harness, load_recipe
from trl_nav.eval.metrics import mcnemar_exact, paired_difference_interval, summarize, wilson_interval
from trl_nav.typed_config import ConfigError


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(90, 100)
    assert (round(lo, 1), round(hi, 1)) == (82.6, 94.5)
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(0, 10)[1] == pytest.approx(27.75, abs=0.01)
    assert wilson_interval(10, 10)[1] == pytest.approx(100.0)


def test_mcnemar_exact_on_hand_built_pairs():
    a = [False] * 10 + [True] * 5
    b = [True] * 10 + [True] * 5
    r = mcnemar_exact(a, b)
    assert r["b_only"] == 10 and r["a_only"] == 0 and r["p_value"] == pytest.approx(2 / 1024)
    assert mcnemar_exact(a, a)["p_value"] == 1.0
    # 6 vs 4 discordant pairs: no evidence.
    r = mcnemar_exact([True] * 4 + [False] * 6, [False] * 4 + [True] * 6)
    assert r["p_value"] == pytest.approx(0.7539, abs=1e-4)
    with pytest.raises(ValueError, match="same episodes"):
        mcnemar_exact([True], [True, False])


def test_paired_difference_interval_against_a_simulation():
    # Known difference and discordant rates: the interval is centred on the observed difference, and over many
    # simulated paired samples it covers the true difference about 95 % of the time.
    rng = np.random.default_rng(0)
    n, p_a_only, p_b_only = 400, 0.06, 0.02  # true difference: -4 points
    cover = 0
    for _ in range(2000):
        u = rng.random(n)
        a = [bool(x < p_a_only) or x >= p_a_only + p_b_only for x in u]
        b = [bool(p_a_only <= x < p_a_only + p_b_only) or x >= p_a_only + p_b_only for x in u]
        d, lo, hi = paired_difference_interval(a, b)
        assert lo <= d <= hi
        cover += lo <= -4.0 <= hi
    assert 0.93 <= cover / 2000 <= 0.97
    assert paired_difference_interval([True, False], [True, False]) == (0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="same episodes"):
        paired_difference_interval([True], [True, False])


def test_summarize_sums_to_100_and_splits_collisions():
    s = summarize([0, 1, 1, 2], [False, True, False, False], [10, 5, 6, 500], [3.0, 1.0, 1.0, 9.0],
                  [1.0, 0.2, float("inf"), 2.0], {"0.45": [0, 2, 0, 0]}, 0.2)
    assert s["SR"] + s["CR"] + s["TR"] == 100
    assert s["collisions_agent"] == 1 and s["collisions_wall"] == 1
    assert s["time_to_goal_s"] == pytest.approx(2.0) and s["intrusion_steps_0.45"] == 0.5


def test_driving_quality_on_hand_built_episodes():
    from trl_nav.eval.metrics import driving_quality

    # Success on a 2x detour, success on a shortest path, a collision, a goal the raster cannot reach.
    q = driving_quality([0, 0, 1, 0], [10, 20, 5, 5], [8.0, 5.0, 1.0, 3.0], [4.0, 5.0, 6.0, float("inf")],
                        [0.0, 1.0, 0.5, 0.0], [4.0, 2.0, 0.0, 0.0])
    assert q["SPL"] == pytest.approx((0.5 + 1.0 + 0.0 + 0.0) / 4)
    assert q["path_ratio"] == pytest.approx((2.0 + 1.0) / 2)
    assert q["dw_mean"] == pytest.approx(6.0 / 40) and q["dv_mean"] == pytest.approx(1.5 / 40)
    assert driving_quality([1], [3], [1.0], [2.0], [0.0], [0.0])["path_ratio"] is None


def test_smooth_straight_driving_scores_high_and_bang_bang_steering_low():
    from trl_nav.envs.episodes import run_first_episodes
    from trl_nav.envs.recording import GoalSeeker
    from trl_nav.eval.difficulty import shortest_path_m
    from trl_nav.eval.metrics import driving_quality

    class BangBang(GoalSeeker):  # the seeker's speed, but full-rate turns toward the goal's side
        def forward(self, td):
            td = super().forward(td)
            a = td["action"]
            td["action"] = torch.stack((a[..., 0], torch.where(td["goal"][..., -1] >= 0, 1.0, -1.0)), -1)
            return td

    out = {}
    for name, policy in (("smooth", GoalSeeker()), ("bang", BangBang())):
        env = make_env("empty", batch_size=16, seed=3, lidar_noise_std=0.0)
        r = run_first_episodes(env, policy)
        best = shortest_path_m(env.base_env.world, r.start.numpy(), r.goal.numpy())
        assert (best >= torch.linalg.vector_norm(r.goal - r.start, dim=-1).numpy() - 1e-6).all()
        out[name] = driving_quality(r.outcome.tolist(), r.steps.tolist(), r.path_length.tolist(), best.tolist(),
                                    r.dv_sum.tolist(), r.dw_sum.tolist())
    assert out["smooth"]["SPL"] > 0.8 and out["smooth"]["path_ratio"] < 1.25
    assert out["bang"]["dw_mean"] > 4 * out["smooth"]["dw_mean"]


@pytest.fixture(scope="module")
def tiny_recipe(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("eval")
    path, recipe = write_tiny_eval_recipe(tmp)
    return path, tmp, recipe


def test_a_recipe_that_drops_a_model_drops_its_stored_cells(tiny_recipe, tmp_path):
    """Removing a model from a recipe and running it again computes nothing and leaves no cell of that model in
    results.json (nor in table.md)."""
    path, tmp, recipe = tiny_recipe
    out = tmp_path / "out"
    Harness(load_recipe(path), out).run()
    assert any(k.endswith("/hyb/gt") for k in json.loads((out / "results.json").read_text())["cells"])
    fewer = tmp_path / "fewer.yaml"
    fewer.write_text(yaml.safe_dump({**recipe, "models": {"op": recipe["models"]["op"]}}))
    Harness(load_recipe(fewer), out).run()
    cells = json.loads((out / "results.json").read_text())["cells"]
    assert sorted(cells) == ["empty-6/op/gt", "train/op/gt"] and "hyb" not in (out / "table.md").read_text()


def test_tiny_recipe_end_to_end_is_deterministic_and_resumes(tiny_recipe):
    path, tmp, _ = tiny_recipe
    h1 = Harness(load_recipe(path), tmp / "out1")
    res = h1.run()
    assert len(res["cells"]) == 4
    for c in res["cells"].values():
        assert c["SR"] + c["CR"] + c["TR"] == pytest.approx(100)
    table1 = (tmp / "out1" / "table.md").read_text()
    assert "| empty-6 |" in table1 and "McNemar" in table1
    Harness(load_recipe(path), tmp / "out2").run()
    assert (tmp / "out2" / "table.md").read_text().split("wall s |")[0] == table1.split("wall s |")[0]
    r1 = json.loads((tmp / "out1" / "results.json").read_text())
    r2 = json.loads((tmp / "out2" / "results.json").read_text())
    assert all(r1["cells"][k]["outcomes"] == r2["cells"][k]["outcomes"] for k in r1["cells"])
    # Interrupted run: drop a cell; the next run computes only that one and keeps the others.
    del r1["cells"]["train/hyb/gt"]
    (tmp / "out1" / "results.json").write_text(json.dumps(r1))
    h3 = Harness(load_recipe(path), tmp / "out1")
    assert len(h3.results["cells"]) == 3
    h3.run()
    assert json.loads((tmp / "out1" / "results.json").read_text())["cells"]["train/hyb/gt"]["outcomes"] == \
        r2["cells"]["train/hyb/gt"]["outcomes"]
    # Other weights under the same recipe: every stored cell is stale and recomputed, none is reused.
    other = tmp / "policy2.pt"
    ck = torch.load(tmp / "policy.pt", weights_only=True)
    ck["actor"] = {k: v + 0.05 for k, v in ck["actor"].items()}
    torch.save(ck, other)
    rec = yaml.safe_load(path.read_text())
    for m in rec["models"].values():
        m.pop("checkpoint")  # the models fall back on the harness default (--checkpoint of the CLI)
    path2 = tmp / "tiny2.yaml"
    path2.write_text(yaml.safe_dump(rec))
    Harness(load_recipe(path2), tmp / "out4", checkpoint=tmp / "policy.pt").run()
    h5 = Harness(load_recipe(path2), tmp / "out4", checkpoint=other)
    h5.run()
    r5 = json.loads((tmp / "out4" / "results.json").read_text())
    assert {c["policy"]["file"] for c in r5["cells"].values()} == {"policy2.pt"}
    assert (tmp / "out4" / "table.md").read_text().count("policy2.pt") >= 1
    gif, outcome = h3.replay("empty-6", "op", 2, tmp / "ep.gif")
    assert gif.exists() and outcome in ("success", "collision", "timeout")
    assert outcome == ("success", "collision", "timeout")[r2["cells"]["empty-6/op/gt"]["outcomes"][2]]


@pytest.mark.parametrize("patch, match", [
    ({"scenarios": {"x": {"scenario": "building9"}}}, "scenarios.x: unknown scenario"),
    ({"models": {"m": {"strategy": "teleport"}}}, "models.m: unknown strategy"),
    ({"models": {"m": {"strategy": ["at", "sfm_delta"]}}}, "models.m: invalid order"),
    ({"trackers": ["radar"]}, "unknown tracker"),
    ({"scenarios": {"x": {"scenario": "train", "overrides": {"num_agent": 3}}}}, "unknown override"),
    ({"x_label": "speed"}, r"x_label is set .* no x value"),
    ({"trackers": ["lidar"], "models": {"m": {"strategy": "hybrid", "params": {"lidar_tracker": {"gate": 1.0}}}}},
     r"models.m: .*'gate'"),
    ({"trackers": ["lidar"], "models": {"m": {"strategy": "hybrid", "params": {"lidar_tracker": {"capacity": 3}}}}},
     r"models.m: params.lidar_tracker \['capacity'\]: the tracker's layout comes from the env"),
    ({"models": {"m": {"strategy": "hybrid", "params": {"at": {"min_points": 3}}}}},
     r"models.m: parameters given for transform\(s\) \['at'\] that are not in the strategy"),
    ({"trackers": ["lidar"], "models": {"m": {"strategy": "hybrid",
                                               "params": {"lidar_tracker": {"scan_noise_weight": -1}}}}},
     r"models.m: scan_noise_weight must be"),
    ({"x_label": "speed", "scenarios": {"a": {"scenario": "empty", "x": 1.0}, "b": {"scenario": "train", "x": 1.0}}},
     r"scenarios 'a' and 'b' share x = 1.0"),
    ({"scenarios": {"x": {"scenario": "empty_crossing", "overrides": {"crossing_cases": [99]}}}}, "crossing_cases"),
])
def test_bad_recipes_fail_before_running(tiny_recipe, tmp_path, patch, match):
    _, _, base = tiny_recipe
    recipe = {**base, **patch}
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(recipe))
    with pytest.raises(ConfigError, match=match):
        load_recipe(p)


def test_sweep_recipe_writes_sr_against_x_plot(tiny_recipe, tmp_path):
    _, _, base = tiny_recipe
    recipe = {**base, "name": "sweep", "episodes": 12, "x_label": "agent speed [m/s]",
              "scenarios": {f"v{v}": {"scenario": "empty_crossing", "overrides": {"crossing_speed": v}, "x": v}
                            for v in (1.0, 5.0)},
              "models": {"op": base["models"]["op"]}}
    p = tmp_path / "sweep.yaml"
    p.write_text(yaml.safe_dump(recipe))
    res = Harness(load_recipe(p), tmp_path / "out").run()
    assert set(res["cells"]) == {"v1.0/op/gt", "v5.0/op/gt"}
    png = (tmp_path / "out" / "sweep.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000


@pytest.mark.parametrize("name", ["eval_table1", "eval_table2", "eval_table3", "eval_noise", "eval_strategies",
                                  "eval_quality", "eval_speed"])
def test_shipped_eval_recipes_validate(name):
    from pathlib import Path

    load_recipe(Path(__file__).resolve().parents[1] / "recipes" / f"{name}.yaml")


def test_claim_verdicts_on_hand_built_cells():
    from trl_nav.eval.reproduction import claim_rows, judge

    def cell(succ, n=40):
        out = [0] * succ + [1] * (n - succ)
        return {"outcomes": out, "SR": 100 * succ / n}

    assert judge(cell(30), cell(10))[0] == "holds"  # 20 discordant pairs, all one way
    assert judge(cell(12), cell(10))[0] == "not significant"
    assert judge(cell(10), cell(10))[0] == "fails"
    assert judge(cell(10), cell(10), strict=False)[0] == "holds"
    assert judge(cell(9), cell(10), strict=False)[0] == "holds within noise"
    assert judge(cell(5), cell(30), strict=False)[0] == "fails"
    cells = {"E. Map ED-35/APP/gt": cell(30), "E. Map ED-35/Hybrid/gt": cell(10), "E. Map ED-35/ARP/gt": cell(31)}
    rows = claim_rows("table3", cells, "gt")
    assert [(r["claim"], r["verdict"]) for r in rows] == [("APP > Hybrid", "holds"), ("APP > ARP", "fails"),
                                                          ("ARP ≥ Hybrid", "holds")]


def test_reproduction_report_from_results(tmp_path):
    """scripts/reproduction_report.py turns harness outputs into the paper-beside-ours document."""
    import subprocess
    import sys
    from pathlib import Path

    def cell(s, m, t, succ, n=20, wall=6.0):
        out = [0] * succ + [1] * (n - succ)
        return {"scenario": s, "model": m, "tracker": t, "episodes": n, "SR": 100 * succ / n,
                "CR": 100 * (n - succ) / n, "TR": 0.0, "SR_ci95": [0.0, 100.0], "outcomes": out, "wall_s": wall,
                "policy": {"file": "op_ddpg.pt", "sha256": "abc123", "frames": 7}}

    t3 = {"recipe": {"episodes": 20, "seed": 1, "trackers": ["gt"], "models": {"Hybrid": {}, "ARP": {}, "APP": {}},
                     "scenarios": {"E. Map ED-35": {"x": None}}},
          "cells": {f"E. Map ED-35/{m}/gt": cell("E. Map ED-35", m, "gt", k)
                    for m, k in (("Hybrid", 5), ("ARP", 6), ("APP", 18))}}
    sw = {"recipe": {"episodes": 20, "seed": 1, "trackers": ["gt"], "x_label": "agent speed [m/s]",
                     "models": {"APP": {}}, "scenarios": {"v1": {"x": 1.0}, "v6": {"x": 6.0}}},
          "cells": {"v1/APP/gt": cell("v1", "APP", "gt", 15), "v6/APP/gt": cell("v6", "APP", "gt", 3)}}
    def paired(s, m, t, succ_eps, n=20):  # a cell that succeeds on exactly the episodes ``succ_eps``
        c = cell(s, m, t, 0, n)
        c["outcomes"] = [0 if i in succ_eps else 1 for i in range(n)]
        c["SR"] = 100 * len(succ_eps) / n
        return c

    # Table 1's claims per row and pooled: the hybrid succeeds on 2 more episodes than OP-DDPG in each row.
    t1p = {"recipe": {"episodes": 20, "seed": 1, "trackers": ["gt"], "models": {"OP-DDPG": {}, "Hybrid": {}},
                      "scenarios": {"B1": {"x": None}, "B2": {"x": None}}},
           "cells": {**{f"{r}/OP-DDPG/gt": paired(r, "OP-DDPG", "gt", set(range(10))) for r in ("B1", "B2")},
                     **{f"{r}/Hybrid/gt": paired(r, "Hybrid", "gt", set(range(12))) for r in ("B1", "B2")}}}
    # The noise bar: 18 of 20 at the low end, 14 at the high end (the same episodes and 4 lost): a drop of 20.
    npc = {"recipe": {"episodes": 20, "seed": 1, "trackers": ["gt"], "models": {"APP": {}},
                      "scenarios": {"sigma 0.1": {"x": None}, "sigma 0.8": {"x": None}}},
           "cells": {"sigma 0.1/APP/gt": paired("sigma 0.1", "APP", "gt", set(range(18))),
                     "sigma 0.8/APP/gt": paired("sigma 0.8", "APP", "gt", set(range(14)))}}
    # Among real people: SR-CR-TR · SPL · path ratio · closest approach, per row and tracker.
    rc_cell = {**cell("zara01", "APP", "gt", 17), "SPL": 0.81, "path_ratio": 1.12, "min_agent_dist_m": 0.93}
    rc = {"recipe": {"episodes": 20, "seed": 1, "trackers": ["gt"], "models": {"APP": {}, "Hybrid": {}},
                     "scenarios": {"zara01": {"x": None}}},
          "cells": {"zara01/APP/gt": rc_cell}}
    for name, res in (("table3", t3), ("speed_sweep", sw), ("table1_precision", t1p), ("noise_precision", npc),
                      ("real_crowds", rc)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "results.json").write_text(json.dumps(res))
    out = tmp_path / "R.md"
    script = Path(__file__).resolve().parents[1] / "scripts" / "reproduction_report.py"
    subprocess.run([sys.executable, str(script), "--root", str(tmp_path), "--out", str(out), "--discussion",
                    str(tmp_path / "none.md")], check=True, capture_output=True)
    text = out.read_text()
    assert "| E. Map ED-35 | 25-75-0 / 95-5-0 | 30-70-0 / 95-5-0 | 90-10-0 / 98-2-0 |" in text
    assert "| APP > Hybrid | E. Map ED-35 | gt | 90 vs 25 | +65 |" in text and "| holds |" in text
    assert "| APP (gt) | 75 | 15 | -60 |" in text
    assert "Table 2 (E2)" in text and "Not run yet" in text
    # Per row 2 discordant pairs of 20 (p = 0.5), pooled 4 of 40 (p = 0.125); d = +10 points, Wald ± 13.1 per row.
    assert "| Hybrid > OP-DDPG | B1 | 60.0 vs 50.0 | +10.0 (-3.1, +23.1) | 0.5 | not significant |" in text
    assert "| Hybrid > OP-DDPG | **pooled** | 60.0 vs 50.0 | +10.0 (+0.7, +19.3) | 0.125 | not significant |" in text
    assert "| APP (gt) | 90.0 | 70.0 | -20.0 (-37.5, -2.5) | 0.125 | missed |" in text
    assert "| zara01, gt | 85-15-0 · 0.81 · 1.12 · 0.93 | — |" in text
    assert "`op_ddpg.pt` (sha256 abc123, 7 frames)" in text and "| table3 | 3 | 60 | 0.3 |" in text
    # Weights that are not the shipped checkpoints/op_ddpg.pt (nor any file there) are flagged as such.
    assert "**Not the shipped policy:** weights sha256 abc123 (no file in `checkpoints/`)" in text


def test_difficulty_line_of_sight_and_detour_on_a_wall_with_a_gap():
    import numpy as np
    from shapely.geometry import box

    from trl_nav.eval.difficulty import difficulty_groups, episode_difficulty
    from trl_nav.maps.polygon import world_map_from_polygons

    # 10 x 10 m room, a wall x in [4.9, 5.1] from y = 0 to 8: the only way across is the gap y in [8, 10].
    world = world_map_from_polygons("gap", (0.0, 0.0, 10.0, 10.0), [box(4.9, 0.0, 5.1, 8.0)])
    start = np.array([[2.0, 2.0], [2.0, 2.0], [2.0, 9.0], [2.0, 2.0]])
    goal = np.array([[2.0, 7.0], [8.0, 2.0], [8.0, 9.0], [4.7, 2.0]])
    d = episode_difficulty(world, start, goal, radius_m=0.3)
    assert d.los.tolist() == [True, False, True, False]  # the last one ends 0.2 m from the wall
    np.testing.assert_allclose(d.euclid_m, [5.0, 6.0, 6.0, 2.7])
    # Straight pairs: the raster path is within a cell diagonal of straight.
    assert abs(d.detour[0] - 1.0) < 0.03 and abs(d.detour[2] - 1.0) < 0.03
    # Across the wall: around its inflated end (4.6..5.4, 8.3) and back down, >= 2 * 6.82 + 0.8 m; the
    # 8-connected raster metric is at most 8 % longer than the true shortest path.
    geo_lb = 2 * np.hypot(2.6, 6.3) + 0.8
    assert geo_lb - 0.1 < d.geodesic_m[1] < 1.09 * geo_lb
    assert np.isinf(d.geodesic_m[3])  # goal cell inside the inflated wall: no path on the raster
    g = difficulty_groups(d)
    assert g["line of sight"].sum() == 2 and g["detour >= 1.5"].tolist() == [False, True, False, True]


def test_sweep_plot_accepts_a_rounded_wilson_bound_at_100_percent(tmp_path):
    from trl_nav.eval.plots import plot_sweep

    # The speed sweep's APP cell at 1 m/s: SR 100 with an upper bound a hair below it (float rounding).
    cells = {"v1/APP/gt": {"scenario": "v1", "model": "APP", "tracker": "gt", "SR": 100.0,
                           "SR_ci95": [96.89808331071251, 99.99999999999999]},
             "v2/APP/gt": {"scenario": "v2", "model": "APP", "tracker": "gt", "SR": 50.0, "SR_ci95": [40.0, 60.0]}}
    plot_sweep(cells, {"v1": 1.0, "v2": 2.0}, ["APP"], ["gt"], "speed", tmp_path / "s.png", title="t")
    assert (tmp_path / "s.png").stat().st_size > 0


def _drive_straight(speed: float):
    """A policy commanding (speed, 0) to one robot."""
    def drive(td):
        td["action"] = torch.tensor([[speed, 0.0]])
        return td
    return drive


def test_collision_forensics_tell_who_closed_in_and_whether_the_lidar_saw_it():
    from trl_nav.envs.config import NavEnvConfig
    from trl_nav.envs.episodes import run_first_episodes
    from trl_nav.envs.nav_env import NavEnv
    from trl_nav.eval.metrics import collision_forensics

    def episode(agent, speed):
        cfg = NavEnvConfig(map="empty", num_agents=1, agent_model="cvm", cvm_agents=(agent,),
                           fixed_start=(10.0, 10.0, 0.0), fixed_goal=(16.0, 10.0))
        r = run_first_episodes(NavEnv(cfg, batch_size=1, seed=0), _drive_straight(speed))
        assert r.outcome.tolist() == [1] and r.collision_agent.tolist() == [True]
        return collision_forensics({k: v.tolist() for k, v in r.contact.items()}), r.contact

    # A person walking into a standing robot from behind: the 220° lidar never saw them.
    behind, c = episode((7.0, 10.0, 1.0, 0.0), 0.0)
    assert behind["robot_closed_in_share"] == 0.0 and behind["unseen_last_1s_share"] == 1.0
    assert abs(float(c["bearing"][0])) > 2.5 and float(c["agent_closing"][0]) == pytest.approx(1.0, abs=1e-4)
    # The robot driving into a person standing ahead: it closed in, and saw them.
    ahead, c = episode((12.0, 10.0, 0.0, 0.0), 0.8)
    assert ahead["robot_closed_in_share"] == 1.0 and ahead["unseen_last_1s_share"] == 0.0
    assert abs(float(c["bearing"][0])) < 0.1 and ahead["abs_bearing_mean_deg"] < 6


def test_a_free_worker_keeps_to_its_scenario_and_leaves_the_others_theirs():
    """Parallel workers take cells of the map they ran last (its distance fields and shortest paths stay in their
    memory); a new worker or one whose map is done takes a scenario nobody is on; failing that, the longest."""
    from trl_nav.eval.harness import next_cell

    pending = [("B1", "m1", "gt"), ("B3", "m1", "gt"), ("B1", "m2", "gt"), ("B2", "m1", "gt"), ("B3", "m2", "gt")]
    assert next_cell(pending, None, set()) == ("B1", "m1", "gt")
    assert next_cell(pending, None, {"B1"}) == ("B3", "m1", "gt")
    assert next_cell(pending, "B3", {"B1"}) == ("B3", "m1", "gt")
    assert next_cell(pending, "B2", {"B1"}) == ("B2", "m1", "gt")
    assert next_cell(pending, "B9", {"B1", "B3", "B2"}) == ("B1", "m1", "gt")
    assert next_cell(pending[1:2], "B1", {"B3"}) == ("B3", "m1", "gt")


def test_parallel_cell_workers_give_the_serial_results(tiny_recipe):
    """`trl-nav eval RECIPE --workers 2`: cells in spawned processes, stored by the parent; equal to serial."""
    path, tmp, _ = tiny_recipe
    serial = Harness(load_recipe(path), tmp / "serial").run()
    parallel = Harness(load_recipe(path), tmp / "parallel").run(workers=2)
    assert set(serial["cells"]) == set(parallel["cells"]) and len(serial["cells"]) == 4
    for k, c in serial["cells"].items():
        p = parallel["cells"][k]
        assert {f: v for f, v in c.items() if f != "wall_s"} == {f: v for f, v in p.items() if f != "wall_s"}, k
    stored = json.loads((tmp / "parallel" / "results.json").read_text())
    assert set(stored["cells"]) == set(serial["cells"])



def test_verify_recomputes_stored_cells_and_finds_a_stale_one(tiny_recipe, tmp_path):
    import shutil
    path, tmp, _ = tiny_recipe
    out = tmp_path / "out"
    Harness(load_recipe(path), out).run()
    assert all(c["identical"] for c in Harness(load_recipe(path), out).verify(4))
    # A cell stored by other code: one episode's outcome differs.
    data = json.loads((out / "results.json").read_text())
    key = sorted(data["cells"])[0]
    data["cells"][key]["outcomes"][0] = (data["cells"][key]["outcomes"][0] + 1) % 3
    (out / "results.json").write_text(json.dumps(data))
    checks = {c["cell"]: c["identical"] for c in Harness(load_recipe(path), out).verify(4)}
    assert checks.pop(key) is False and all(checks.values())
    # Verifying writes nothing; the CLI exits non-zero on a stale cell.
    assert json.loads((out / "results.json").read_text()) == data
    with pytest.raises(SystemExit, match="1 of 4 checked cells"):
        main(["eval", str(path), "--out", str(out), "--verify", "4"])
    shutil.rmtree(out)


def test_parallel_workers_take_the_longest_cells_first(tiny_recipe, tmp_path):
    path, _, recipe = tiny_recipe
    recipe = {**recipe, "models": {**recipe["models"], "dwa": {"strategy": "dwa"}}}
    (tmp_path / "r.yaml").write_text(yaml.safe_dump(recipe))
    h = Harness(load_recipe(tmp_path / "r.yaml"), tmp_path / "out")
    todo = [(s, m, "gt") for s in ("empty-6", "train") for m in ("op", "hyb", "dwa")]
    # Nothing stored: the planner first, the rest in the recipe's order.
    assert h._longest_first(todo)[:2] == [("empty-6", "dwa", "gt"), ("train", "dwa", "gt")]
    assert h._longest_first(todo)[2:] == [c for c in todo if c[1] != "dwa"]
    # Stored wall times (cells to recompute) rank by their own time; a model's other cells by its mean.
    h.results["cells"] = {"train/hyb/gt": {"model": "hyb", "wall_s": 500.0},
                          "empty-6/op/gt": {"model": "op", "wall_s": 3.0},
                          "train/dwa/gt": {"model": "dwa", "wall_s": 50.0}}
    order = h._longest_first(todo)  # train/hyb 500 s, empty-6/hyb its model's 500, the dwa cells 50, op 3
    assert order == [("empty-6", "hyb", "gt"), ("train", "hyb", "gt"), ("empty-6", "dwa", "gt"), ("train", "dwa", "gt"),
                     ("empty-6", "op", "gt"), ("train", "op", "gt")]


def test_killing_a_parallel_eval_leaves_no_worker_behind(tiny_recipe):
    """SIGKILL of a `trl-nav eval --workers 2` driver: its cell workers notice and exit (no orphans)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    path, tmp, _ = tiny_recipe
    driver = subprocess.Popen([sys.executable, "-m", "trl_nav.cli", "eval", str(path), "--out", str(tmp / "killed"),
                               "--workers", "2"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def children(pid):
        out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout.split()
        return [int(p) for p in out]

    workers: list[int] = []
    deadline = time.time() + 120
    while time.time() < deadline and len(workers) < 2:
        workers = [c for c in children(driver.pid)
                   if "spawn_main" in open(f"/proc/{c}/cmdline").read().replace("\0", " ")]
        time.sleep(0.2)
    assert len(workers) >= 2, "the driver started no cell workers"
    driver.send_signal(signal.SIGKILL)
    driver.wait()
    deadline = time.time() + 60
    alive = workers
    while alive and time.time() < deadline:
        alive = [w for w in workers if os.path.exists(f"/proc/{w}") and
                 open(f"/proc/{w}/stat").read().split()[2] != "Z"]
        time.sleep(0.5)
    assert not alive, f"workers {alive} outlived their driver"


def test_a_new_arp_version_recomputes_only_arp_cells(tmp_path, monkeypatch):
    """ARP's roll-out version is part of its cells' model id: a changed roll-out recomputes ARP's stored cells and
    keeps the others (the weights did not change)."""
    import yaml

    import trl_nav.transforms.robot_pedestrian_propagation as arp_mod
    from trl_nav.eval.harness import Harness, load_recipe

    path, recipe = write_tiny_eval_recipe(tmp_path)
    recipe["scenarios"] = {"empty-6": recipe["scenarios"]["empty-6"]}
    recipe["models"]["arp"] = {"strategy": "arp", "checkpoint": recipe["models"]["op"]["checkpoint"]}
    path.write_text(yaml.safe_dump(recipe))
    first = Harness(load_recipe(path), tmp_path / "out").run()["cells"]
    assert first["empty-6/arp/gt"]["policy"]["strategy_version"] == arp_mod.ARP_VERSION
    assert "strategy_version" not in first["empty-6/op/gt"]["policy"]
    monkeypatch.setattr(arp_mod, "ARP_VERSION", "arp-test")
    again = Harness(load_recipe(path), tmp_path / "out").run()["cells"]
    assert again["empty-6/arp/gt"]["policy"]["strategy_version"] == "arp-test"
    assert again["empty-6/op/gt"]["wall_s"] == first["empty-6/op/gt"]["wall_s"]  # kept, not recomputed
    assert again["empty-6/hyb/gt"]["wall_s"] == first["empty-6/hyb/gt"]["wall_s"]
    # The compiled roll-out's cells are its own (other rounding): its version says so.
    from trl_nav.eval.harness import ModelSpec

    spec = ModelSpec(strategy="arp", checkpoint=recipe["models"]["op"]["checkpoint"],
                     params={"arp": {"compile": "rollout"}})
    assert Harness(load_recipe(path), tmp_path / "out")._model_id(spec)["strategy_version"] == \
        f"arp-test+{arp_mod.ROLLOUT_VERSION}"


def test_a_new_lidar_tracker_version_recomputes_only_the_lidar_cells(tmp_path, monkeypatch):
    """A lidar-tracker cell stores the tracker's version: a changed tracker (new defaults) recomputes those cells
    and keeps the ground-truth ones; a lidar cell stored before trackers had versions is version 1."""
    import json

    import yaml

    import trl_nav.sim.people_tracking as tracking
    from trl_nav.eval.harness import Harness, load_recipe

    path, recipe = write_tiny_eval_recipe(tmp_path)
    recipe["scenarios"] = {"empty-6": recipe["scenarios"]["empty-6"]}
    recipe["trackers"] = ["gt", "lidar"]
    path.write_text(yaml.safe_dump(recipe))
    first = Harness(load_recipe(path), tmp_path / "out").run()["cells"]
    assert first["empty-6/hyb/lidar"]["tracker_version"] == tracking.TRACKER_VERSION
    assert "tracker_version" not in first["empty-6/hyb/gt"]
    monkeypatch.setattr(tracking, "TRACKER_VERSION", -1)
    again = Harness(load_recipe(path), tmp_path / "out").run()["cells"]
    assert again["empty-6/hyb/lidar"]["tracker_version"] == -1
    assert again["empty-6/hyb/gt"]["wall_s"] == first["empty-6/hyb/gt"]["wall_s"]  # kept, not recomputed
    store = tmp_path / "out" / "results.json"
    data = json.loads(store.read_text())
    for cell in data["cells"].values():
        cell.pop("tracker_version", None)  # as stored by an older harness
        cell["wall_s"] = -1.0
    store.write_text(json.dumps(data))
    old = Harness(load_recipe(path), tmp_path / "out").run()["cells"]  # version 1 is not -1: recomputed
    assert old["empty-6/op/lidar"]["wall_s"] >= 0 and old["empty-6/op/gt"]["wall_s"] == -1.0
    monkeypatch.setattr(tracking, "TRACKER_VERSION", 1)
    for cell in data["cells"].values():
        cell.pop("tracker_version", None)
    store.write_text(json.dumps(data))
    kept = Harness(load_recipe(path), tmp_path / "out").run()["cells"]  # version 1: kept
    assert kept["empty-6/op/lidar"]["wall_s"] == -1.0


def test_a_new_crowd_version_recomputes_only_the_cells_with_that_crowd(tmp_path, monkeypatch):
    """A cell stores the version of its crowd (``world``): a changed crowd recomputes the cells of scenarios with
    that crowd and keeps the static ones; cells stored before crowds had versions count as another version."""
    import json

    from trl_nav.envs.crowds import SocialForceCrowd
    from trl_nav.eval.harness import Harness, load_recipe

    path, _ = write_tiny_eval_recipe(tmp_path)
    first = Harness(load_recipe(path), tmp_path / "out").run()["cells"]
    robot = "+robot-spherical(2.66,0.79,0.4,0.59)"  # the default law of pedestrians that see the robot
    assert first["empty-6/op/gt"]["world"] == {"crowd_version": SocialForceCrowd.VERSION + robot}
    assert first["train/op/gt"]["world"] == {}
    monkeypatch.setattr(SocialForceCrowd, "VERSION", "sfm-test")
    again = Harness(load_recipe(path), tmp_path / "out").run()["cells"]
    assert again["empty-6/op/gt"]["world"] == {"crowd_version": "sfm-test" + robot}
    assert again["train/op/gt"]["wall_s"] == first["train/op/gt"]["wall_s"]  # kept, not recomputed
    store = tmp_path / "out" / "results.json"
    data = json.loads(store.read_text())
    for cell in data["cells"].values():
        cell.pop("world")  # as stored by an older harness
        cell["wall_s"] = -1.0
    store.write_text(json.dumps(data))
    old = Harness(load_recipe(path), tmp_path / "out").run()["cells"]
    assert old["empty-6/hyb/gt"]["wall_s"] >= 0 and old["train/hyb/gt"]["wall_s"] == -1.0


def test_shortest_paths_are_measured_once_per_pair_and_equal_a_fresh_dijkstra(monkeypatch):
    """The harness measures SPL's shortest paths of the same episodes for every model: the second cell's call
    runs no Dijkstra and returns the same lengths as a fresh world (straight pairs need none)."""
    import dataclasses

    import numpy as np

    import trl_nav.eval.difficulty as diff
    from trl_nav.maps import load_map
    from trl_nav.sim.geodesic import grid_graph

    world = load_map("building2")
    fresh = dataclasses.replace(world, _cache={})
    env = make_env("building2_pd", batch_size=12, seed=7)
    td = env.reset()
    start = td["truth", "robot_pose"][:, :2].numpy().astype(np.float64)
    goal = td["truth", "goal_pos"].numpy().astype(np.float64)
    calls = []
    real = diff.dijkstra
    monkeypatch.setattr(diff, "dijkstra", lambda *a, **k: calls.append(int(k["indices"])) or real(*a, **k))
    first = diff.shortest_path_m(fresh, start, goal)
    los = diff.line_of_sight(fresh, start, goal, 0.3)
    graph, node = grid_graph(fresh, 0.3)
    i, j = diff._cells(fresh, start[~los])
    assert set(calls) == set(node[i, j].tolist()) and 0 < len(set(calls)) < 12  # only the pairs behind walls
    n = len(calls)
    again = diff.shortest_path_m(fresh, start, goal)
    assert len(calls) == n and np.array_equal(first, again)
    # Bounded searches give exactly an unbounded Dijkstra's lengths.
    gi, gj = diff._cells(fresh, goal[~los])
    full = real(graph, directed=False, indices=node[i, j])[np.arange(int((~los).sum())), node[gi, gj]]
    expected = np.linalg.norm(goal - start, axis=-1)
    expected[~los] = full
    assert np.array_equal(first, expected)


def _post_room(tmp_path):
    """A 10 x 10 m room (ROS map_server files, 0.05 m) with a 10 cm post at (5, 5)."""
    img = np.full((200, 200), 254, dtype=np.uint8)
    img[:4], img[-4:], img[:, :4], img[:, -4:] = 0, 0, 0, 0
    img[200 - 102:200 - 100, 100:102] = 0  # rows run from the top (y = 10 m) down
    (tmp_path / "room.pgm").write_bytes(b"P5\n200 200\n255\n" + img.tobytes())
    (tmp_path / "room.yaml").write_text("image: room.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n"
                                        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return str(tmp_path / "room.yaml")


def test_wall_forensics_tell_a_post_from_a_wall_and_whether_the_scan_showed_it(tmp_path):
    from trl_nav.envs.config import NavEnvConfig
    from trl_nav.envs.episodes import run_first_episodes
    from trl_nav.envs.nav_env import NavEnv
    from trl_nav.eval.metrics import POST_AREA_M2, collision_forensics

    room = _post_room(tmp_path)

    def episode(start, speed):
        cfg = NavEnvConfig(map=room, fixed_start=start, fixed_goal=(2.0, 2.0))
        r = run_first_episodes(NavEnv(cfg, batch_size=1, seed=0), _drive_straight(speed))
        assert r.outcome.tolist() == [1] and r.collision_agent.tolist() == [False]
        return collision_forensics({k: v.tolist() for k, v in r.contact.items()}), r.contact

    post, c = episode((3.0, 5.05, 0.0), 0.8)  # straight at the post
    assert post["wall_collisions"] == 1 and post["wall_post_share"] == 1.0 and post["wall_in_scan_share"] == 1.0
    assert float(c["wall_area_m2"][0]) <= POST_AREA_M2 and abs(float(c["wall_bearing"][0])) < 0.1
    assert post["wall_speed_mean"] == pytest.approx(0.8, abs=0.05) and post["agent_collisions"] == 0
    wall, c = episode((8.0, 8.0, 0.0), 0.8)  # straight at the east wall
    assert wall["wall_post_share"] == 0.0 and wall["wall_in_scan_share"] == 1.0 and float(c["wall_area_m2"][0]) > 1.0
    back, _ = episode((1.2, 8.0, 0.0), -0.2)  # reversing into the west wall: behind the 220° scan
    assert back["wall_behind_share"] == 1.0 and back["wall_in_scan_share"] == 0.0
