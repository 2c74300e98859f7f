"""Spatial refinement: largest component, depth band, hue arc, add-back near the component."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from services.segmenter.refinement import RefinementConfig, depth_band, hue_arc, largest_components, refine_mask

H, W = 480, 640
BROWN = (110, 70, 40)  # OpenCV hue ~13
BLUE = (40, 60, 170)  # hue ~116


def hsv_hue(rgb: tuple[int, int, int]) -> int:
    return int(cv2.cvtColor(np.array([[rgb]], np.uint8), cv2.COLOR_RGB2HSV)[0, 0, 0])


def disc(cx: int, cy: int, r: int) -> np.ndarray:
    ys, xs = np.mgrid[0:H, 0:W]
    return (xs - cx) ** 2 + (ys - cy) ** 2 < r**2


@pytest.fixture
def scene() -> dict[str, np.ndarray]:
    """Brown hair disc at ~800 mm; touching it: a blue shirt at the same depth and a brown wall
    patch at 1500 mm; far away: a brown object at the hair's depth. Network missed the hair's
    left rim (16 px)."""
    rng = np.random.default_rng(0)
    hair = disc(320, 220, 150)
    shirt = (np.abs(np.mgrid[0:H, 0:W][1] - 320) < 120) & (np.mgrid[0:H, 0:W][0] > 368)
    wall = np.zeros((H, W), bool)
    wall[60:380, 470:520] = True
    wall &= ~hair
    shirt &= ~hair
    far = disc(600, 40, 20)
    rgb = np.full((H, W, 3), (230, 230, 230), np.uint8)
    depth = np.full((H, W), 2500, np.uint16)
    for region, colour, mm in ((shirt, BLUE, 820), (wall, BROWN, 1500), (far, BROWN, 800), (hair, BROWN, 800)):
        rgb[region] = np.clip(np.array(colour) + rng.normal(0, 6, (region.sum(), 3)), 0, 255)
        depth[region] = mm + rng.integers(-15, 15, region.sum())
    probability = hair.astype(np.float32) * 0.9
    probability[disc(320, 220, 150) & ~disc(336, 220, 150)] = 0.3  # seen, but under the threshold
    probability[far] = 0.3  # below threshold: only the add-back could take it
    return {"rgb": rgb, "depth": depth, "probability": probability, "hair": hair, "shirt": shirt,
            "wall": wall, "far": far}


def test_largest_component_and_its_box() -> None:
    mask = np.zeros((50, 60), bool)
    mask[5:10, 5:10] = True  # 25 px
    mask[20:40, 30:45] = True  # 300 px
    component, box = largest_components(mask)
    assert component.sum() == 300 and component[25, 35] and not component[7, 7]
    assert box == (30, 20, 15, 20)
    assert largest_components(np.zeros((4, 4), bool))[1] is None


def test_pieces_nearly_as_large_as_the_largest_are_kept() -> None:
    mask = np.zeros((50, 60), bool)
    mask[5:10, 5:10] = True  # 25 px: 8 % of the largest
    mask[20:40, 30:45] = True  # 300 px
    mask[20:40, 50:55] = True  # 100 px: 33 %
    kept, box = largest_components(mask, min_share=0.2)
    assert kept.sum() == 400 and not kept[7, 7]
    assert box == (30, 20, 25, 20)


def whole_frame_components(mask: np.ndarray, min_share: float) -> np.ndarray:
    """The reference: every pixel of the frame labelled, as before labelling moved to the mask's box."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    areas = stats[1:, cv2.CC_STAT_AREA]
    return np.isin(labels, 1 + np.flatnonzero(areas >= min_share * areas.max()))


@pytest.mark.parametrize("seed", range(6))
def test_labelling_in_the_masks_box_matches_the_whole_frame(seed: int) -> None:
    rng = np.random.default_rng(seed)
    mask = np.zeros((120, 160), bool)
    y0, x0 = rng.integers(0, 60), rng.integers(0, 80)
    mask[y0 : y0 + 50, x0 : x0 + 70] = rng.random((50, 70)) < 0.55  # many pieces, ties included
    for share in (1.0, 0.2, 0.01):
        kept, (x, y, w, h) = largest_components(mask, share)
        reference = whole_frame_components(mask, share)
        assert (kept == reference).all()
        ys, xs = np.nonzero(reference)
        assert (x, y, w, h) == (xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1)


def test_hue_arc_wraps_around_red() -> None:
    hues = np.array([176, 177, 178, 179, 0, 1, 2, 3] * 10 + [90], np.uint8)
    table = hue_arc(hues, coverage=0.95)
    assert table[178] and table[2] and not table[90]
    assert table.sum() == 8  # the arc 176..3, not 3..176 through green


def test_hue_arc_covers_the_requested_fraction() -> None:
    hues = np.arange(10, 30, dtype=np.uint8).repeat(5)  # 20 hues, 5 each
    table = hue_arc(hues, coverage=0.5)
    assert table.sum() == 10 and table[10:30].sum() == 10


def test_depth_band_is_robust_to_background_in_the_mask() -> None:
    rng = np.random.default_rng(1)
    depths = np.concatenate([rng.normal(800, 20, 9000), np.full(1000, 2500.0)])
    low, high = depth_band(depths, sigmas=2.0, min_sigma=5.0)
    # The outliers bias a MAD estimate by ~13% here (a plain std would be ~500 mm, not 20).
    assert 745 < low < 770 and 830 < high < 855


def test_add_back_recovers_the_missed_rim_and_nothing_else(scene: dict[str, np.ndarray]) -> None:
    under_rim = RefinementConfig(addback_min_probability=0.25)  # the rim's probability is 0.3
    refined = refine_mask(scene["probability"], scene["rgb"], scene["depth"], 0.001, under_rim)
    hair = scene["hair"]
    rim = hair & (scene["probability"] < 0.5)
    # The hue arc holds 90% of the hair's hues, so about a tenth of the noisy rim stays out.
    assert (refined & rim).sum() / rim.sum() > 0.85
    assert (refined & hair).sum() / hair.sum() > 0.99
    assert not (refined & scene["shirt"]).any(), "same depth, other hue"
    assert not (refined & scene["wall"]).any(), "same hue, other depth"
    assert not (refined & scene["far"]).any(), "same hue and depth, far from the hair"


def test_add_back_needs_some_probability_from_the_network(scene: dict[str, np.ndarray]) -> None:
    rim = scene["hair"] & (scene["probability"] < 0.5)
    assert not (refine_mask(scene["probability"], scene["rgb"], scene["depth"], 0.001) & rim).any(), "0.3 < 0.5"
    unseen = scene["probability"].copy()
    unseen[rim] = 0.1  # near the hair, in its depth band and hue, but the network saw nothing
    low_floor = RefinementConfig(addback_min_probability=0.25)
    assert not (refine_mask(unseen, scene["rgb"], scene["depth"], 0.001, low_floor) & rim).any()
    paper = RefinementConfig(addback_min_probability=0.0)  # the paper's rule
    assert (refine_mask(unseen, scene["rgb"], scene["depth"], 0.001, paper) & rim).sum() / rim.sum() > 0.85


def test_without_depth_only_the_largest_component_is_kept(scene: dict[str, np.ndarray]) -> None:
    probability = scene["probability"].copy()
    probability[400:420, 20:40] = 0.9  # a small false positive elsewhere
    refined = refine_mask(probability, scene["rgb"], None, 0.001)
    assert np.array_equal(refined, largest_components(probability >= 0.5, 0.2)[0])
    assert not refined[410, 30]


def test_empty_probability_gives_an_empty_mask(scene: dict[str, np.ndarray]) -> None:
    refined = refine_mask(np.zeros((H, W), np.float32), scene["rgb"], scene["depth"], 0.001)
    assert not refined.any()


def test_refinement_is_fast_at_full_resolution(scene: dict[str, np.ndarray]) -> None:
    times = []
    for _ in range(15):
        started = time.perf_counter()
        refine_mask(scene["probability"], scene["rgb"], scene["depth"], 0.001)
        times.append(time.perf_counter() - started)
    # ~4 ms measured; generous for a machine shared with other jobs.
    assert np.median(times) < 0.025


def test_config_is_validated() -> None:
    with pytest.raises(ValueError, match="threshold"):
        RefinementConfig(threshold=1.5)
    assert hsv_hue(BROWN) != hsv_hue(BLUE)
