"""Recorded episodes are ROS 2 MCAP bags that an independent decoder (rosbags) reads."""

import json

import pytest
import torch

from trl_nav import make_env
from trl_nav.io.mcap import iter_messages
from trl_nav.io.recorder import record_episodes
from trl_nav.models import make_actor
from trl_nav.transforms.strategy import with_strategy


def test_recorded_bag_decodes_with_rosbags(tmp_path):
    rosbags = pytest.importorskip("rosbags.typesys")
    from mcap.reader import make_reader

    torch.manual_seed(0)
    actor = make_actor()
    env = with_strategy(make_env("empty_ed_35", batch_size=1, seed=1, num_agents=6), "app", policy=actor)
    path = record_episodes(env, actor, tmp_path / "ep.mcap", "empty_ed_35", 1)
    store = rosbags.get_typestore(rosbags.Stores.ROS2_HUMBLE)
    counts, meta, scans, vels = {}, None, [], {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            msg = store.deserialize_cdr(message.data, schema.name)
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/trl_nav/episode":
                meta = json.loads(msg.data)
            if channel.topic == "/scan":
                scans.append(msg.ranges)
            if channel.topic == "/odom":
                assert (msg.header.frame_id, msg.child_frame_id) == ("odom", "base_link")  # REP-105
            if channel.topic == "/tf":
                chain = [(tf.header.frame_id, tf.child_frame_id) for tf in msg.transforms]
                assert chain == [("map", "odom"), ("odom", "base_link")]
            if channel.topic in ("/cmd_vel", "/trl_nav/executed_vel"):
                vels.setdefault(channel.topic, []).append((msg.linear.x, msg.angular.z))
    steps = meta["steps"]
    assert meta["scenario"] == "empty_ed_35" and meta["outcome"] in ("success", "collision", "timeout")
    for topic in ("/scan", "/scan_app", "/odom", "/cmd_vel", "/trl_nav/executed_vel", "/tf", "/agents",
                  "/app_circles", "/goal"):
        assert counts[topic] == steps, topic
    # The policy's command and the executed velocity are two streams; executed ones respect the limits.
    assert all(-0.2 - 1e-6 <= v <= 1.0 + 1e-6 and abs(w) <= 1.0 + 1e-6 for v, w in vels["/trl_nav/executed_vel"])
    assert counts["/map_walls"] == 1
    assert len(scans[0]) == 64 and max(scans[0]) <= 5.0
    # Our own reader agrees.
    assert len(list(iter_messages(path, "/scan"))) == steps


def test_record_a_recipe_writes_one_bag_per_cell(tmp_path):
    import yaml

    from trl_nav.cli import main
    from trl_nav.train.config import TrainConfig
    from trl_nav.train.ddpg import Trainer, export_policy
    from trl_nav.typed_config import from_dict

    cfg = from_dict(TrainConfig, {"env": {"scenario": "empty", "batch_size": 2},
                                  "logger": {"dir": str(tmp_path / "run"), "tensorboard": False}})
    ckpt = export_policy(Trainer(cfg).state_dict(), tmp_path / "p.pt")
    recipe = {"name": "rec", "episodes": 2, "seed": 1,
              "scenarios": {"E": {"scenario": "empty_ed_35", "overrides": {"num_agents": 3}}},
              "models": {"hyb": {"strategy": "hybrid", "checkpoint": str(ckpt)},
                         "app": {"strategy": "app", "checkpoint": str(ckpt)}}}
    (tmp_path / "r.yaml").write_text(yaml.safe_dump(recipe))
    main(["record", str(tmp_path / "r.yaml"), "--out", str(tmp_path / "bags.mcap")])
    bags = sorted((tmp_path / "bags").glob("*.mcap"))
    assert [b.name for b in bags] == ["E__app.mcap", "E__hyb.mcap"]
    assert len(list(iter_messages(bags[0], "/scan_app"))) > 0
