"""segcat.learn_from_labels: the templates `segcat learn --from-labels` learns."""

import json

import pytest

import segcat


@pytest.fixture(scope="module")
def orbit(segcat_cli, tmp_path_factory):
    """A synthetic cabinet orbit (20 frames, 320x240) with its ground truth."""
    seq = tmp_path_factory.mktemp("synth") / "seq"
    segcat_cli("synth", "--scene", "cabinet-orbit", "--frames", 20, "--seed", 1, "--width", 320,
               "--height", 240, "--quiet", "-o", seq)
    return seq


def test_learn_from_labels_equals_segcat_learn(orbit, segcat_cli, tmp_path):
    cli_store = tmp_path / "cli.json"
    segcat_cli("learn", orbit, "--from-labels", "--category", "file_cabinet", "-t", cli_store,
               "--quiet")
    store, runs = segcat.learn_from_labels(str(orbit), ["file_cabinet"])
    assert store.categories == ["file_cabinet"] and len(store) == 1
    assert json.loads(store.to_json()) == json.loads(cli_store.read_text())
    kept = [r for r in runs if r["kept"]]
    assert len(kept) == 1 and kept[0]["category"] == "file_cabinet" and kept[0]["samples"] >= 10


def test_learn_from_labels_errors(orbit, tmp_path):
    with pytest.raises(segcat.Error, match="sofa"):
        segcat.learn_from_labels(orbit, ["sofa"])
    with pytest.raises(segcat.Error) as raised:
        segcat.learn_from_labels(orbit, truth=tmp_path)
    assert str(tmp_path) in str(raised.value)
