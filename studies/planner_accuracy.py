"""Measure the planner's accuracy on synthetic hair with exact orientation (figures in ALGORITHMS.md).

Run from the repository root:  python -m studies.planner_accuracy
"""

from __future__ import annotations

import time
from collections import Counter

import cv2
import numpy as np

from services.planner.path_integrator import FlowField, PathParams, trace_path
from services.planner.shock_filter import shock_filter
from services.planner.structure_tensor import find_orientations, structure_tensor
from studies.synthetic_hair import angle_error, draw_hair, swirl_field, wavy_field

# name -> (field, seed); wavy and swirl are the test fixtures' images (tests/services/planner/conftest.py).
FIELDS = {
    "wavy": (wavy_field(), 1),
    "swirl": (swirl_field(320.0, 240.0), 2),
    "diagonal": (wavy_field(base=np.pi / 4, amplitude=0.3), 3),
}


def shock_filter_printed_sign(grey: np.ndarray, iterations: int = 3, c_blend: float = 0.9) -> np.ndarray:
    """Algorithm 1 with the sign as the paper's text prints it: max where I_vv > 0."""
    img = grey.astype(np.float32)
    for _ in range(iterations):
        eigen = cv2.cornerEigenValsAndVecs(img, 11, 3)
        ex, ey = eigen[..., 2], eigen[..., 3]
        ivv = (ex * ex * cv2.Sobel(img, cv2.CV_32F, 2, 0, ksize=7)
               + 2 * ex * ey * cv2.Sobel(img, cv2.CV_32F, 1, 1, ksize=7)
               + ey * ey * cv2.Sobel(img, cv2.CV_32F, 0, 2, ksize=7))  # fmt: skip
        shocked = np.where(ivv > 0, cv2.dilate(img, None), cv2.erode(img, None))
        img = c_blend * img + (1 - c_blend) * shocked
    return img


def printed_theta(grey: np.ndarray) -> np.ndarray:
    """The paper's printed formula with J11 = <I_x I_x> (x = columns)."""
    j11, j12, j22 = structure_tensor(grey)
    return np.mod(0.5 * np.arctan2(2 * j12, j22 - j11) + np.pi / 2, np.pi)


def skimage_rc_theta(grey: np.ndarray) -> np.ndarray | None:
    """The paper's printed formula on scikit-image's structure tensor in its default 'rc' order."""
    try:
        from skimage.feature import structure_tensor as sk_tensor
    except ImportError:
        return None
    a_rr, a_rc, a_cc = sk_tensor(grey.astype(np.float64), sigma=5 / np.sqrt(12), order="rc")
    return np.mod(0.5 * np.arctan2(2 * a_rc, a_cc - a_rr) + np.pi / 2, np.pi)


def orientation_table() -> None:
    print("orientation error on strand pixels, degrees: median / mean / p90")
    for name, (fn, seed) in FIELDS.items():
        hair = draw_hair(fn, seed=seed)
        variants = {
            "structure tensor only": find_orientations(hair.grey).theta,
            "shock filter (paper defaults) + tensor": find_orientations(shock_filter(hair.grey)).theta,
            "shock filter, printed sign (max if I_vv>0)": find_orientations(shock_filter_printed_sign(hair.grey)).theta,
            "shock filter, blend reversed (C_blend=0.1)": find_orientations(shock_filter(hair.grey, c_blend=0.1)).theta,
            "printed theta formula, J11=<IxIx>": printed_theta(shock_filter(hair.grey)),
        }
        rc = skimage_rc_theta(shock_filter(hair.grey))
        if rc is not None:
            variants["printed theta formula, skimage order='rc'"] = rc
        for label, theta in variants.items():
            err = np.degrees(angle_error(theta, hair.theta))[hair.strands]
            print(f"  {name:<9} {label:<46} {np.median(err):5.2f} / {err.mean():5.2f} / {np.percentile(err, 90):5.2f}")


def path_table() -> None:
    print("paths on the wavy synthetic (estimated field), 60 starts in an ellipse of hair:")
    print("  method                      flow |cos|  straightness  length px  ms/path  stops")
    theta_fn, seed = FIELDS["wavy"]
    hair = draw_hair(theta_fn, seed=seed)
    ys, xs = np.mgrid[0:480, 0:640]
    mask = ((xs - 320) / 300.0) ** 2 + ((ys - 240) / 225.0) ** 2 < 1.0
    flow = FlowField.from_orientation(find_orientations(shock_filter(hair.grey)), mask)
    rng = np.random.default_rng(0)
    rows, cols = np.nonzero(mask & (ys < 200))
    starts = [(float(cols[i]), float(rows[i])) for i in rng.choice(len(rows), 60, replace=False)]
    variants = {"euler (paper)": PathParams(), "rk2": PathParams(integrator="rk2"), "rk4": PathParams(integrator="rk4")}
    for s in (0.5, 0.7, 0.8, 0.9):
        variants[f"rk4, straightness {s}"] = PathParams(integrator="rk4", straightness=s)
    variants["rk2, straightness 0.8"] = PathParams(integrator="rk2", straightness=0.8)
    for label, params in variants.items():
        began = time.perf_counter()
        paths = [trace_path(flow, p, params).points for p in starts]
        ms = (time.perf_counter() - began) * 1e3 / len(starts)
        paths = [p for p in paths if len(p) > 2]
        align, straight, length = [], [], []
        for p in paths:
            d = np.diff(p, axis=0)
            u = d / np.linalg.norm(d, axis=1, keepdims=True)
            mid = 0.5 * (p[1:] + p[:-1])
            t = theta_fn(mid[:, 0], mid[:, 1])
            align.append(np.mean(np.abs(u[:, 0] * np.cos(t) + u[:, 1] * np.sin(t))))
            arc = np.linalg.norm(d, axis=1).sum()
            straight.append(np.linalg.norm(p[-1] - p[0]) / arc)
            length.append(arc)
        stops = Counter(trace_path(flow, p, params).stop_reason.value for p in starts)
        print(f"  {label:<27} {np.mean(align):10.4f} {np.mean(straight):13.4f} {np.mean(length):10.0f}"
              f" {ms:8.2f}  {dict(stops)}")


if __name__ == "__main__":
    orientation_table()
    path_table()
