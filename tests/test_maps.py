"""Map loading: built-in plans, the real ROS maps in tests/data/maps and broken files."""

import json

import numpy as np
import pytest
from PIL import Image

from trl_nav.maps import BUILTIN_MAPS, MapFormatError, load_map

SIZES = {"train": (24, 20), "building2": (60, 47), "empty": (20, 20)}


@pytest.mark.parametrize("name", BUILTIN_MAPS)
def test_builtin_maps_load_and_are_connected(name):
    m = load_map(name)
    if name in SIZES:
        assert m.size_m == pytest.approx(SIZES[name])
    assert len(m.segments) >= 4
    labels = m.components(0.35)
    sizes = np.bincount(labels.ravel())[1:]
    # One component holds almost all of the free space a robot can reach.
    assert sizes.max() >= 0.95 * sizes.sum()


@pytest.mark.parametrize("stem", ["tb3_world", "aws_bookstore", "aws_small_house", "nav2_depot"])
def test_real_ros_maps(real_data, stem):
    m = load_map(real_data / "maps" / f"{stem}.yaml")
    assert m.free.any() and (~m.free).any()
    assert m.raster_res_m == pytest.approx(0.05)
    # Walls are exactly the boundary between free and blocked cells: every segment is axis-aligned.
    seg = m.segments
    assert np.all((seg[:, 0] == seg[:, 2]) | (seg[:, 1] == seg[:, 3]))
    idx = m.segment_index(5.0)
    assert idx.cells.shape[0] == idx.shape[0] * idx.shape[1]


def test_unknown_is_obstacle_by_default(real_data):
    strict = load_map(real_data / "maps" / "tb3_world.yaml")
    loose = load_map(real_data / "maps" / "tb3_world.yaml", unknown_is_free=True)
    assert strict.free.mean() < 0.1 < loose.free.mean()  # 94 % of tb3_world is unknown


def _write_map(tmp_path, arr, pil_mode="L", **meta):
    img = tmp_path / "m.png"
    Image.fromarray(arr, mode=pil_mode).save(img)
    doc = {"image": "m.png", "resolution": 0.1, "origin": [0.0, 0.0, 0.0], "negate": 0,
           "occupied_thresh": 0.65, "free_thresh": 0.196, **meta}
    y = tmp_path / "m.yaml"
    y.write_text("\n".join(f"{k}: {json.dumps(v)}" for k, v in doc.items()) + "  # trailing comment\n")
    return y


def test_negate_rgb_and_orientation(tmp_path):
    arr = np.full((20, 30), 254, np.uint8)
    arr[:5, :] = 0  # top rows occupied -> high y
    m = load_map(_write_map(tmp_path, arr))
    assert m.size_m == pytest.approx((3.0, 2.0))
    assert not m.free[:, -1].any() and m.free[:, 0].all()
    rgb = np.stack([arr] * 3, -1)
    (tmp_path / "rgb").mkdir()
    m2 = load_map(_write_map(tmp_path / "rgb", rgb, pil_mode="RGB"))
    assert (m2.free == m.free).all()
    (tmp_path / "neg").mkdir()
    m3 = load_map(_write_map(tmp_path / "neg", 255 - arr, negate=1))
    assert (m3.free == m.free).all()


@pytest.mark.parametrize("meta, match", [
    ({"resolution": -1}, "resolution"),
    ({"origin": [0, 0]}, "origin"),
    ({"mode": "fancy"}, "mode"),
    ({"image": "missing.png"}, "image file not found"),
    ({"free_thresh": 0.9}, "free_thresh"),
])
def test_broken_ros_maps_fail_clearly(tmp_path, meta, match):
    arr = np.full((10, 10), 254, np.uint8)
    with pytest.raises(MapFormatError, match=match):
        load_map(_write_map(tmp_path, arr, **meta))


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(MapFormatError, match="not found"):
        load_map(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: [unclosed\n")
    with pytest.raises(MapFormatError, match="invalid YAML"):
        load_map(bad)
    (tmp_path / "k.yaml").write_text("image: x.png\n")
    with pytest.raises(MapFormatError, match="missing key"):
        load_map(tmp_path / "k.yaml")
    (tmp_path / "x.png").write_bytes(b"not a png")
    (tmp_path / "c.yaml").write_text("image: x.png\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(MapFormatError, match="cannot read image"):
        load_map(tmp_path / "c.yaml")
    gj = tmp_path / "p.geojson"
    gj.write_text(json.dumps({"type": "FeatureCollection", "bbox": [0, 0, 1]}))
    with pytest.raises(MapFormatError, match="bbox"):
        load_map(gj)
    with pytest.raises(MapFormatError, match="unknown map"):
        load_map("building9")


def test_passage_clearance_finds_the_door_and_the_wall():
    """The widest route between two rooms is limited by their door (1 m wide: 0.5 m of clearance at its middle,
    within a raster cell); inside one room by the end points' own clearance; a closed wall gives NaN."""
    from shapely.geometry import box

    from trl_nav.maps.polygon import world_map_from_polygons

    door = world_map_from_polygons("door", (0, 0, 10, 4), [box(4.8, 0, 5.2, 1.5), box(4.8, 2.5, 5.2, 4)])
    res = door.raster_res_m
    got = door.passage_clearance_m(np.array([[2, 2], [2, 1], [7, 2]]), np.array([[8, 2], [2, 3], [8, 2.5]]), 0.35)
    assert abs(got[0] - 0.5) <= res  # through the door
    assert abs(got[1] - 1.0) <= res  # the points 1 m from the floor and ceiling walls
    assert abs(got[2] - 1.5) <= res  # (8, 2.5): 1.5 m below the top wall
    narrow = world_map_from_polygons("narrow", (0, 0, 10, 4), [box(4.8, 0, 5.2, 1.8), box(4.8, 2.2, 5.2, 4)])
    assert np.isnan(narrow.passage_clearance_m(np.array([[2, 2]]), np.array([[8, 2]]), 0.35)).all()  # 0.4 m door
    closed = world_map_from_polygons("closed", (0, 0, 10, 4), [box(4.8, 0, 5.2, 4)])
    assert np.isnan(closed.passage_clearance_m(np.array([[2, 2]]), np.array([[8, 2]]), 0.0)).all()
    with pytest.raises(ValueError, match="same number of points"):
        door.passage_clearance_m(np.zeros((2, 2)), np.zeros((3, 2)), 0.35)
    with pytest.raises(ValueError, match="step_m"):
        door.passage_clearance_m(np.zeros((1, 2)), np.zeros((1, 2)), 0.35, step_m=0.0)


def test_map_check_reports_the_tight_tb3_world(capsys):
    """``trl-nav map check``: tb3_world's pillars leave a 0.3 m robot only the ring around them, with well under
    10 cm to spare each side; building2's doors leave more."""
    from trl_nav.cli import main

    main(["map", "check", "tb3_world", "--goal-dist", "3", "6", "--pairs", "20"])
    tb3 = capsys.readouterr().out
    assert "100 % of the pairs under 0.1 m" in tb3, tb3
    main(["map", "check", "building2", "--pairs", "20"])
    b2 = capsys.readouterr().out
    spare = float(b2.split("median ")[1].split(" m")[0])
    assert spare >= 0.15, b2
    with pytest.raises(SystemExit, match="robot-radius"):
        main(["map", "check", "building2", "--robot-radius", "0"])
