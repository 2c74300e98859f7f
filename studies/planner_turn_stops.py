"""Why image-based strokes stopped on the turn bound, measured on the eval-paths renders.

    python -m studies.planner_turn_stops [STYLES_PER_LENGTH] [SIGMAS]   (defaults: 2, 0,2,3,4,6,9)

Renders the first STYLES_PER_LENGTH styles of each length of `hairbot eval-paths`'s set from its
three views, with its start points (seed 0), and traces the "image" method (Euler, k = 6 px, 45 deg
turn bound) from each. Prints:
- the estimated field's per-pixel error on the hair (median, share above 22.5 and 45 deg);
- at every stroke that stops on the turn bound with single-pixel samples: the estimate's error at
  the stop and how much the true orientation turns over the last step (medians);
- per averaging sigma of the flow field (FlowField.from_orientation's smoothing_px): why strokes
  end, mean length, flow alignment against the truth and the averaged field's median error; on
  the estimated field and on the true one (the renderer's orientation, coherence 1).
Not a test: a render and a trace per view take seconds. Figures quoted in ALGORITHMS.md.
"""

from __future__ import annotations

import math
import os
import sys
from collections import Counter

import numpy as np

from services.planner.frame_planner import FramePlanner
from services.planner.path_integrator import FlowField, PathParams, StopReason, trace_path
from services.planner.path_metrics import flow_alignment, orientation_error_deg
from services.planner.structure_tensor import OrientationField
from sim_world.clicks import sample_clicks
from sim_world.world import World
from studies.path_study import StudyConfig, paper_styles


def frames(styles_per_length: int):
    """(frame, starts) of the eval-paths set's first styles, as run_study draws them (seed 0)."""
    config = StudyConfig(styles_per_length=styles_per_length)
    for n, item in enumerate(paper_styles(styles_per_length, config.seed)):
        world = World(item.style, item.world_seed, randomize="none", motion=0.0)
        for v, view in enumerate(config.views):
            frame = world.render(view, 0.0)
            yield frame, sample_clicks(frame.hair_mask, config.starts, np.random.default_rng([config.seed, n, v]))


def main(styles_per_length: int, sigmas: list[float]) -> None:
    errors, at_stop, true_turn = [], [], []
    runs: dict[tuple[str, float], dict] = {}
    for frame, starts in frames(styles_per_length):
        hair, truth = frame.hair_mask, frame.orientation
        estimate = FramePlanner(frame.rgb, hair).orientation
        exact = OrientationField(np.nan_to_num(truth).astype(np.float32), np.ones(hair.shape, np.float32))
        err = orientation_error_deg(estimate.theta, truth)
        errors.append(err[hair])
        for source, field in (("estimate", estimate), ("truth", exact)):
            for sigma in sigmas:
                flow = FlowField.from_orientation(field, hair, smoothing_px=sigma)
                run = runs.setdefault((source, sigma), {"stops": Counter(), "length": [], "align": [], "error": []})
                run["error"].append(np.nanmedian(orientation_error_deg(flow.theta(), truth)[hair]))
                for x, y in starts:
                    path = trace_path(flow, (float(x), float(y)), PathParams())
                    run["stops"][path.stop_reason.value] += 1
                    run["length"].append(6.0 * (len(path.points) - 1))
                    if len(path.points) > 1:
                        run["align"].append(flow_alignment(path.points, truth))
                    if source == "estimate" and sigma == 0 and path.stop_reason is StopReason.SHARP_TURN:
                        (cx, cy), (px, py) = np.rint(path.points[-1]).astype(int), np.rint(path.points[-2]).astype(int)
                        at_stop.append(err[cy, cx])
                        turn = abs(float(truth[cy, cx]) - float(truth[py, px])) % math.pi
                        true_turn.append(math.degrees(min(turn, math.pi - turn)))
    e = np.concatenate(errors)
    print(f"estimated field on the hair: median error {np.nanmedian(e):.1f} deg, "
          f"{np.nanmean(e > 22.5):.3f} above 22.5 deg, {np.nanmean(e > 45):.3f} above 45 deg")  # fmt: skip
    if at_stop:
        t = np.array(true_turn)
        print(f"at the {len(at_stop)} turn-bound stops (single-pixel samples): estimate off by "
              f"{np.nanmedian(at_stop):.1f} deg (median); the truth turned {np.nanmedian(t):.1f} deg over the "
              f"last step (median), more than 45 deg at {np.nanmean(t > 45):.2f} of them")  # fmt: skip
    for (source, sigma), run in runs.items():
        print(f"{source:8} sigma {sigma:3.0f} px: field error {np.median(run['error']):4.1f} deg, "
              f"length {np.mean(run['length']):3.0f} px, flow alignment {np.nanmean(run['align']):.3f}, "
              f"stops {dict(run['stops'].most_common())}")  # fmt: skip
    print(f"load average {os.getloadavg()}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2,
         [float(s) for s in sys.argv[2].split(",")] if len(sys.argv) > 2 else [0, 2, 3, 4, 6, 9])  # fmt: skip
