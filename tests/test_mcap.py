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
    counts, meta, scans = {}, None, []
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            msg = store.deserialize_cdr(message.data, schema.name)
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/trl_nav/episode":
                meta = json.loads(msg.data)
            if channel.topic == "/scan":
                scans.append(msg.ranges)
    steps = meta["steps"]
    assert meta["scenario"] == "empty_ed_35" and meta["outcome"] in ("success", "collision", "timeout")
    for topic in ("/scan", "/scan_app", "/odom", "/cmd_vel", "/tf", "/agents", "/app_circles", "/goal"):
        assert counts[topic] == steps, topic
    assert counts["/map_walls"] == 1
    assert len(scans[0]) == 64 and max(scans[0]) <= 5.0
    # Our own reader agrees.
    assert len(list(iter_messages(path, "/scan"))) == steps
