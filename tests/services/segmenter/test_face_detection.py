"""Faces in photographs without depth: found on the package portraits, their middle not hair."""

from __future__ import annotations

import numpy as np
import pytest

from services.segmenter import face_detection
from services.segmenter.face_detection import detect_faces

pytest.importorskip("skimage")


@pytest.fixture(scope="module")
def portraits():
    from training.photo_evaluation import package_photos

    return package_photos()


def test_the_face_of_each_portrait_is_found_and_its_middle_is_skin(portraits):
    for photo in portraits:
        faces = detect_faces(photo.rgb)
        assert faces, photo.name
        middle = faces[0].middle(photo.face.shape)
        assert (middle & photo.face).sum() > 0.9 * middle.sum(), f"{photo.name}: the largest face's middle is its face"
        assert (middle & photo.face).sum() > 0.75 * photo.face.sum(), f"{photo.name}: and most of it"


def test_no_face_in_a_texture_and_none_without_the_detector(monkeypatch):
    rng = np.random.default_rng(0)
    assert detect_faces(rng.integers(0, 255, (240, 320, 3), dtype=np.uint8)) == []
    monkeypatch.setattr(face_detection, "_cascade", lambda: None)
    assert not face_detection.available() and detect_faces(np.zeros((240, 320, 3), np.uint8)) == []


def test_a_photograph_through_the_segmenter_keeps_the_face_out_of_the_hair(portraits):
    from services.segmenter.model import DEFAULT_WEIGHTS_PATH
    from services.segmenter.segment import Segmenter

    segmenter = Segmenter.from_weights(DEFAULT_WEIGHTS_PATH)
    photo = next(p for p in portraits if p.name == "astronaut")
    middle = np.any([f.middle(photo.face.shape) for f in detect_faces(photo.rgb)], axis=0)
    found = segmenter.segment_image(photo.rgb)
    assert not found.mask[middle].any() and not found.probability[middle].any()
    network_alone = segmenter.segment_image(photo.rgb, faces=False).probability
    assert np.array_equal(network_alone, segmenter.frame_probability(photo.rgb)[0]), "faces=False: the network's own"
    assert np.array_equal(found.probability[~middle], network_alone[~middle]), "nothing else changes"
