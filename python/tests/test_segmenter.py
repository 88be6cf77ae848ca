"""segcat.Segmenter: the labels `segcat segment` writes to labels/."""

import threading

import numpy as np
import pytest

import segcat


def test_labels_equal_segcat_segment(redkitchen, segcat_cli, tmp_path):
    out = tmp_path / "seg"
    segcat_cli("segment", redkitchen, "--count", 2, "--no-overlay", "--quiet", "-o", out)
    segmenter = segcat.Segmenter()
    for i, frame in enumerate(segcat.open(redkitchen, count=2)):
        labels = segmenter.segment(frame)
        assert labels.dtype == np.int32 and labels.shape == frame.depth.shape
        written = segcat.read_label_image(out / "labels" / f"{i:06d}.png")
        np.testing.assert_array_equal(labels, written)
        assert labels.max() == len(segmenter.segments) > 10
        assert sum(s["pixels"] for s in segmenter.segments) == np.count_nonzero(labels)


def test_params_change_the_segmentation(redkitchen):
    frame = next(segcat.open(redkitchen))
    coarse = segcat.Segmenter(segcat.SegmenterParams(k=256, merge_k=0)).segment(frame)
    fine = segcat.Segmenter({"k": 4, "merge_k": 0}).segment(frame)
    assert fine.max() > coarse.max()


def test_segment_from_numpy_and_threads(redkitchen):
    frame = next(segcat.open(redkitchen))
    ours = segcat.Frame(frame.color.copy(), frame.depth.copy(), frame.intrinsics)
    expected = segcat.Segmenter().segment(frame)
    results = [None] * 3

    def work(i):  # segment() releases the GIL: threads run side by side
        results[i] = segcat.Segmenter().segment(ours)
    threads = [threading.Thread(target=work, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        np.testing.assert_array_equal(r, expected)


def test_mismatched_frame_raises():
    frame = segcat.Frame(np.zeros((8, 8, 3), np.uint8), np.zeros((8, 8), np.float32))
    labels = segcat.Segmenter().segment(frame)
    assert labels.shape == (8, 8) and labels.max() == 0
    with pytest.raises(TypeError):
        segcat.Segmenter().segment("not a frame")
