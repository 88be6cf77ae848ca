"""Shared fixtures: the real data in ../shared/data (skipped when absent, a failure with
SEGCAT_REQUIRE_DATA=1, as the C++ tests) and the segcat command line."""

import os
import pathlib
import subprocess

import pytest

SOURCE_DIR = pathlib.Path(
    os.environ.get("SEGCAT_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))


def shared_data(sub):
    """../shared/data/SUB beside the source tree (or $SEGCAT_SHARED_DATA/SUB)."""
    root = os.environ.get("SEGCAT_SHARED_DATA") or SOURCE_DIR / ".." / "shared" / "data"
    path = pathlib.Path(root) / sub
    if not path.exists():
        if os.environ.get("SEGCAT_REQUIRE_DATA"):
            pytest.fail(f"shared data missing: {path} (SEGCAT_REQUIRE_DATA is set)")
        pytest.skip(f"shared data absent: {path}")
    return path.resolve()


@pytest.fixture(scope="session")
def redkitchen():
    return shared_data("7scenes-redkitchen-tsdf")


@pytest.fixture(scope="session")
def cabinet():
    return shared_data("tum-fr3-cabinet-cubeslam")


# The reader flags of the TUM cabinet keyframes (docs/objects.md).
CABINET_FLAGS = dict(color="raw_imgs/%04d_rgb_raw.jpg", depth="depth_imgs/%04d_depth_raw.png",
                     depth_scale=5000, poses="truth_cam_poses.txt",
                     intrinsics=(535.4, 539.2, 320.1, 247.6))


@pytest.fixture(scope="session")
def segcat_cli():
    """Runs `segcat ARGS...` ($SEGCAT_BINARY, else build/bin/segcat); skips when the command line
    was not built."""
    binary = os.environ.get("SEGCAT_BINARY") or SOURCE_DIR / "build" / "bin" / "segcat"
    if not os.path.exists(binary):
        pytest.skip("the segcat command line is not built")

    def run(*args):
        return subprocess.run([binary, *map(str, args)], stdin=subprocess.DEVNULL,
                              capture_output=True, text=True, check=True)
    return run
