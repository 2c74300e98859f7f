"""The realism augmentation: what it changes, what it keeps, and which photographs it may read."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from training import photo_textures
from training.realism import RealismConfig, negative, realistic, replace_background, retexture, skin_detail


def _scene(rng: np.random.Generator):
    """A 96x72 'frame': a person (left half) wearing clothes (bottom), a face, hair on top."""
    rgb = np.full((72, 96, 3), 120, np.uint8)
    person = np.zeros((72, 96), bool)
    person[:, :48] = True
    hair, face, clothes = np.zeros_like(person), np.zeros_like(person), np.zeros_like(person)
    hair[:20, :48], face[20:45, 10:40], clothes[50:, :48] = True, True, True
    return rgb, hair, {"person": person, "face": face, "clothes": clothes}


def test_photographs_of_people_are_never_read(monkeypatch):
    assert not set(photo_textures.PEOPLE) & set(photo_textures.PEOPLE_FREE)
    opened: list[str] = []
    real = cv2.imread
    monkeypatch.setattr(photo_textures.cv2, "imread", lambda path, *a: (opened.append(Path(path).name), real(path, *a))[1])
    photo_textures.photographs.cache_clear()
    try:
        photos = photo_textures.photographs()
    finally:
        photo_textures.photographs.cache_clear()
    assert len(photos) >= 15 and opened and set(opened) <= set(photo_textures.PEOPLE_FREE)
    assert all(p.dtype == np.uint8 and p.ndim == 3 and p.shape[2] == 3 for p in photos)


def test_each_part_changes_only_where_it_is():
    rng = np.random.default_rng(0)
    rgb, hair, parts = _scene(rng)
    back = replace_background(rgb, parts["person"], rng)
    assert np.array_equal(back[:, :44], rgb[:, :44]) and not np.array_equal(back[:, 50:], rgb[:, 50:])
    cloth = retexture(rgb, parts["clothes"], rng)
    assert np.array_equal(cloth[:46], rgb[:46]) and not np.array_equal(cloth[52:, :46], rgb[52:, :46])
    skin = skin_detail(rgb, parts["face"], rng)
    assert np.array_equal(skin[:15], rgb[:15]) and skin[24:41, 14:36].std() > 1.0


def test_the_mask_is_kept_unless_the_sample_becomes_a_negative():
    rgb, hair, parts = _scene(np.random.default_rng(1))
    for seed in range(20):
        out, mask = realistic(rgb, hair, parts, np.random.default_rng(seed), RealismConfig(negative=0.0))
        assert out.shape == rgb.shape and out.dtype == np.uint8 and np.array_equal(mask, hair)
    out, mask = realistic(rgb, hair, parts, np.random.default_rng(2), RealismConfig(negative=1.0))
    assert out.shape == rgb.shape and not mask.any()
    image, empty = negative((72, 96), np.random.default_rng(3))
    assert image.shape == (72, 96, 3) and not empty.any() and image.std() > 0
    untouched, _ = realistic(rgb, hair, {}, np.random.default_rng(4), RealismConfig(negative=0.0))
    assert np.array_equal(untouched, rgb), "a sample without known parts (a photograph) is left as it is"
