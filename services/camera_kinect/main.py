"""camera_kinect: publishes RGB-D frames on camera/rgbd from the simulated world, a recording or a Kinect v1."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from common.config import Config
from common.errors import ConfigError
from common.messages import RgbdFrame
from common.runtime import ServiceContext
from common.wire import spec
from services.camera_kinect.calibration import load_calibration
from services.camera_kinect.sources import FrameSource


@dataclass(kw_only=True)
class Settings:
    """[camera_kinect]: where frames come from."""

    source: str = spec("sim", choices=("sim", "replay", "kinect"), doc="sim: the simulated person of [sim]")
    rate_hz: float = spec(30.0, lo=1, hi=60, doc="frames per second published")
    calibration: str = spec("", doc="JSON with K and T_base_cam (see services/camera_kinect/README.md); sim: overrides the sim's")
    replay_file: str = spec("", doc="replay: an MCAP file holding camera/rgbd")
    replay_loop: bool = spec(True)
    kinect_index: int = spec(0, lo=0, hi=16, doc="kinect: device index")
    kinect_depth: str = spec("registered", choices=("registered", "raw11"), doc="kinect: libfreenect's registered mm, or raw 11-bit codes converted here (fakenect)")


def open_source(s: Settings, config: Config) -> FrameSource:
    calibration = load_calibration(s.calibration) if s.calibration else None
    if s.source == "sim":
        from services.camera_kinect.source_sim import open_sim_source

        return open_sim_source(config, s.rate_hz)
    if s.source == "replay":
        from services.camera_kinect.source_replay import ReplaySource

        return ReplaySource(s.replay_file, s.replay_loop, s.rate_hz)
    from services.camera_kinect.source_kinect import KinectSource

    if calibration is None:
        raise ConfigError("[camera_kinect] source kinect needs a calibration file (K and T_base_cam): set calibration")
    return KinectSource(calibration, s.kinect_index, s.rate_hz, s.kinect_depth)


TRUTH_REPEAT_S = 1.0  # the newest sim/truth is sent again this often


def run(ctx: ServiceContext) -> None:
    s: Settings = ctx.settings
    source = open_source(s, ctx.config)
    override = load_calibration(s.calibration) if s.calibration and s.source == "sim" else None
    pub = ctx.bus.publisher("camera/rgbd")
    strokes = ctx.bus.inbox("sim/stroke") if s.source == "sim" else None
    truth = ctx.bus.publisher("sim/truth") if s.source == "sim" else None
    latest_truth, truth_sent = None, 0.0
    period, start = 1.0 / s.rate_hz, time.monotonic()
    n = 0
    try:
        while ctx.running():
            if strokes is not None:
                for stroke in strokes.drain("sim/stroke"):
                    source.apply_stroke(stroke.poses, stroke.times_s, stroke.width_m, stroke.depth_m)
                    ctx.log.info("combing the simulated hair along stroke %s (%d poses)", stroke.trajectory_id, len(stroke.poses))
                for latest_truth in source.take_truth():
                    truth.put(latest_truth)
                    truth_sent = time.monotonic()
                if latest_truth is not None and time.monotonic() - truth_sent >= TRUTH_REPEAT_S:  # for late subscribers
                    truth.put(latest_truth)
                    truth_sent = time.monotonic()
            capture = source.read(time.time())
            if capture is None:
                ctx.log.info("source ended after %d frames", n)
                break
            K, T = (override.K, override.T_base_cam) if override else (capture.K, capture.T_base_cam)
            pub.put(RgbdFrame(stamp_ns=time.time_ns(), source=source.name, K=np.asarray(K, float),
                              T_base_cam=np.asarray(T, float), depth_scale=0.001, rgb=capture.rgb, depth=capture.depth_mm))
            n += 1
            # Deadline scheduling: a slow frame is followed by a shorter wait, never by a backlog.
            next_due = start + n * period
            if not ctx.sleep(max(0.0, next_due - time.monotonic())):
                break
            if time.monotonic() - next_due > period:
                n = int((time.monotonic() - start) / period)
    finally:
        source.close()
    while ctx.running():  # a finished replay stays up (and visible) until stopped
        ctx.sleep(0.2)
