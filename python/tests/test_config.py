"""Config and the Params classes: the same fields and defaults as `segcat config`."""

import json

import pytest

import segcat


def test_config_defaults_equal_segcat_config(segcat_cli):
    printed = json.loads(segcat_cli("config").stdout)
    ours = segcat.Config().to_dict()
    assert ours == printed
    assert list(ours) == list(printed)
    for section, fields in printed.items():
        assert list(getattr(segcat.Config(), section).to_dict()) == list(fields), section


def test_ranges_equal_segcat_config_ranges(segcat_cli):
    assert segcat.parameter_ranges() == json.loads(segcat_cli("config", "--ranges").stdout)


def test_params_classes_fields_and_defaults():
    cls_of = {"segmenter": segcat.SegmenterParams, "features": segcat.FeatureParams,
              "tracker": segcat.TrackerParams, "motion": segcat.MotionParams,
              "matcher": segcat.MatcherParams, "learner": segcat.LearnerParams,
              "object_map": segcat.ObjectMapParams, "label_learning": segcat.LabelLearningParams,
              "synth": segcat.SynthParams}
    config = segcat.Config()
    assert set(cls_of) == set(config.to_dict())
    for section, cls in cls_of.items():
        assert isinstance(getattr(config, section), cls)
        assert cls.fields() == list(config.to_dict()[section])
    p = segcat.SegmenterParams()
    assert p.k == 32 and p.D == 30 and p.rule == "felzenszwalb" and p.depth_adaptive is True
    assert segcat.TrackerParams().cell_size == 8


def test_params_override_and_refuse_unknown_fields():
    p = segcat.SegmenterParams(k=16, rule="thesis")
    assert p.k == 16 and p.rule == "thesis"
    with pytest.raises(AttributeError):
        segcat.SegmenterParams(kk=1)
    with pytest.raises(AttributeError):
        p.nope = 3
    config = segcat.Config(segmenter={"k": 8})
    assert config.segmenter.k == 8 and config.segmenter.D == 30
    assert segcat.Segmenter(p).params == p


def test_config_load_and_check(tmp_path, segcat_cli):
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"segmenter": {"k": 12}, "tracker": {"history": 6}}))
    config = segcat.Config.load(path)
    assert config.segmenter.k == 12 and config.tracker.history == 6
    assert config.to_dict() == json.loads(segcat_cli("config", "--config", path).stdout)
    config.segmenter.k = -1
    with pytest.raises(segcat.Error, match="segmenter.k"):
        config.check()
    with pytest.raises(segcat.Error, match="segmenter.k"):
        segcat.Segmenter({"k": -1})
    with pytest.raises(segcat.Error, match="nope"):
        segcat.Config.from_dict({"segmenter": {"nope": 1}})
    with pytest.raises(segcat.Error) as raised:
        segcat.Config.load(tmp_path / "missing.json")
    assert raised.value.file == str(tmp_path / "missing.json")


def test_nested_params_are_params_objects(segcat_cli):
    printed = json.loads(segcat_cli("config").stdout)
    matcher = segcat.MatcherParams()
    assert isinstance(matcher.sigma, segcat.TemplateParams)
    assert segcat.TemplateParams.fields() == list(printed["matcher"]["sigma"])
    assert segcat.TemplateParams().to_dict() == printed["matcher"]["sigma"]
    door = matcher.category_sigma["door"]
    assert isinstance(door, segcat.TemplateParams) and door.use_hue is False
    synth = segcat.SynthParams()
    assert isinstance(synth.sensor, segcat.SensorParams)
    assert isinstance(synth.path, segcat.PathParams)
    assert synth.to_dict() == printed["synth"]

    # A map entry's missing fields take TemplateParams' defaults, as in a config file.
    config = segcat.Config(matcher={"category_sigma": {"door": {"sigma_scale": 2.0}}})
    config.matcher.sigma.hue_floor = 20.0
    assert config.matcher.category_sigma["door"].hue_floor == segcat.TemplateParams().hue_floor
    pipeline = segcat.Pipeline(config)
    assert pipeline.config == config
    assert list(pipeline.config.matcher.category_sigma) == ["door"]
    assert pipeline.config.matcher.sigma.hue_floor == 20.0
