"""segcat.open() and segcat.Frame: recordings as numpy frames, reader flags, errors."""

import numpy as np
import pytest

import segcat
from conftest import CABINET_FLAGS


def test_open_7scenes_gives_numpy_frames(redkitchen):
    source = segcat.open(redkitchen, count=3)
    assert source.format == "7scenes"
    assert len(source) == 3 and source.size == 3
    frames = list(source)
    assert [f.index for f in frames] == [0, 1, 2]
    f = frames[0]
    assert f.color.shape == (480, 640, 3) and f.color.dtype == np.uint8
    assert f.depth.shape == (480, 640) and f.depth.dtype == np.float32
    valid = f.depth[f.depth > 0]
    assert 0.3 < np.median(valid) < 5.0  # metres
    assert isinstance(f.intrinsics, segcat.Intrinsics)
    assert (f.intrinsics.width, f.intrinsics.height) == (640, 480)
    assert f.pose.shape == (4, 4) and f.pose.dtype == np.float64
    np.testing.assert_allclose(f.pose[3], [0, 0, 0, 1])


def test_arrays_stay_valid_after_the_source_moves_on(redkitchen):
    source = segcat.open(redkitchen, count=2)
    first = next(source)
    color, depth = first.color, first.depth
    kept = color.copy(), depth.copy()
    second = next(source)
    del first
    assert not np.array_equal(second.color, kept[0])
    np.testing.assert_array_equal(color, kept[0])
    np.testing.assert_array_equal(depth, kept[1])
    with pytest.raises(StopIteration):
        next(source)


def test_reader_flags_start_step_count(redkitchen):
    frames = list(segcat.open(redkitchen, start=2, step=3, count=3))
    assert [f.index for f in frames] == [2, 5, 8]


def test_reader_flags_pattern_input(cabinet):
    source = segcat.open(cabinet, count=2, **CABINET_FLAGS)
    assert source.format == "pattern"
    f = next(source)
    assert f.intrinsics.fx == 535.4 and f.intrinsics.cy == 247.6
    assert f.pose is not None


@pytest.mark.parametrize("flags, message", [
    (dict(step=0), "step: must be in 1..1073741824, got 0"),
    (dict(count=-2), "count: must be in -1..1073741824, got -2"),
    (dict(depth_scale=0), "depth_scale: must be positive"),
    (dict(intrinsics=(0, 1, 2, 3)), "intrinsics: focal lengths must be positive"),
])
def test_bad_reader_flags_raise_segcat_error(redkitchen, flags, message):
    with pytest.raises(segcat.Error, match="^" + message):
        segcat.open(redkitchen, **flags)


def test_unknown_reader_flag_is_a_type_error(redkitchen):
    with pytest.raises(TypeError):
        segcat.open(redkitchen, colour="x")


def test_missing_input_raises_one_line_error(tmp_path):
    missing = tmp_path / "nothing-here"
    with pytest.raises(segcat.Error) as raised:
        segcat.open(missing)
    e = raised.value
    assert isinstance(e, RuntimeError)
    assert e.file == str(missing)
    assert str(e) == f"{e.file}: {e.reason}" and "\n" not in str(e)


def test_frame_from_numpy_shares_memory():
    color = np.zeros((48, 64, 3), np.uint8)
    depth = np.ones((48, 64), np.float32)
    f = segcat.Frame(color, depth)
    assert np.shares_memory(f.color, color) and np.shares_memory(f.depth, depth)
    assert (f.intrinsics.width, f.intrinsics.height) == (64, 48)
    assert f.intrinsics.fx == pytest.approx(525.0 / 10)
    assert f.pose is None
    pose = np.eye(4)
    pose[:3, 3] = [1, 2, 3]
    f.pose = pose
    np.testing.assert_array_equal(f.pose, pose)


def test_frame_converts_other_layouts():
    depth64 = np.full((10, 12), 2.0)  # float64: converted to float32 metres
    color = np.zeros((10, 24, 3), np.uint8)[:, ::2]  # every other column: not contiguous
    f = segcat.Frame(color, depth64)
    assert f.depth.dtype == np.float32 and f.depth[0, 0] == 2.0
    assert f.color.shape == (10, 12, 3)


@pytest.mark.parametrize("color, depth, message", [
    (np.zeros((4, 4), np.uint8), np.zeros((4, 4), np.float32), "color: expected an HxWx3"),
    (np.zeros((4, 4, 3), np.uint8), np.zeros((4, 5), np.float32), "depth: size 5x4 differs"),
])
def test_bad_frame_arrays_raise(color, depth, message):
    with pytest.raises(segcat.Error, match="^" + message):
        segcat.Frame(color, depth)


def test_docstrings_everywhere():
    for name in segcat.__all__:
        obj = getattr(segcat, name)
        assert obj.__doc__, name
        for attr, member in vars(obj).items() if isinstance(obj, type) else []:
            if not attr.startswith("_") and callable(member):
                assert member.__doc__, f"{name}.{attr}"


def test_a_bad_ros_bag_raises_one_line_error_with_the_bag_reader_flags(tmp_path):
    bag = tmp_path / "broken.bag"
    bag.write_bytes(b"#ROSBAG V2.0\nnot really a bag")
    with pytest.raises(segcat.Error) as raised:
        segcat.open(bag, color_topic="/rgb", depth_topic="/depth", info_topic="/info",
                    pose_topic="/tf", pose_frames="world,camera")
    e = raised.value
    assert e.file == str(bag)
    assert "ROS" in e.reason and "\n" not in str(e)
