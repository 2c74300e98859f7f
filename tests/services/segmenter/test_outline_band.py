"""The outline band: windows over the undecided tiles give what the whole box gives there."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch

from services.segmenter.guided_upsampling import GuidedUpsampling, guided_upsample
from services.segmenter.outline_band import BandSettings, Windows
from services.segmenter.outline_refiner import OutlineRefiner, refine_outline, refiner_inputs

H, W = 150, 203  # not a multiple of the tile: the last tiles are partial


def _scene() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A box's colour (H, W, 3), what the network saw (h, w, 3) and its probability (h, w)."""
    rng = np.random.default_rng(0)
    ys, xs = np.mgrid[0:H, 0:W]
    hair = (xs - 90.0) ** 2 / 60.0**2 + (ys - 60.0) ** 2 / 50.0**2 < 1.0
    rgb = np.where(hair[..., None], np.array([70, 45, 30]), np.array([220, 180, 160])) + rng.normal(0, 6, (H, W, 3))
    rgb = np.clip(rgb, 0, 255).astype(np.uint8)
    seen = cv2.resize(rgb, (W // 3, H // 3), interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(cv2.resize(hair.astype(np.float32), (W // 3, H // 3), interpolation=cv2.INTER_AREA), (0, 0), 1.0)
    return rgb, seen, small


def test_resampling_matches_a_resize_of_the_whole_box():
    small = np.random.default_rng(1).uniform(0, 1, (H // 3, W // 3, 4)).astype(np.float32)
    small = cv2.GaussianBlur(small, (0, 0), 2.0)  # smooth, as the guided filter's coefficients are
    whole = Windows.whole((H, W)).resample(small)[0]
    np.testing.assert_allclose(whole, cv2.resize(small, (W, H), interpolation=cv2.INTER_LINEAR), atol=2e-3)


def test_windows_repeat_the_box_edge_beyond_it():
    image = np.random.default_rng(2).integers(0, 255, (H, W, 3), dtype=np.uint8)
    bilinear = np.full((H, W), 0.5, np.float32)  # every tile undecided, the partial last ones too
    windows = Windows.band(bilinear, BandSettings(tile_px=16), halo=5)
    rows, cols = windows.ys, windows.xs  # clamped to the box: past its edges they repeat them
    assert (rows == 0).sum(axis=1).max() == 6 and (cols == W - 1).sum(axis=1).max() > 1
    np.testing.assert_array_equal(windows.take(image), image[rows[:, :, None], cols[:, None, :]])
    np.testing.assert_array_equal(windows.take(image[..., 0]), image[..., 0][rows[:, :, None], cols[:, None, :]])
    with pytest.raises(ValueError, match="centres"):  # whole windows, not their centres
        windows.paste(np.zeros((H, W), np.float32), windows.take(image[..., 0]).astype(np.float32))


def test_the_band_covers_every_undecided_pixel_and_little_else():
    rgb, _, small = _scene()
    bilinear = cv2.resize(small, (W, H), interpolation=cv2.INTER_LINEAR)
    settings = BandSettings(tile_px=16, undecided=0.1)
    windows = Windows.band(bilinear, settings, halo=0)
    covered = np.zeros((H, W), np.float32)
    windows.paste(covered, np.ones((len(windows), 16, 16), np.float32))
    undecided = (bilinear > 0.1) & (bilinear < 0.9)
    assert covered[undecided].all()
    assert 0.0 < covered.mean() < 0.6
    assert len(Windows.band(np.zeros((H, W), np.float32), settings, halo=4)) == 0


@pytest.mark.parametrize("dilations", [(1, 2, 1), (1, 2, 4, 1)])
def test_guided_upsampling_and_the_refiner_in_windows_equal_the_whole_box_at_the_tiles(dilations):
    rgb, seen, small = _scene()
    params = GuidedUpsampling(radius_px=4)
    bilinear = cv2.resize(small, (W, H), interpolation=cv2.INTER_LINEAR)
    refiner = OutlineRefiner(4, dilations).eval()
    halo = refiner.halo
    torch.manual_seed(0)
    torch.nn.init.normal_(refiner.body[-1].weight, std=0.5)  # a correction that is not zero
    whole_guided = guided_upsample(small, seen, rgb, params)
    with torch.no_grad():  # the whole box, zero-padded at its edge
        whole_inputs = refiner_inputs(rgb[None], whole_guided[None], bilinear[None])
        whole = torch.sigmoid(refiner(*whole_inputs))[0, 0].numpy()
    windows = Windows.band(bilinear, BandSettings(tile_px=16), halo)
    guided = guided_upsample(small, seen, rgb, params, windows)
    assert guided.shape == (len(windows), 16 + 2 * halo, 16 + 2 * halo)
    refined = refine_outline(refiner, windows.take(rgb), guided, windows.take(bilinear), torch.device("cpu"))
    assert refined.shape == (len(windows), 16, 16)  # the tiles: the windows less their halo
    out = np.full((H, W), -1.0, np.float32)
    windows.paste(out, refined)
    pasted = out >= 0
    # The whole box's convolutions pad with zeros at its edge, the windows repeat the edge pixels:
    # compare away from it.
    inner = np.zeros((H, W), bool)
    inner[halo:-halo, halo:-halo] = True
    assert pasted.sum() > 1000
    np.testing.assert_allclose(out[pasted & inner], whole[pasted & inner], atol=2e-3)


def test_settings_are_checked():
    with pytest.raises(ValueError):
        BandSettings(tile_px=0)
    with pytest.raises(ValueError):
        BandSettings(undecided=0.5)
