"""planner: turns a start point into a path along the hair's orientation field (path/candidate),
picks the start points of combing sessions (session/request -> session/state), says how neat
the hair looks (hair/neatness) and sends the start points the can-start region tries (path/probes)."""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass

from common.bus import Publisher, Received
from common.runtime import ServiceContext
from common.wire import spec
from services.planner.frame_planner import DEFAULT_MAX_STROKE_M
from services.planner.plan_result import PlanError
from services.planner.planning_desk import DeskSettings, PlanningDesk
from services.planner.start_region import RegionSettings


@dataclass(kw_only=True)
class Settings:
    """[planner]: how long frames are kept, how often the orientation field is refreshed, the can-start region's probes."""

    history_s: float = spec(2.0, lo=0.1, hi=30, doc="a request may name a frame up to this old")
    field_hz: float = spec(5.0, lo=0.1, hi=30, doc="the latest frame's orientation field is refreshed at most this often")
    max_mask_lag_s: float = spec(0.5, lo=0, hi=5, doc="a mask this much older than the frame still describes it")
    reuse_field_s: float = spec(0.5, lo=0, hi=1, doc="a click on a frame this close to the one whose field is ready is planned on that one")
    hold_field_s: float = spec(0.3, lo=0, hi=1, doc="after a path is sent, the field refresh waits for its trajectory answer, at most this long")
    max_stroke_m: float = spec(DEFAULT_MAX_STROKE_M, lo=0.02, hi=1.0, doc="a stroke ends at this length on the hair")
    region_cell_px: int = spec(20, lo=4, hi=160, doc="the can-start region tries one start point per cell this wide (path/probes)")
    region_every_s: float = spec(2.0, lo=0.1, hi=600, doc="a new sweep of the region at most this often, once the last is complete")


def run(ctx: ServiceContext) -> None:
    s: Settings = ctx.settings
    desk = PlanningDesk(DeskSettings(s.history_s, s.field_hz, s.max_mask_lag_s, s.max_stroke_m, s.reuse_field_s, s.hold_field_s,
                                     region=RegionSettings(cell_px=s.region_cell_px, every_s=s.region_every_s)))
    inbox = ctx.bus.inbox("camera/rgbd", "hair/mask", "path/request", "session/request", "arm/trajectory", "path/region")
    ctx.bus.serve_queries("path/request", inbox)
    ctx.bus.serve_queries("session/request", inbox)
    out = Outlets(ctx.bus.publisher("path/candidate"), ctx.bus.publisher("session/state"), ctx.bus.publisher("hair/neatness"),
                  ctx.bus.publisher("path/probes"))
    # The field is refreshed in a thread of its own, so a request never waits for one (15-25 ms);
    # only this thread touches the desk, and takes each finished field from the thread.
    with ThreadPoolExecutor(1, thread_name_prefix="field") as fields:
        building: Future | None = None
        while ctx.running():
            got = inbox.get(timeout=0.05)
            if got is not None:
                _handle(ctx, desk, got, out)
            if building is not None and building.done():
                try:
                    desk.install(building.result())
                    if (neatness := desk.neatness()) is not None:
                        out.neatness.put(neatness)
                except PlanError as exc:
                    ctx.log.debug("no field for the latest frame: %s", exc)
                building = None
            if building is None and (job := desk.refresh_job()) is not None:  # rate-limited
                building = fields.submit(job)
            if not inbox.commands_waiting() and (probes := desk.probes()) is not None:  # a new sweep of the can-start region
                out.probes.put(probes)


@dataclass(frozen=True)
class Outlets:
    candidates: Publisher
    sessions: Publisher
    neatness: Publisher
    probes: Publisher


def _handle(ctx: ServiceContext, desk: PlanningDesk, got: Received, out: Outlets) -> None:
    if got.topic == "camera/rgbd":
        desk.add_frame(got.message)
        return
    if got.topic == "hair/mask":
        desk.add_mask(got.message)
        return
    if got.topic == "path/region":
        desk.add_region(got.message)
        return
    if got.topic == "arm/trajectory":
        desk.release(got.message.path_id)
        return
    if got.topic == "session/request":
        candidate, state = desk.next_stroke(got.message)
        out.sessions.put(state)
    else:
        candidate = desk.answer(got.message)
    out.candidates.put(candidate)
    if got.query is not None:
        ctx.bus.reply(got.query, candidate)
    if not candidate.ok:
        ctx.log.info("request %s: %s", got.message.request_id, candidate.reason)
