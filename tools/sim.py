"""`hairbot sim ...`: render a frame, write a dataset, benchmark the live stream, make the docs' figures."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from sim_world.appearance import LEVELS
from sim_world.camera import VIEW_AZIMUTH_RAD, VIEWS
from sim_world.style import COLORS, FLOWS, PARTINGS, STYLE_NAMES, HairStyle


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `sim` command and its sub-commands."""
    sim = subparsers.add_parser("sim", help="the simulated head, hair and Kinect")
    sub = sim.add_subparsers(dest="sim_command", metavar="SUBCOMMAND", required=True)

    render = sub.add_parser("render", help="render one Kinect frame with its ground truth into a folder")
    render.add_argument("--style", default="medium-straight", help=f"LENGTH-CURL, one of {', '.join(STYLE_NAMES)}")
    render.add_argument("--color", "--colour", default="brown", help=f"one of {', '.join(COLORS)}")
    render.add_argument("--view", default="left", choices=list(VIEW_AZIMUTH_RAD))
    render.add_argument("--seed", type=int, default=0)
    render.add_argument("--out", type=Path, required=True)
    render.add_argument("--parting", default="centre", help=f"one of {', '.join(PARTINGS)}")
    render.add_argument("--flow", default="down", help=f"one of {', '.join(FLOWS)}")
    render.add_argument("--teased", type=float, default=0.5, help="0 = groomed .. 1 = very messy")
    render.add_argument("--randomize", default="mild", choices=LEVELS)
    render.add_argument("--t", type=float, default=0.0, help="time (s): the person sways a little over time")
    render.add_argument("--strands", action="store_true", help="also write strands.npy (base frame)")
    render.set_defaults(func=_render)

    dataset = sub.add_parser("dataset", help="write a training/evaluation set (see sim_world/dataset.py)")
    dataset.add_argument("--out", type=Path, required=True)
    dataset.add_argument("--count", type=int, required=True)
    dataset.add_argument("--seed", type=int, default=0)
    dataset.add_argument("--split", default="train=0.8,val=0.1,test=0.1", help="NAME=FRACTION,...")
    dataset.add_argument("--views", default=",".join(VIEWS), help="comma-separated views to draw from")
    dataset.add_argument("--randomize", default="full", choices=LEVELS)
    dataset.add_argument("--density", type=float, default=1.0, help="strand count scale (lower is faster)")
    dataset.add_argument("--workers", type=int, default=1)
    dataset.set_defaults(func=_dataset)

    bench = sub.add_parser("bench", help="frames per second of the live 640x480 stream")
    bench.add_argument("--seconds", type=float, default=3.0)
    bench.add_argument("--style", default="medium-wavy")
    bench.add_argument("--color", default="brown")
    bench.add_argument("--view", default="left", choices=list(VIEW_AZIMUTH_RAD))
    bench.add_argument("--json", action="store_true")
    bench.set_defaults(func=_bench)

    figures = sub.add_parser(
        "figures", help="the figures of docs/sim.md (contact sheet, randomisation, ground truth, combing)"
    )
    figures.add_argument("--out", type=Path, default=Path("docs/img"))
    figures.add_argument("--seed", type=int, default=0)
    figures.set_defaults(func=_figures)


def _render(args: argparse.Namespace) -> int:
    from sim_world.frame_io import write_frame
    from sim_world.world import World

    style = HairStyle.parse(args.style, color=args.color, parting=args.parting, flow=args.flow, teased=args.teased)
    world = World(style, args.seed, randomize=args.randomize)
    frame = world.render(args.view, args.t)
    meta = {
        "style": style.name,
        "color": style.color,
        "parting": style.parting,
        "flow": style.flow,
        "teased": style.teased,
        "seed": args.seed,
    }
    write_frame(frame, args.out, meta, world.strands_base(args.t) if args.strands else None)
    print(
        f"wrote {args.out}: {int(frame.hair_mask.sum())} hair pixels, "
        f"{100.0 * (frame.depth_mm == 0).mean():.1f} % pixels without depth"
    )
    return 0


def _dataset(args: argparse.Namespace) -> int:
    from sim_world.dataset import generate_dataset, parse_splits

    views = tuple(v.strip() for v in args.views.split(",") if v.strip())
    unknown = [v for v in views if v not in VIEW_AZIMUTH_RAD]
    if unknown:
        raise SystemExit(f"unknown views {unknown}; allowed: {', '.join(VIEW_AZIMUTH_RAD)}")
    index = generate_dataset(
        args.out, args.count, args.seed, parse_splits(args.split), views, args.randomize, args.density, args.workers
    )
    print(f"wrote {args.count} samples; index {index}")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from benchmarks.sim_stream import bench_render

    result = bench_render(args.seconds, args.style, args.color, args.view)
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"sim render {args.style} {args.color} {args.view}: {result['fps']:.1f} frames/s "
            f"({result['ms_per_frame']:.1f} ms/frame wall, {result['cpu_ms_per_frame']:.1f} ms CPU; "
            f"first frame {result['first_frame_s']:.2f} s)"
        )
    return 0


def _figures(args: argparse.Namespace) -> int:
    from sim_world.figures import combing_figure, contact_sheet, ground_truth_figure, randomization_sheet

    for made in (
        contact_sheet(args.out / "sim_contact_sheet.png", args.seed),
        randomization_sheet(args.out / "sim_randomization.png", args.seed),
        ground_truth_figure(args.out / "sim_ground_truth.png", args.seed),
    ):
        print(f"wrote {made}")
    before, after = combing_figure(args.out / "sim_combing.png", args.seed)
    print(f"wrote {args.out / 'sim_combing.png'}; neatness before {before}, after {after}")
    return 0
