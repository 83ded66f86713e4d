"""Scale-out on Ray: evaluation cells and training sweeps as Ray tasks on a local 2-CPU cluster started
here (ray is a dev dependency: a missing ray is a failure, not a skip)."""

import json

import pytest
import ray
import torch
from conftest import write_tiny_eval_recipe

from trl_nav.eval.harness import Harness, load_recipe


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    marker = tmp_path_factory.mktemp("ray") / "killed_once"
    # The workers inherit the environment at start: the first cell task finding no marker kills its worker.
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("TRL_NAV_FAULT_ONCE", str(marker))
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield marker
    ray.shutdown()


def test_eval_cells_survive_a_killed_worker_and_equal_the_serial_run(cluster, tmp_path):
    path, _ = write_tiny_eval_recipe(tmp_path)
    serial = Harness(load_recipe(path), tmp_path / "serial").run()
    res = Harness(load_recipe(path), tmp_path / "ray").run(ray=True)  # the cluster of the fixture
    assert cluster.exists()  # a worker was killed during its cell, and Ray ran the cell again
    assert set(res["cells"]) == set(serial["cells"]) and len(res["cells"]) == 4
    for k, c in serial["cells"].items():
        assert {f: v for f, v in c.items() if f != "wall_s"} == \
            {f: v for f, v in res["cells"][k].items() if f != "wall_s"}, k
    stored = json.loads((tmp_path / "ray" / "results.json").read_text())
    assert set(stored["cells"]) == set(serial["cells"])


def test_sweep_runs_as_ray_tasks(cluster, tmp_path):
    from test_train import _tiny_sweep

    from trl_nav.train.sweep import run_sweep

    sweep = _tiny_sweep(tmp_path, {"reward.col": [-40.0, -80.0]})
    res = run_sweep(sweep, ray=True)
    assert [r["frames"] for r in res["runs"].values()] == [512, 512]
    for name in res["runs"]:
        assert (tmp_path / "sweep" / name / "checkpoint.pt").exists()
    assert "| -80.0 | 0 | 512 |" in (tmp_path / "sweep" / "table.md").read_text()


def test_training_collects_on_ray_workers(cluster, tmp_path):
    """``collector.backend: ray``: two RayCollector workers; the run's frame count, updates and checkpoint
    are those of the recipe; the curriculum reached the workers' envs; sync runs are reproducible."""
    from test_train import train_on_workers

    train_on_workers(tmp_path, {"backend": "ray", "workers": 2}, twice=True)


def test_ray_workers_get_the_weights_noise_scale_and_curriculum(cluster, tmp_path):
    from test_train import _tiny

    from trl_nav.train.collection import flatten_workers, make_collector, set_goal_distance_range
    from trl_nav.train.ddpg import Trainer

    cfg = _tiny(tmp_path, collector={"backend": "ray", "workers": 2, "init_random_frames": 0})
    tr = Trainer(cfg)
    col = make_collector(cfg, tr.env, tr.explore, 512, 0)
    try:
        set_goal_distance_range(col, tr.env, 2.0, 2.5)
        assert col.get_distant_attr("env.base_env.goals.dist_range") == [(2.0, 2.5), (2.0, 2.5)]
        with torch.no_grad():
            for p in tr.actor.parameters():
                p.add_(0.5)
        tr.noise.step(10_000)
        it = iter(col)
        batch = flatten_workers(next(it))  # the weights are pushed before the batch is collected
        assert batch.batch_size == (2 * 4, 32)  # 2 workers x 4 robots, 256 / 2 / 4 = 32 steps
        first = next(iter(tr.actor.parameters()))
        remote = col.get_distant_attr("policy.module.0.module.body.0.weight")
        assert all(torch.equal(r, first) for r in remote)
        eps = col.get_distant_attr("policy.module.1.eps")
        assert all(torch.equal(e, tr.noise.eps) for e in eps) and float(tr.noise.eps) < 1.0
    finally:
        col.shutdown()
