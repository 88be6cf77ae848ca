"""segcat.Pipeline, template stores and learning: the same as `segcat learn` and `segcat detect`
on the TUM cabinet keyframes (learn on 0-19 by the first box, detect on 20-57)."""

import json

import numpy as np
import pytest

import segcat
from conftest import CABINET_FLAGS

BOX = (174, 23, 385, 373)  # the first dataset box, as docs/objects.md
LEARN_FRAMES = 20


def cli_flags():
    flags = []
    for name, value in CABINET_FLAGS.items():
        if isinstance(value, tuple):
            value = ",".join(map(str, value))
        flags += ["--" + name.replace("_", "-"), value]
    return flags


def learn(cabinet):
    pipeline = segcat.Pipeline()
    learner = None
    for frame in segcat.open(cabinet, count=LEARN_FRAMES, **CABINET_FLAGS):
        result = pipeline.process(frame)
        if learner is None:
            learner = segcat.TemplateLearner(result, segcat.select_box(result, BOX))
        elif learner.add(result) == "stopped":
            break
    return learner


@pytest.fixture(scope="module")
def learned(cabinet, segcat_cli, tmp_path_factory):
    """(Python store, CLI store path) learned on keyframes 0-19."""
    cli_store = tmp_path_factory.mktemp("learn") / "cli.json"
    segcat_cli("learn", cabinet, *cli_flags(), "--count", LEARN_FRAMES, "--category",
               "file_cabinet", "--frame", 0, "--select-box", ",".join(map(str, BOX)), "-t",
               cli_store, "--quiet")
    learner = learn(cabinet)
    template = learner.template
    template.source = segcat.load_templates(cli_store).templates("file_cabinet")[0].source
    store = segcat.TemplateStore()
    store.add("file_cabinet", template)
    return store, cli_store


def test_pipeline_without_templates(redkitchen):
    pipeline = segcat.Pipeline()
    assert not pipeline.has_templates
    for frame in segcat.open(redkitchen, count=5):
        r = pipeline.process(frame)
        n = int(r.labels.max())
        assert len(r) == n == len(r.segments) == len(r.track_ids) == len(r.consistent)
        assert r.consistent.dtype == bool and r.track_ids.dtype == np.int64
        assert [s["id"] for s in r.segments] == r.track_ids.tolist()
        assert set(r.segments[0]["sfv"]) >= {"length", "area", "hsv", "normal", "centroid"}
        assert r.detections == [] and r.objects.dtype == np.uint16 and not r.objects.any()
        assert r.pose is not None
    assert r.motion["source"] == "pose"  # from the second frame on: the 7-Scenes poses
    assert r.consistent.any()  # after L = 3 frames some segments are consistent


def test_learned_template_equals_segcat_learn(learned):
    store, cli_store = learned
    assert json.loads(store.to_json()) == json.loads(cli_store.read_text())
    assert store.categories == ["file_cabinet"] and len(store) == 1
    assert store.templates("file_cabinet")[0].samples >= 3


def test_store_save_list_load(learned, segcat_cli, tmp_path):
    store, _ = learned
    path = tmp_path / "store.json"
    store.save(path)
    assert path.read_text().strip() == store.to_json()
    assert segcat.load_templates(path).list() == store.list()
    listed = json.loads(segcat_cli("templates", "list", "--json", "-t", path).stdout)
    assert store.list() == listed
    copy = segcat.TemplateStore.from_json(store.to_json())
    copy.remove("file_cabinet")
    assert len(copy) == 0 and len(store) == 1
    with pytest.raises(segcat.Error, match="^nope: no such category"):
        copy.remove("nope")
    with pytest.raises(segcat.Error) as raised:
        segcat.load_templates(tmp_path / "missing.json")
    assert raised.value.file == str(tmp_path / "missing.json")
    with pytest.raises(segcat.Error, match="^broken: not valid JSON"):
        segcat.TemplateStore.from_json("{", "broken")


def test_detections_equal_segcat_detect(cabinet, learned, segcat_cli, tmp_path):
    store, cli_store = learned
    out = tmp_path / "detect"
    segcat_cli("detect", cabinet, *cli_flags(), "--start", LEARN_FRAMES, "-t", cli_store,
               "--no-overlay", "--quiet", "-o", out)
    records = [json.loads(line) for line in (out / "frames.jsonl").read_text().splitlines()]
    pipeline = segcat.Pipeline(templates=store)
    assert pipeline.has_templates
    frames = list(segcat.open(cabinet, start=LEARN_FRAMES, **CABINET_FLAGS))
    assert len(frames) == len(records) == 38
    found = 0
    for i, (frame, record) in enumerate(zip(frames, records)):
        r = pipeline.process(frame)
        np.testing.assert_array_equal(r.labels,
                                      segcat.read_label_image(out / "labels" / f"{i:06d}.png"))
        np.testing.assert_array_equal(r.objects,
                                      segcat.read_label_image(out / "objects" / f"{i:06d}.png"))
        assert r.segments == record["segments"]
        assert r.detections == record["detections"]
        found += len(r.detections)
    assert found > 10  # the cabinet is found in most keyframes (docs/detection.md)


def test_pipeline_config_and_templates_path(learned, tmp_path):
    store, cli_store = learned
    pipeline = segcat.Pipeline(segcat.Config(segmenter={"k": 16}), templates=str(cli_store))
    assert pipeline.has_templates and pipeline.config.segmenter.k == 16
    pipeline.clear_templates()
    assert not pipeline.has_templates
    with pytest.raises(segcat.Error, match="^Config: unknown parameter 'motion.nope'"):
        segcat.Pipeline({"motion": {"nope": 1}})
    with pytest.raises(TypeError):
        segcat.Pipeline(3)
