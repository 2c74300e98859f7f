"""How well a sphere fitted to the visible hair places the head: the first candidate for the head
estimate of issue 22, scored against the simulated person's true head centre.

Per style, seed and view: the hair pixels with depth (the simulator's own hair mask, so that only
the fit is judged) are back-projected to the base frame, those within `--reach` of the configured
head centre and above it less `--below` are kept (hanging hair and shoulders out), and a sphere is
fitted by Gauss-Newton on the points' distances to it, with Tukey weights; the radius is free, or
held at `--radius`. Printed: the error of the sphere's centre against the true head centre (mm),
per view (median, max) and per style.

The simulated camera is placed around the head it films, so moving the person moves the camera
too and the error does not change with the offset: the study therefore scores one placement.

    python -m studies.head_sphere_study [--styles medium-wavy,short-curly] [--seeds 0,1] [--radius 0.13]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from common.geometry import to_base
from common.hair_plane import MAD_TO_SIGMA, TUKEY_C, hair_points
from common.jaco.safety_settings import DEFAULT_HEAD_CENTRE_M


def fit_sphere(points: np.ndarray, centre: np.ndarray, radius_m: float | None, iterations: int = 10) -> tuple[np.ndarray, float]:
    """Centre (3,) and radius (m) of a robust sphere through (N, 3) points, from `centre`; the
    radius is held at `radius_m` unless that is None (then it starts at the points' mean distance)."""
    c = np.asarray(centre, dtype=np.float64).copy()
    r = float(np.mean(np.linalg.norm(points - c, axis=1))) if radius_m is None else radius_m
    for _ in range(iterations):
        d = np.linalg.norm(points - c, axis=1)
        residual = d - r
        spread = residual - np.median(residual)
        scale = max(MAD_TO_SIGMA * float(np.median(np.abs(spread))), 0.002)
        u = spread / (TUKEY_C * scale)
        w = np.sqrt(np.where(np.abs(u) < 1.0, (1.0 - u**2) ** 2, 0.0))
        outward = (points - c) / np.maximum(d, 1e-9)[:, None]
        J = -outward if radius_m is not None else np.column_stack([-outward, -np.ones(len(points))])
        step = np.linalg.lstsq(J * w[:, None], -residual * w, rcond=None)[0]
        c = c + step[:3]
        if radius_m is None:
            r += float(step[3])
    return c, r


def study(styles: list[str], seeds: list[int], radius_m: float | None, reach_m: float, below_m: float) -> dict:
    from sim_world.camera import VIEWS
    from sim_world.style import HairStyle
    from sim_world.world import World

    configured = np.array(DEFAULT_HEAD_CENTRE_M)
    rows, fit_ms = [], []
    for style in styles:
        for seed in seeds:
            world = World(HairStyle.parse(style), seed=seed, motion=0.0)
            for view in VIEWS:
                frame = world.render(view, 0.0)
                points = to_base(hair_points(frame.hair_mask, frame.depth_mm, frame.K, 0.001, max_points=2000), frame.T_base_cam)
                keep = (np.linalg.norm(points - configured, axis=1) < reach_m) & (points[:, 2] > configured[2] - below_m)
                started = time.perf_counter()
                centre, radius = fit_sphere(points[keep], configured, radius_m)
                fit_ms.append((time.perf_counter() - started) * 1e3)
                error = centre - frame.T_base_head[:3, 3]
                rows.append({"style": style, "seed": seed, "view": view, "points": int(keep.sum()),
                             "error_mm": [round(float(e) * 1000, 1) for e in error],
                             "error_norm_mm": round(float(np.linalg.norm(error)) * 1000, 1), "radius_m": round(radius, 3)})
    def summary(key: str) -> dict:
        groups: dict[str, list[float]] = {}
        for row in rows:
            groups.setdefault(row[key], []).append(row["error_norm_mm"])
        return {k: {"median_mm": round(float(np.median(v)), 1), "max_mm": round(float(np.max(v)), 1)} for k, v in groups.items()}
    return {"radius_m": radius_m, "reach_m": reach_m, "below_m": below_m, "by_view": summary("view"),
            "by_style": summary("style"), "fit_ms_median": round(float(np.median(fit_ms)), 2), "rows": rows}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--styles", default="medium-wavy,short-curly,long-straight,short-straight,long-wavy")
    parser.add_argument("--seeds", default="0,1", help="comma-separated world seeds")
    parser.add_argument("--radius", type=float, default=None, help="hold the sphere's radius at this (m); default: free")
    parser.add_argument("--reach", type=float, default=0.25, help="keep hair points this near the configured head centre (m)")
    parser.add_argument("--below", type=float, default=0.02, help="and no lower than this below it (m)")
    parser.add_argument("--rows", action="store_true", help="print every frame's row too")
    args = parser.parse_args(argv)
    result = study(args.styles.split(","), [int(s) for s in args.seeds.split(",")], args.radius, args.reach, args.below)
    if not args.rows:
        result.pop("rows")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
