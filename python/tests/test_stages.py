"""FeatureExtractor and ParticleTracker on their own: the same SFVs and track IDs as the
Pipeline's."""

import numpy as np
import pytest

import segcat


def test_features_and_tracker_equal_the_pipeline(redkitchen):
    pipeline = segcat.Pipeline({"motion": {"source": "none"}})  # image-space tracking
    extractor = segcat.FeatureExtractor()
    tracker = segcat.ParticleTracker()
    for frame in segcat.open(redkitchen, count=4):
        r = pipeline.process(frame)
        sfvs = extractor.extract(frame, r.labels)
        assert len(sfvs) == r.labels.max() and sfvs.dtype.itemsize == 47
        assert sfvs.tobytes() == r.sfvs.tobytes()
        np.testing.assert_allclose(sfvs[0]["centroid"], r.segments[0]["sfv"]["centroid"],
                                   atol=1e-4)
        ids, consistent = tracker.track(r.labels, sfvs)
        np.testing.assert_array_equal(ids, r.track_ids)
        np.testing.assert_array_equal(consistent, r.consistent)
    assert consistent.any()


def test_tracker_with_motion(redkitchen):
    extractor, tracker = segcat.FeatureExtractor(), segcat.ParticleTracker(
        segcat.TrackerParams(min_lifetime=2))
    segmenter = segcat.Segmenter()
    previous = None
    for frame in segcat.open(redkitchen, count=3):
        labels = segmenter.segment(frame)
        motion = None if previous is None else np.linalg.inv(frame.pose) @ previous
        ids, consistent = tracker.track(labels, extractor.extract(frame, labels), frame, motion)
        assert ids.shape == (labels.max(),) and (ids > 0).all()
        previous = frame.pose
    assert consistent.any()
    tracker.reset()


def test_bad_stage_inputs_raise(redkitchen):
    frame = next(segcat.open(redkitchen))
    labels = segcat.Segmenter().segment(frame)
    with pytest.raises(segcat.Error, match="^labels: negative label"):
        segcat.FeatureExtractor().extract(frame, -np.ones_like(labels))
    sfvs = segcat.FeatureExtractor().extract(frame, labels)
    with pytest.raises(segcat.Error, match="^sfvs: "):
        segcat.ParticleTracker().track(labels, sfvs[:-1])
    with pytest.raises(segcat.Error, match="^motion: a motion needs the frame"):
        segcat.ParticleTracker().track(labels, sfvs, None, np.eye(4))
    with pytest.raises(segcat.Error, match="^FeatureParams: "):
        segcat.FeatureExtractor({"min_abs_cos": "x"})
