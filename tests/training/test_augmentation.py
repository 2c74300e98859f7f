"""Augmentation keeps the mask on the hair, outputs the network's size, and is seeded."""

from __future__ import annotations

import numpy as np

from training.augmentation import AugmentationConfig, augment, fit_to_input

NO_COLOUR = dict(brightness=0.0, contrast=0.0, saturation=0.0, hue_shift_deg=0.0, blur_probability=0.0,
                 noise_probability=0.0)


def red_square_on_green(height: int = 120, width: int = 200) -> tuple[np.ndarray, np.ndarray]:
    rgb = np.zeros((height, width, 3), np.uint8)
    rgb[..., 1] = 200
    mask = np.zeros((height, width), bool)
    mask[20:70, 30:90] = True  # left of centre
    rgb[mask] = (220, 30, 30)
    return rgb, mask


def test_mask_stays_on_the_hair_under_every_augmentation() -> None:
    rgb, mask = red_square_on_green()
    for seed in range(20):
        image, labels = augment(rgb, mask, (96, 72), np.random.default_rng(seed), AugmentationConfig())
        assert image.shape == (72, 96, 3) and image.dtype == np.uint8
        assert labels.shape == (72, 96) and labels.dtype == bool
        redder = image[..., 0].astype(int) > image[..., 1].astype(int)
        assert (redder == labels).mean() > 0.97, seed


def test_flip_moves_the_hair_to_the_other_side() -> None:
    rgb, mask = red_square_on_green(120, 160)  # 4:3 like the output, so no crop
    config = AugmentationConfig(flip_probability=1.0, zoom_range=(1.0, 1.0), max_shift=0.0, **NO_COLOUR)
    image, labels = augment(rgb, mask, (80, 60), np.random.default_rng(0), config)
    columns = np.nonzero(labels.any(axis=0))[0]
    assert columns.min() == 80 - 45 and columns.max() == 80 - 1 - 15  # square at x 15..44 mirrored
    assert np.array_equal(labels, fit_to_input(rgb, mask, (80, 60))[1][:, ::-1])


def test_same_seed_same_result_other_seed_other_result() -> None:
    rgb, mask = red_square_on_green()
    config = AugmentationConfig()
    a = augment(rgb, mask, (96, 72), np.random.default_rng(5), config)
    b = augment(rgb, mask, (96, 72), np.random.default_rng(5), config)
    c = augment(rgb, mask, (96, 72), np.random.default_rng(6), config)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])


def test_colour_jitter_changes_colour_not_geometry() -> None:
    rgb, mask = red_square_on_green(120, 160)
    config = AugmentationConfig(flip_probability=0.0, zoom_range=(1.0, 1.0), max_shift=0.0, noise_probability=1.0)
    image, labels = augment(rgb, mask, (80, 60), np.random.default_rng(3), config)
    plain, plain_labels = fit_to_input(rgb, mask, (80, 60))
    assert np.array_equal(labels, plain_labels)
    assert np.abs(image.astype(int) - plain.astype(int)).mean() > 2.0


def test_a_finer_variant_is_the_same_view_at_twice_the_size() -> None:
    rgb, mask = red_square_on_green()
    config = AugmentationConfig(**NO_COLOUR)
    image, labels = augment(rgb, mask, (96, 72), np.random.default_rng(4), config)
    fine_image, fine_labels = augment(rgb, mask, (96, 72), np.random.default_rng(4), config, detail=2)
    assert fine_image.shape == (144, 192, 3) and fine_labels.shape == (144, 192)
    halved = fine_labels.reshape(72, 2, 96, 2).mean(axis=(1, 3)) > 0.5
    assert (halved == labels).mean() > 0.98
