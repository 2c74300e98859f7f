"""Rerun logging of what each service publishes: entity paths mirror bus keys, time is message stamps.

`hairbot up --rerun serve|save FILE|view` starts one rerun process (web viewer, .rrd writer or
native viewer) and hands every service the same recording id and its URL through [rerun] settings,
so all processes show up as one recording.
A service only logs the messages it publishes; with mode "off" (the default) nothing is imported.
"""

from __future__ import annotations

import subprocess
from dataclasses import dataclass

import numpy as np

from common import messages as m
from common.bus import Bus
from common.wire import Message, spec


@dataclass(kw_only=True)
class RerunSettings:
    """[rerun]: observability (set by `hairbot up --rerun ...`; off by default)."""

    mode: str = spec("off", choices=("off", "connect"), doc="connect: stream what this service publishes to url")
    url: str = spec("rerun+http://127.0.0.1:9876/proxy", doc="the rerun gRPC server (`hairbot up --rerun` starts one)")
    recording_id: str = spec("", max_len=64, doc="shared by all services of one run")
    max_image_hz: float = spec(10.0, lo=0.1, hi=100, doc="images are logged at most this often (they cost CPU)")


def disable_analytics() -> None:
    """Rerun turns usage analytics on by default; this project never sends any."""
    subprocess.run(["rerun", "analytics", "disable"], capture_output=True, check=False, timeout=30)


def attach(bus: Bus, settings: RerunSettings) -> None:
    if settings.mode == "off":
        return
    import rerun as rr

    disable_analytics()
    rr.init("hairbot", recording_id=settings.recording_id or None, spawn=False)
    rr.connect_grpc(settings.url)
    bus.observers.append(Visualizer(settings.max_image_hz).log)


class Visualizer:
    """Turns one message into rerun archetypes at the entity path of its topic."""

    def __init__(self, max_image_hz: float):
        import rerun as rr

        self.rr = rr
        self._min_image_gap_ns = int(1e9 / max_image_hz)
        self._last_image_ns: dict[str, int] = {}

    def _image_due(self, topic: str, stamp_ns: int) -> bool:
        if stamp_ns - self._last_image_ns.get(topic, 0) < self._min_image_gap_ns:
            return False
        self._last_image_ns[topic] = stamp_ns
        return True

    def log(self, topic: str, msg: Message) -> None:
        rr = self.rr
        stamp = getattr(msg, "frame_stamp_ns", msg.stamp_ns)
        rr.set_time("stamp", timestamp=np.datetime64(stamp, "ns"))
        if isinstance(msg, m.RgbdFrame) and self._image_due(topic, stamp):
            rr.log(topic, rr.Transform3D(translation=msg.T_base_cam[:3, 3], mat3x3=msg.T_base_cam[:3, :3]))
            h, w = msg.depth.shape
            rr.log(topic, rr.Pinhole(image_from_camera=msg.K, width=w, height=h))
            rr.log(f"{topic}/rgb", rr.Image(msg.rgb).compress(jpeg_quality=80))
            rr.log(f"{topic}/depth", rr.DepthImage(msg.depth, meter=1.0 / msg.depth_scale))
        elif isinstance(msg, m.HairMask) and self._image_due(topic, stamp):
            rr.log(topic, rr.SegmentationImage(msg.mask))
        elif isinstance(msg, m.HeadEstimate) and msg.ok:
            # The head as a sphere of an adult head's size at the estimated centre, base frame.
            rr.log(topic, rr.Ellipsoids3D(centers=[msg.centre_m], half_sizes=[[0.09, 0.09, 0.09]], colors=[(80, 200, 120)]))
            rr.log(f"{topic}/matched", rr.Scalars(float(msg.matched)))
        elif isinstance(msg, m.PathCandidate) and msg.ok:
            rr.log(topic, rr.LineStrips2D([msg.points], colors=[(255, 140, 0)]))
        elif isinstance(msg, m.TrajectoryPreview) and msg.ok:
            p = msg.comb_poses[:, :3, 3]
            rr.log(f"{topic}/comb_path", rr.LineStrips3D([p], colors=[(255, 140, 0)]))
            rr.log(f"{topic}/comb_teeth", rr.Arrows3D(origins=p, vectors=msg.comb_poses[:, :3, 2] * 0.02))
        elif isinstance(msg, m.ArmState):
            rr.log(f"{topic}/force_n", rr.Scalars(msg.force_n))
            rr.log(f"{topic}/q", rr.Scalars(msg.q))
