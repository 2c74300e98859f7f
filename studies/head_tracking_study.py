"""How well head tracking (services/segmenter/head_tracking.py) places a person who sits elsewhere.

The simulated Kinect is mounted (`[sim] camera_follows_head = false`): it films the default
position. A reference frame is rendered with the person there; then the same person (same style
and seed, so the same hair) sits `--offsets` away and sways (`--motion`), and frames at `--times`
are tracked against the reference, with the simulator's own hair mask (so that only the tracking
is judged). The estimated head centre is the default centre moved by the tracked motion; printed:
its error against the true centre (mm) per offset and view, and the time per frame. With
`--moving` the person sits at the default and shifts by each offset in the seat instead, from
0.5 s over 0.3 s (`sim_world.live_frame.HeadShift`): frames at `--times` catch it on the way.

    python -m studies.head_tracking_study [--styles medium-wavy] [--offsets 0.06,0,0;0,0.12,0] [--motion 1]
    python -m studies.head_tracking_study --moving --offsets "0,0.03,0;0.03,0,0;0,0,-0.03" \
        --times 0.4,0.5,0.6,0.65,0.7,0.75,0.8,0.9,1.2
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from common.jaco.safety_settings import DEFAULT_HEAD_CENTRE_M
from services.segmenter.head_tracking import ReferenceSurface, track


def study(styles: list[str], offsets: list[tuple[float, float, float]], motion: float, times: list[float],
          moving: bool = False) -> dict:
    from sim_world.camera import VIEWS
    from sim_world.head import HeadParams
    from sim_world.live_frame import HeadShift
    from sim_world.style import HairStyle
    from sim_world.world import World

    home = np.array(DEFAULT_HEAD_CENTRE_M)
    mount = HeadParams().pose()
    rows, costs = [], []
    for style in styles:
        hair = HairStyle.parse(style)
        still = World(hair, seed=0, motion=0.0, cameras_around=mount)
        for offset in offsets:
            if moving:
                person = World(hair, seed=0, motion=motion, cameras_around=mount, shift=HeadShift(offset, 0.5, 0.3))
            else:
                person = World(hair, seed=0, motion=motion, cameras_around=mount,
                               head=HeadParams(centre_m=tuple(home + np.asarray(offset))))
            for view in VIEWS:
                ref = still.render(view, 0.0)
                reference = ReferenceSurface.from_frame(ref.depth_mm, ref.hair_mask, ref.K)
                for t in times:
                    frame = person.render(view, t)
                    started = time.perf_counter()
                    motion_ = track(reference, frame.depth_mm, frame.hair_mask, frame.K)
                    costs.append((time.perf_counter() - started) * 1e3)
                    M = motion_.in_base(frame.T_base_cam)
                    estimate = M[:3, :3] @ home + M[:3, 3]
                    error = estimate - frame.T_base_head[:3, 3]
                    rows.append({"style": style, "offset_m": list(offset), "view": view, "t": t, "ok": motion_.ok,
                                 "matched": motion_.matched, "error_mm": round(float(np.linalg.norm(error)) * 1000, 1)})
    groups: dict[str, list[float]] = {}
    for row in rows:
        groups.setdefault(f"{row['view']} {tuple(row['offset_m'])}", []).append(row["error_mm"])
    return {"motion": motion, "times_s": times, "moving": moving,
            "error_mm": {k: {"median": round(float(np.median(v)), 1), "max": round(float(np.max(v)), 1)} for k, v in groups.items()},
            "all": {"median": round(float(np.median([r["error_mm"] for r in rows])), 1),
                    "max": round(float(np.max([r["error_mm"] for r in rows])), 1),
                    "not_ok": sum(not r["ok"] for r in rows), "frames": len(rows)},
            "ms_per_frame": {"median": round(float(np.median(costs)), 1), "max": round(float(np.max(costs)), 1)},
            "rows": rows}


def parse_offsets(text: str) -> list[tuple[float, float, float]]:
    out = []
    for part in text.split(";"):
        x, y, z = (float(v) for v in part.split(","))
        out.append((x, y, z))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--styles", default="medium-wavy,short-curly,long-straight")
    parser.add_argument("--offsets", default="0.06,0,0;0,0.06,0;0.12,0,0;0,-0.12,0",
                        help="where the person sits from the default, m (x,y,z; semicolon-separated)")
    parser.add_argument("--motion", type=float, default=1.0, help="the sway ([sim] motion)")
    parser.add_argument("--times", default="0,1.5,3", help="frame times, s (comma-separated)")
    parser.add_argument("--moving", action="store_true", help="the offsets are shifts in the seat, from 0.5 s over 0.3 s")
    parser.add_argument("--rows", action="store_true", help="print every frame's row too")
    args = parser.parse_args(argv)
    result = study(args.styles.split(","), parse_offsets(args.offsets), args.motion, [float(t) for t in args.times.split(",")],
                   args.moving)
    if not args.rows:
        result.pop("rows")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
