"""segcat: RGB-D segmentation, segment tracking and object recognition from numpy.

Frames come from ``segcat.open(path, **reader_flags)`` (any recording the command line reads) or
are made with ``segcat.Frame(color, depth)``; ``Segmenter``, ``Pipeline`` and ``TemplateLearner``
work on them. Parameters are ``Config`` / ``*Params`` objects with the fields and defaults that
``segcat config`` prints. Every failure on bad input raises ``segcat.Error`` with the one-line
``FILE: reason`` message. See docs/python.md.
"""

import copy as _copy
import json as _json
import os as _os

from ._segcat import (  # noqa: F401  (re-exported)
    Error,
    Frame,
    Intrinsics,
    ObjectTemplate,
    PipelineResult,
    Source,
    TemplateStore,
    __version__,
    load_templates,
    open,
    read_label_image,
)
from . import _segcat

_DEFAULTS = _json.loads(_segcat._default_config_json())


class Params:
    """One Params struct of the library: attributes named as in its ``segcat config`` section, with
    its defaults. ``Params(**fields)`` overrides some (a nested struct's field takes its Params
    object or a dict of some of its fields); unknown names raise AttributeError."""

    _defaults = {}  # field -> default, as `segcat config` prints it
    _nested = {}  # field -> Params class of a nested struct
    _maps = {}  # field -> Params class of the values of a map keyed by name

    def __init__(self, **fields):
        object.__setattr__(self, "_values", {})
        for name, default in self._defaults.items():
            self._set(name, _copy.deepcopy(default))
        for name, value in fields.items():
            setattr(self, name, value)

    def _set(self, name, value):
        if name in self._nested and isinstance(value, dict):
            value = self._nested[name](**value)
        elif name in self._maps and isinstance(value, dict):
            cls = self._maps[name]
            value = {k: v if isinstance(v, cls) else cls(**v) for k, v in value.items()}
        self._values[name] = value

    def __getattr__(self, name):
        values = object.__getattribute__(self, "_values")
        if name in values:
            return values[name]
        raise AttributeError(f"{type(self).__name__} has no field {name!r}")

    def __setattr__(self, name, value):
        if name not in self._values:
            raise AttributeError(f"{type(self).__name__} has no field {name!r}")
        self._set(name, value)

    def __eq__(self, other):
        return type(self) is type(other) and self.to_dict() == other.to_dict()

    def __repr__(self):
        fields = ", ".join(f"{k}={v!r}" for k, v in self._values.items())
        return f"{type(self).__name__}({fields})"

    def __dir__(self):
        return list(self._values) + ["fields", "to_dict"]

    @classmethod
    def fields(cls):
        """The field names, in ``segcat config`` order."""
        return list(cls._defaults)

    def to_dict(self):
        """The parameters as a dict (a copy), as in ``segcat config``."""
        def plain(v):
            if isinstance(v, Params):
                return v.to_dict()
            if isinstance(v, dict):
                return {k: plain(x) for k, x in v.items()}
            return _copy.deepcopy(v)
        return {k: plain(v) for k, v in self._values.items()}


def _params_class(name, defaults, doc, nested=None, maps=None):
    return type(name, (Params,), {"_defaults": defaults, "_nested": nested or {},
                                  "_maps": maps or {}, "__doc__": doc, "__module__": __name__})


# The nested structs: TemplateParams (matcher.sigma and the values of matcher.category_sigma),
# synth's SensorParams and PathParams. Their defaults are the struct's own (matcher.sigma and the
# synth defaults are default-constructed).
TemplateParams = _params_class(
    "TemplateParams", _DEFAULTS["matcher"]["sigma"],
    "Sigma floors, scale and feature use of a category's matching (objects.hpp).")
SensorParams = _params_class("SensorParams", _DEFAULTS["synth"]["sensor"],
                             "The synthetic sensor model of `segcat synth` (synth.hpp).")
PathParams = _params_class("PathParams", _DEFAULTS["synth"]["path"],
                           "The synthetic camera path of `segcat synth` (synth.hpp).")
_NESTED = {"matcher": ({"sigma": TemplateParams}, {"category_sigma": TemplateParams}),
           "synth": ({"sensor": SensorParams, "path": PathParams}, {})}

# One class per section of `segcat config`, i.e. per Params struct of the C++ library.
_SECTIONS = {
    "segmenter": ("SegmenterParams", "Parameters of the segmenter (segmentation.hpp)."),
    "synth": ("SynthParams", "Parameters of `segcat synth` (synth.hpp, docs/synth.md)."),
    "features": ("FeatureParams", "Parameters of the SFV extraction (features.hpp)."),
    "tracker": ("TrackerParams", "Parameters of the particle tracker (tracking.hpp)."),
    "motion": ("MotionParams", "Camera motion for the tracker's particles (motion.hpp)."),
    "matcher": ("MatcherParams", "Algorithm 2 thresholds and sigma floors (objects.hpp)."),
    "learner": ("LearnerParams", "Supervised learning from video (objects.hpp)."),
    "object_map": ("ObjectMapParams", "Fusing detections into a map (object_map.hpp)."),
    "label_learning": ("LabelLearningParams", "Learning from ground-truth labels (learning.hpp)."),
}
if set(_SECTIONS) != set(_DEFAULTS):  # a new Params struct in the library needs its class here
    raise ImportError(f"segcat: config sections {sorted(_DEFAULTS)} != {sorted(_SECTIONS)}")
_CLASSES = {}  # in `segcat config` order
for _section in _DEFAULTS:
    _name, _doc = _SECTIONS[_section]
    _CLASSES[_section] = globals()[_name] = _params_class(
        _name, _DEFAULTS[_section], _doc, *_NESTED.get(_section, ({}, {})))


class Config:
    """Every parameter of segcat, one ``*Params`` attribute per stage (``segcat config``).

    ``Config(segmenter=SegmenterParams(k=16))`` or ``Config(segmenter={"k": 16})`` override
    some; ``Config.load(path)`` reads a ``--config`` file."""

    def __init__(self, **sections):
        for section, cls in _CLASSES.items():
            object.__setattr__(self, section, cls())
        for section, value in sections.items():
            setattr(self, section, value)

    def __setattr__(self, section, value):
        cls = _CLASSES.get(section)
        if cls is None:
            raise AttributeError(f"Config has no section {section!r}")
        if isinstance(value, dict):
            value = cls(**value)
        if not isinstance(value, cls):
            raise TypeError(f"Config.{section} must be a {cls.__name__} or a dict")
        object.__setattr__(self, section, value)

    def __eq__(self, other):
        return isinstance(other, Config) and self.to_dict() == other.to_dict()

    def __repr__(self):
        return "Config(" + ", ".join(f"{s}={getattr(self, s)!r}" for s in _CLASSES) + ")"

    @classmethod
    def load(cls, path):
        """A config file (JSON, as ``segcat config`` prints), completed with the defaults."""
        return cls.from_dict(_json.loads(_segcat._load_config_json(path)))

    @classmethod
    def from_dict(cls, values):
        """A Config from a dict of sections (missing sections and fields keep the defaults)."""
        full = _json.loads(_segcat._check_config_json(_json.dumps(values), "Config"))
        config = cls()
        for section, fields in full.items():
            setattr(config, section, _CLASSES[section](**fields))
        return config

    def to_dict(self):
        """All parameters as a dict of sections, as ``segcat config`` prints them."""
        return {s: getattr(self, s).to_dict() for s in _CLASSES}

    def to_json(self, indent=2):
        """The JSON text of ``to_dict()`` (a file ``--config`` and ``Config.load`` read)."""
        return _json.dumps(self.to_dict(), indent=indent)

    def check(self):
        """Raises segcat.Error for unknown fields, wrong types or values out of range."""
        _segcat._check_config_json(_json.dumps(self.to_dict()), "Config")


def parameter_ranges():
    """The valid [min, max] of every numeric parameter by key ("segmenter.k"), as
    ``segcat config --ranges``."""
    return _json.loads(_segcat._parameter_ranges_json())


def _json_of(value, cls, what, path_ok=False):
    """JSON text of a `cls` object (Config or a Params class), a dict of its fields, or None (the
    defaults); with path_ok, a --config file's path too."""
    if value is None:
        return "{}"
    if isinstance(value, cls):
        return _json.dumps(value.to_dict())
    if isinstance(value, dict):
        return _json.dumps(value)
    if path_ok and isinstance(value, (str, _os.PathLike)):
        return _segcat._load_config_json(value)
    raise TypeError(f"{what} must be a segcat.{cls.__name__}, a dict"
                    + (", a config file path" if path_ok else "") + " or None")


def _config_json(config):
    return _json_of(config, Config, "config", path_ok=True)


def _section_json(params, cls):
    return _json_of(params, cls, "params")


class Segmenter(_segcat.Segmenter):
    """``Segmenter(params=None)``: the thesis segmenter with SegmenterParams (or a dict of some of
    its fields; None = the defaults). ``segment(frame)`` returns the HxW int32 label image that
    ``segcat segment`` writes to labels/."""

    def __init__(self, params=None):
        super().__init__(_section_json(params, SegmenterParams))

    @property
    def params(self):
        """The SegmenterParams in use."""
        return SegmenterParams(**_json.loads(self._params_json()))


class FeatureExtractor(_segcat.FeatureExtractor):
    """``FeatureExtractor(params=None)`` (FeatureParams, a dict of its fields or None):
    ``extract(frame, labels)`` gives one Segment Feature Vector per label as a structured array
    (fields length, width, area, flatness, elongation, hue, sat, val, normal, centroid)."""

    def __init__(self, params=None):
        super().__init__(_section_json(params, FeatureParams))


class ParticleTracker(_segcat.ParticleTracker):
    """``ParticleTracker(params=None)`` (TrackerParams, a dict of its fields or None):
    ``track(labels, sfvs, frame=None, motion=None)`` on each frame of a sequence in order gives
    per label its stable track ID and whether it is consistent."""

    def __init__(self, params=None):
        super().__init__(_section_json(params, TrackerParams))


class Pipeline(_segcat.Pipeline):
    """``Pipeline(config=None, templates=None)``: segmenter, SFVs, tracker, camera motion and,
    with templates (a TemplateStore or a store's path), the matcher, as ``segcat detect`` runs
    them. ``process(frame)`` on the frames of a sequence in order returns a PipelineResult:
    labels, segments (SFVs, track IDs, consistency), track_ids, consistent, detections and the
    objects mask."""

    def __init__(self, config=None, templates=None):
        text = _config_json(config)
        super().__init__(text)
        self.config = Config.from_dict(_json.loads(text))
        if templates is not None:
            self.set_templates(templates)

    def set_templates(self, store):
        """Enables the match stage with a TemplateStore or the store at a path."""
        if not isinstance(store, TemplateStore):
            store = load_templates(store)
        super().set_templates(store)


def select_box(result, box, config=None):
    """The labels to learn from a box (x, y, w, h) on a PipelineResult: segments mostly inside
    it, minus slivers, as ``segcat learn --select-box``."""
    return _segcat._select_box(result, tuple(box), _config_json(config))


def select_points(result, points):
    """The labels under the (x, y) pixels of a PipelineResult, as ``segcat learn --select``."""
    return _segcat._select_points(result, [tuple(p) for p in points])


class TemplateLearner(_segcat.TemplateLearner):
    """``TemplateLearner(result, labels, config=None)``: starts learning an object from the
    segments ``labels`` of a PipelineResult (e.g. from ``select_box``); ``add(result)`` with each
    following frame's result until it returns 'stopped' (or the sequence ends), then
    ``template`` is the ObjectTemplate to ``TemplateStore.add``."""

    def __init__(self, result, labels, config=None):
        super().__init__(result, list(labels), _config_json(config))


def learn_from_labels(path, categories=None, config=None, truth=None):
    """Learns every ground-truth instance of ``categories`` (None = all) of a ``segcat synth``
    folder, as ``segcat learn --from-labels``; ``truth`` is the folder with instances/ and
    scene.json (default: path). Returns (TemplateStore, runs)."""
    return _segcat._learn_from_labels(
        str(path), str(truth if truth is not None else path), list(categories or []),
        _config_json(config))


__all__ = [
    "Config", "Error", "FeatureExtractor", "Frame", "Intrinsics", "ObjectTemplate", "Params",
    "ParticleTracker", "PathParams", "Pipeline", "PipelineResult", "Segmenter", "SensorParams",
    "Source", "TemplateLearner", "TemplateParams", "TemplateStore", "learn_from_labels",
    "load_templates", "open", "parameter_ranges", "read_label_image", "select_box",
    "select_points",
] + [name for name, _ in _SECTIONS.values()]
