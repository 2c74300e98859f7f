"""segmenter: finds the hair in each camera frame and publishes hair/mask with the hair plane and the
face region, and head/estimate when it has a head reference."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from common.errors import ConfigError
from common.jaco.limits import FaceKeepOut
from common.jaco.safety_settings import SafetySettings
from common.messages import HairMask, HeadEstimate
from common.runtime import ServiceContext
from common.wire import spec
from services.segmenter.guided_upsampling import UPSAMPLINGS
from services.segmenter.hair_roi import BOX_MARGIN


@dataclass(kw_only=True)
class Settings:
    """[segmenter]: the network and how the service runs it."""

    weights: str = spec("", doc="weights file (default: the shipped services/segmenter/weights/hair_segmenter.pt)")
    device: str = spec("auto", choices=("auto", "cpu", "cuda"), doc="auto: CUDA when present")
    threads: int = spec(1, lo=1, hi=64, doc="torch CPU threads; 1 is fastest beside the other services on 2 cores")
    upsampling: str = spec("guided", choices=UPSAMPLINGS, doc="how the network's probability comes to full resolution")
    outline: bool = spec(False, doc="with guided upsampling, the weights' learned outline refinement (more exact; 5-12 ms more a frame on a CPU core)")
    max_hz: float = spec(30.0, lo=0.5, hi=120, doc="at most this many masks per second")
    box_margin: float = spec(BOX_MARGIN, lo=0.0, hi=2.0,
                             doc="margin of the box the network sees, x the hair's size (weights trained on boxes; about 0.6 x their --roi-margin)")
    head_reference: str = spec("", doc="a head reference file (`hairbot head-reference`): head/estimate is published from it; empty: none")
    profiles_dir: str = spec("", doc="where each person's taught weights and frames are kept (default: "
                             "$XDG_DATA_HOME/hairbot/profiles or ~/.local/share/hairbot/profiles); the person is ui/settings' profile")
    teach_minutes: float = spec(10.0, lo=0.05, hi=240.0, doc="the Teach mode's training stops before an epoch that would end past this")
    teach_threads: int = spec(0, lo=0, hi=64, doc="torch threads of the Teach mode's training process; 0: all cores")


def open_head_tracker(path: str):
    """The head tracker of a reference file, or None without one."""
    if not path:
        return None
    from services.segmenter.head_tracking import HeadReference, HeadTracker

    try:
        return HeadTracker(HeadReference.load(path))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"[segmenter] head_reference {path!r}: {exc}") from None


def run(ctx: ServiceContext) -> None:
    import torch

    from services.segmenter.face_region import face_region
    from services.segmenter.guided_upsampling import upsampling_named
    from services.segmenter.model import DEFAULT_WEIGHTS_PATH, WeightsNotFoundError
    from services.segmenter.profiles import default_profiles_dir
    from services.segmenter.segment import Segmenter
    from services.segmenter.teaching import MaskRate, RecentFrames, TeachDesk, TeachSettings

    s: Settings = ctx.settings
    torch.set_num_threads(s.threads)
    if s.device == "cuda" and not torch.cuda.is_available():
        raise ConfigError("[segmenter] device = cuda, but torch sees no CUDA device: use auto or cpu")
    device = None if s.device == "auto" else torch.device(s.device)
    shipped = Path(s.weights) if s.weights else DEFAULT_WEIGHTS_PATH

    def load(weights: Path) -> Segmenter:
        return Segmenter.from_weights(weights, device=device, upsampling=upsampling_named(s.upsampling), outline=s.outline,
                                      box_margin=s.box_margin)

    try:
        segmenter = load(shipped)
    except WeightsNotFoundError as exc:
        raise ConfigError(str(exc)) from None
    tracker = open_head_tracker(s.head_reference)
    safety = ctx.config.section("safety", SafetySettings)
    head_centre = safety.head_centre  # the face is looked for there, or where the head was last seen
    recent = RecentFrames()
    desk = TeachDesk(Path(s.profiles_dir) if s.profiles_dir else default_profiles_dir(), shipped,
                     TeachSettings(minutes=s.teach_minutes, threads=s.teach_threads), ctx.log, recent.get, load)
    profile = None  # the person of ui/settings; the shipped weights until it is heard

    in_use = shipped

    def use_profile(name: str) -> None:
        nonlocal segmenter, profile, in_use
        weights = desk.profile(name).weights()
        try:
            segmenter, in_use = load(weights), weights
            ctx.log.info("profile %s: segmenting with %s", name, weights)
        except (OSError, RuntimeError, ValueError, KeyError, WeightsNotFoundError) as exc:
            segmenter, in_use = load(shipped), shipped
            desk.message = f"The weights of {name} could not be loaded ({exc}); using the shipped ones."
            ctx.log.error("%s", desk.message)
        profile = name

    inbox = ctx.bus.inbox("camera/rgbd", "ui/settings", "teach/request")
    out = ctx.bus.publisher("hair/mask")
    heads = ctx.bus.publisher("head/estimate") if tracker is not None else None
    teach_frames, teach_state = ctx.bus.publisher("teach/frame"), ctx.bus.publisher("teach/state")
    rate = MaskRate()
    min_gap = 1.0 / s.max_hz
    last = state_at = 0.0
    try:
        while ctx.running():
            got = inbox.get(timeout=0.1)
            now = time.monotonic()
            changed = False
            if got is not None and got.topic == "ui/settings":
                if got.message.profile != profile:
                    use_profile(got.message.profile)
                    changed = True
            elif got is not None and got.topic == "teach/request":
                replies, reload = desk.handle(got.message)
                for reply in replies:
                    teach_frames.put(reply)
                if reload is not None and reload == profile:
                    use_profile(reload)
                changed = True
            ended, picture = desk.poll()
            if picture is not None:
                teach_frames.put(picture)
            changed = changed or ended
            if profile is not None and (changed or now - state_at >= 1.0):
                teach_state.put(desk.state(profile, rate.hz(now), in_use))
                state_at = now
            if got is None or got.topic != "camera/rgbd" or now - last < min_gap:
                continue
            last = now
            frame = got.message
            result = segmenter.segment_frame(frame.rgb, frame.stamp_ns, frame.depth, frame.K, frame.depth_scale)
            probability = np.clip(result.probability * 255 + 0.5, 0, 255).astype(np.uint8)
            recent.add(frame, result.mask, probability)
            rate.tick(now)
            plane = result.plane
            depth_mm = frame.depth_mm()
            face = face_region(depth_mm, frame.K, frame.T_base_cam, FaceKeepOut.of_head(head_centre), result.mask)
            out.put(HairMask(
                frame_stamp_ns=frame.stamp_ns, frame_seq=frame.seq, mask=result.mask.astype(np.uint8),
                face=face.astype(np.uint8), face_ok=bool(np.any(depth_mm)),
                probability=probability,
                plane_ok=plane is not None,
                plane_point=plane.point if plane is not None else np.zeros(3),
                plane_normal=plane.normal if plane is not None else np.array([0.0, 0.0, -1.0]),
                infer_ms=result.timing.network_ms, refine_ms=result.timing.refine_ms + result.timing.plane_ms,
            ))
            if tracker is not None:  # after the mask: its latency is what the planner waits on
                started = time.thread_time()  # CPU time: what it costs a core, not the waits of a busy machine
                head = tracker.update(depth_mm, result.mask, frame.K, frame.T_base_cam)
                if head.ok and safety.follow_head:
                    head_centre = head.centre_m
                heads.put(HeadEstimate(frame_stamp_ns=frame.stamp_ns, frame_seq=frame.seq, ok=head.ok, centre_m=head.centre_m,
                                       motion=head.motion, matched=head.matched, rms_m=min(head.rms_m, 1.0), reason=head.reason,
                                       track_ms=(time.thread_time() - started) * 1e3))
    finally:
        desk.close()  # a training process does not outlive the service
