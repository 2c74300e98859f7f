"""trajectory: turns a path candidate into comb poses and a timed joint trajectory, the preview
the user accepts or rejects (arm/trajectory), and in its idle time tries the planner's probes for
the can-start region (path/probes -> path/region)."""

from __future__ import annotations

import time
from dataclasses import dataclass

from common.jaco.safety_settings import SafetySettings
from common.runtime import ServiceContext, queued_ns
from common.wire import spec
from services.trajectory.preview_desk import PreviewDesk

# Every mask of the last ~0.5 s (15-25 Hz) waits while a probe is planned (0.05-0.5 s): a path names
# the frame the planner used, and its plan needs that frame's mask (face region, hair plane).
MASKS_KEPT = 12


@dataclass(kw_only=True)
class Settings:
    """[trajectory]: previews (the limits themselves are in [safety], shared with the arm driver)."""

    history_s: float = spec(5.0, lo=0.5, hi=60, doc="a candidate may name a frame up to this old")


def run(ctx: ServiceContext) -> None:
    desk = PreviewDesk(ctx.config.section("safety", SafetySettings), history_s=ctx.settings.history_s)
    inbox = ctx.bus.inbox("path/candidate", *STREAMS, "ui/settings", "arm/decision", "path/probes", keep={"hair/mask": MASKS_KEPT})
    out, regions = ctx.bus.publisher("arm/trajectory"), ctx.bus.publisher("path/region")
    wait = 0.1
    while ctx.running():
        got = inbox.get(timeout=wait)
        if got is None:  # nothing waits, not even a stream: the can-start region's next probe (a path waits for one plan at most)
            wait = 0.0 if desk.probe_step() else 0.1  # none while the arm moves: wait for messages
            if (region := desk.region_due(time.monotonic())) is not None:
                regions.put(region)
                if region.complete:
                    ctx.log.info("can-start region of frame %d: %d of %d starts ok, %.0f ms of plans", region.frame_seq,
                                 int((region.state == 1).sum()), len(region.state), region.plan_ms)
            continue
        wait = 0.0 if desk.probing() else 0.1  # frames, masks and arm states are all taken before each probe
        msg = got.message
        if got.topic in STREAMS:
            _take(ctx, desk, got.topic, msg)
        elif got.topic == "path/probes":
            if why := desk.add_probes(msg):
                ctx.log.info("probes %s not tried: %s", msg.probe_id, why)
        elif got.topic == "ui/settings":
            desk.user = msg
        elif got.topic == "arm/decision":
            if not msg.accept:
                ctx.log.info("preview %s rejected by %s", msg.trajectory_id, msg.source or "the user")
        elif msg.ok:
            # Commands are served before streams: the frame and mask the path was planned on may
            # still wait behind it (they came while a probe was planned).
            for topic in STREAMS:
                for waiting in inbox.drain(topic):
                    _take(ctx, desk, topic, waiting)
            began, queued = time.perf_counter(), queued_ns()
            preview = desk.preview(msg, time.monotonic())
            out.put(preview)
            if desk.last_profile is not None:  # where the time went: `hairbot bench ui` reads these lines
                ctx.log.info("path %s: answered in %.0f ms (waited for a core %.0f ms), plan %s", msg.path_id,
                             (time.perf_counter() - began) * 1e3, (queued_ns() - queued) / 1e6, desk.last_profile.summary())
            if not preview.ok:
                ctx.log.info("path %s: %s", msg.path_id, preview.reason)


STREAMS = ("camera/rgbd", "hair/mask", "head/estimate", "arm/state")


def _take(ctx: ServiceContext, desk: PreviewDesk, topic: str, msg) -> None:
    """A stream's message into the desk."""
    if topic == "camera/rgbd":
        desk.add_frame(msg)
    elif topic == "hair/mask":
        desk.add_mask(msg)
        began = time.perf_counter()
        if desk.prepare(msg, time.monotonic()):  # before the click that needs it
            ctx.log.info("ready configuration for frame %d's hair plane: %.0f ms", msg.frame_seq, (time.perf_counter() - began) * 1e3)
    elif topic == "head/estimate":
        desk.add_head(msg, time.monotonic())
    elif topic == "arm/state":
        desk.arm = msg
