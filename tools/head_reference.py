"""`hairbot head-reference OUT.npz`: take the frame the head estimate counts from, on the running system.

With the person sitting where the arm was set up for (the head at [safety] head_x/y/z_m, or at
`--head X,Y,Z`), it waits for a camera frame and the segmenter's hair mask of that same frame and
saves both, with the camera and the head centre, as the reference `[segmenter] head_reference`
names. The segmenter then publishes head/estimate: that centre, moved as the hair has moved since.

    hairbot head-reference config/head_reference.npz [--head 0.40,0.05,0.55] [--timeout 30]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from common.bus import BusSettings, open_bus
from common.config import add_config_arguments, config_from_args
from common.errors import HairbotError
from common.jaco.safety_settings import SafetySettings
from common.messages import HairMask, RgbdFrame

MIN_HAIR_PIXELS = 2000


def capture(bus, timeout_s: float) -> tuple[RgbdFrame, HairMask]:
    """The next camera frame whose hair mask comes too, with enough hair in it."""
    inbox = bus.inbox("camera/rgbd", "hair/mask")
    frames: dict[int, RgbdFrame] = {}
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = inbox.get(timeout=0.5)
        if got is None:
            continue
        if isinstance(got.message, RgbdFrame):
            frames[got.message.seq] = got.message
            for old in sorted(frames)[:-60]:
                del frames[old]
        elif got.message.frame_seq in frames and int(got.message.mask.sum()) >= MIN_HAIR_PIXELS:
            return frames[got.message.frame_seq], got.message
    raise HairbotError(f"no camera frame with its hair mask ({MIN_HAIR_PIXELS}+ hair pixels) within {timeout_s:.0f} s: "
                       "are camera_kinect and the segmenter running (`hairbot status`), and is the person in view?")


def take_reference(bus, centre: np.ndarray, timeout_s: float):
    """The next frame with its hair mask as a HeadReference with the head at `centre`, and the mask."""
    from services.segmenter.head_tracking import HeadReference

    frame, mask = capture(bus, timeout_s)
    return HeadReference(frame.depth_mm(), mask.mask.astype(bool), frame.K, frame.T_base_cam, centre), frame, mask


def _run(args: argparse.Namespace) -> int:
    try:
        config = config_from_args(args)
        if args.head:
            centre = np.array([float(v) for v in args.head.split(",")])
            if centre.shape != (3,):
                raise HairbotError(f"--head {args.head!r}: expected X,Y,Z in metres")
        else:
            centre = config.section("safety", SafetySettings).head_centre
        with open_bus(config.section("bus", BusSettings), "head-reference", alive=False) as bus:
            reference, frame, mask = take_reference(bus, centre, args.timeout)
    except HairbotError as exc:
        print(f"hairbot head-reference: {exc}", file=sys.stderr)
        return 1
    reference.save(args.out)
    print(f"saved {args.out}: frame {frame.seq}, {int(mask.mask.sum())} hair pixels, head centre "
          f"{', '.join(f'{v:.3f}' for v in centre)} m; set [segmenter] head_reference = \"{args.out}\"")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("head-reference", help="save the frame the head estimate counts from")
    parser.add_argument("out", help="the .npz file to write")
    parser.add_argument("--head", default="", help="head centre X,Y,Z in the base frame, m (default: [safety]'s)")
    parser.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for a frame and its mask")
    add_config_arguments(parser)
    parser.set_defaults(func=_run)
