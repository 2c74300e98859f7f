"""`hairbot eval-segmenter` on a tiny simulated-layout folder: tables per group, raw and refined."""

import json
from pathlib import Path

import torch

from services.segmenter.model import HairSegNet, ModelConfig, save_weights
from tools.cli import main as hairbot


def test_eval_writes_tables_per_style_colour_and_view(write_sim, tmp_path: Path) -> None:
    data = write_sim(tmp_path / "sim", n_train=2, n_test=5)
    torch.manual_seed(0)
    weights = tmp_path / "w.pt"
    save_weights(HairSegNet(ModelConfig(input_width=96, input_height=72)), weights)
    out = tmp_path / "eval"
    photo = next(data.glob("test/*/rgb.png"))
    assert hairbot(["eval-segmenter", "--sim-dir", str(data), "--weights", str(weights), "--out", str(out),
                    "--photos", str(photo), "--stream-frames", "5", "--streams", "2"]) == 0
    assert (out / "photos.png").stat().st_size > 1000
    table = json.loads((out / "eval.json").read_text())
    assert table["all"]["refined"]["count"] == 5
    assert table["smoothing"]["streams"] == 2 and set(table["smoothing"]) >= {"on", "off"}
    assert "Temporal smoothing under frame-to-frame noise (2 still streams of 5" in (out / "eval.md").read_text()
    assert set(table["style"]) == {"curly", "straight"} and set(table["view"]) == {"left"}
    for scores in (table["all"]["raw"], table["all"]["refined"]):
        assert 0.0 <= scores["iou"] <= scores["f1"] <= 1.0
    assert "| all | all | 5 |" in (out / "eval.md").read_text() and (out / "overlays.png").stat().st_size > 1000
    assert 0.0 <= table["ceiling"]["perfect network"] <= 1.0 and 0.0 <= table["isolated_error"] <= 1.0 - table["all"]["raw"]["iou"]
    assert "With a perfect network" in (out / "eval.md").read_text()
    assert hairbot(["eval-segmenter", "--sim-dir", str(data), "--split", "nope", "--weights", str(weights),
                    "--out", str(out)]) == 1


def test_the_resolution_ceiling_of_a_thin_strand_is_higher_in_a_box_around_it():
    import numpy as np

    from services.segmenter.hair_roi import RoiBox, box_around
    from training.evaluation import resolution_ceiling

    truth = np.zeros((480, 640), dtype=bool)
    truth[200:260, 300:340] = True
    truth[260:300, 318:320] = True  # a strand 2 px wide: lost at 3.3x below, kept at ~1x
    whole = resolution_ceiling(truth, (192, 144), RoiBox.whole(truth.shape))
    boxed = resolution_ceiling(truth, (192, 144), box_around(truth, (192, 144), 0.25))
    assert whole < boxed <= 1.0 and boxed > 0.97


def test_a_perfect_network_through_the_guided_upsampling_scores_near_one():
    import cv2
    import numpy as np

    from services.segmenter.segment import Segmenter
    from training.evaluation import perfect_network_ceiling

    truth = np.zeros((240, 320), dtype=bool)
    cv2.ellipse(truth.view(np.uint8), (160, 110), (70, 60), 0, 0, 360, 1, -1)
    rgb = np.where(truth[..., None], np.uint8([60, 40, 30]), np.uint8([220, 190, 170])).astype(np.uint8)
    torch.manual_seed(0)
    segmenter = Segmenter(HairSegNet(ModelConfig(input_width=64, input_height=48)), input_size=(64, 48),
                          device=torch.device("cpu"))
    box = segmenter.segment_image(rgb).roi
    guided = perfect_network_ceiling(segmenter, rgb, truth, box)
    assert guided > 0.99  # colour edges sharpen it back
    bilinear = Segmenter(HairSegNet(ModelConfig(input_width=64, input_height=48)), input_size=(64, 48),
                         device=torch.device("cpu"), upsampling=None)
    assert 0.9 < perfect_network_ceiling(bilinear, rgb, truth, box) < guided
