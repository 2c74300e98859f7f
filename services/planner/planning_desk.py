"""The planner service's logic, free of the bus: recent frames and masks in, path candidates out.

A request names the frame the user clicked on (or -1 for the latest) and is planned on that frame
with its mask (common.frame_history). Start points on the mask's face region are refused and paths end
before it (frame_planner.py). The orientation field of the newest frame is kept ready,
with the newest mask within the lag: what the page shows, the newest frame tinted with the latest
mask (refreshed at most `field_hz` times a second, 5). A request for a frame within
`reuse_field_s` of the one whose field is ready is planned on that one instead (the candidate names
it), so most requests only integrate a path: the field costs 15-25 ms a frame, a path well under
1 ms. The window is 0.5 s: the ready field's frame is up to 0.2 s older than the page's plus the
refresh's own time, and with 0.25 s 7 of 24 clicks computed a field of their own (a throwaway
script against `hairbot up`, 15 Dec). (Refreshing the newest frame that has a mask of its own
instead put the ready field behind by the segmenter's lag too: on a loaded machine, 3-5 frames at
5-7 frames/s, past the window, so most clicks built a field.) Over 0.5 s the simulated person's
head moves 3 mm (median; 95th percentile 4.5-6.4 mm, five sampled sways), so the start point moves
as much.

After a path is sent, refreshes wait until the trajectory service has answered it (`release`), at
most `hold_field_s`: that answer is what the person waits for, and on a 2-core machine a refresh
(20-27 ms of CPU) would take a core from it. The ready field stays: the hold is shorter than the
reuse window.
"""

from __future__ import annotations

import functools
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from common.frame_history import FrameHistory, FrameUnavailable
from common.messages import (
    HairMask,
    HairNeatness,
    PathCandidate,
    PathProbes,
    PathRegion,
    PathRequest,
    RgbdFrame,
    SessionRequest,
    SessionState,
)
from common.path_region import points_before
from services.planner.combing_session import CombingSession, SessionSettings
from services.planner.frame_planner import DEFAULT_MAX_STROKE_M, DEFAULT_PATH_PARAMS, DepthView, FramePlanner
from services.planner.hair_neatness import hair_neatness
from services.planner.plan_result import PlanError, PlanResult
from services.planner.row_strips import Scratch
from services.planner.start_region import RegionSettings, StartRegion


@dataclass(frozen=True)
class DeskSettings:
    history_s: float = 2.0  # frames older than this are stale
    field_hz: float = 5.0  # eager refresh of the latest frame's orientation field
    max_mask_lag_s: float = 0.5  # a mask computed this much before the frame still describes it
    max_stroke_m: float = DEFAULT_MAX_STROKE_M  # a stroke ends at this length on the hair
    reuse_field_s: float = 0.5  # plan on the frame whose field is ready if it is this close (0: never)
    hold_field_s: float = 0.3  # after a path is sent, no refresh until its trajectory answer, at most this long
    session: SessionSettings = SessionSettings()  # combing sessions (combing_session.py)
    region: RegionSettings = RegionSettings()  # the can-start region (start_region.py)



Ready = tuple[RgbdFrame, int, FramePlanner]  # a frame, its mask's frame seq, the planner of both


class PlanningDesk:
    def __init__(self, settings: DeskSettings = DeskSettings()):
        self.s = settings
        self.history = FrameHistory(settings.history_s, settings.max_mask_lag_s)
        self._planner: Ready | None = None
        self._scratch = Scratch()  # for fields built on a request, in the caller's thread
        self._refresh_scratch = Scratch()  # for refreshes, which may run in another thread
        self._last_refresh = 0.0
        self._held: tuple[str, float] | None = None  # (path_id, until): see the module docstring
        self._sessions: dict[str, CombingSession] = {}  # by session id, the most recently asked last
        self.region = StartRegion(settings.region)  # the can-start region (start_region.py)

    def add_frame(self, frame: RgbdFrame) -> None:
        self.history.add_frame(frame)

    def add_mask(self, mask: HairMask) -> None:
        self.history.add_mask(mask)

    def _build(self, frame: RgbdFrame, mask: HairMask, scratch: Scratch) -> Ready:
        depth = DepthView(frame.depth.astype(np.float32) * frame.depth_scale, frame.K, frame.T_base_cam)
        rgb, m = frame.rgb, mask.mask
        if m.shape != rgb.shape[:2]:
            raise PlanError("mask_size", f"mask {m.shape} does not match frame {rgb.shape[:2]}")
        return frame, mask.frame_seq, FramePlanner(rgb, m, depth, scratch=scratch, max_stroke_m=self.s.max_stroke_m,
                                                   face=mask.face)

    def _is_ready(self, frame: RgbdFrame, mask: HairMask) -> bool:
        return self._planner is not None and (self._planner[0].seq, self._planner[1]) == (frame.seq, mask.frame_seq)

    def _planner_for(self, frame: RgbdFrame, mask: HairMask) -> FramePlanner:
        if not self._is_ready(frame, mask):
            self._planner = self._build(frame, mask, self._scratch)
        return self._planner[2]

    def _planner_near(self, frame: RgbdFrame) -> tuple[RgbdFrame, FramePlanner]:
        """The frame to plan on and its planner: the one ready if it is close enough to `frame`."""
        ready = self._planner
        if ready is not None and abs(ready[0].stamp_ns - frame.stamp_ns) <= self.s.reuse_field_s * 1e9:
            return ready[0], ready[2]
        return frame, self._planner_for(frame, self.history.mask_for(frame))

    def refresh_job(self, now: float | None = None) -> Callable[[], Ready] | None:
        """If the latest frame's field is due, the work of building it: a call that touches none of
        this desk's state, so it may run in another thread while requests are answered; hand its
        result to `install`. None when not due or already ready."""
        now = time.monotonic() if now is None else now
        if self._held is not None and now < self._held[1]:
            return None
        if now - self._last_refresh < 1.0 / self.s.field_hz:
            return None
        self._last_refresh = now
        try:  # the frame the page shows, with the mask it shows on it
            frame = self.history.newest()
            mask = self.history.mask_for(frame)
        except FrameUnavailable:
            try:
                frame = self.history.frame(-1)
                mask = self.history.mask_for(frame)
            except FrameUnavailable:
                return None
        if self._is_ready(frame, mask):
            return None
        return functools.partial(self._build, frame, mask, self._refresh_scratch)

    def install(self, ready: Ready) -> None:
        """Make a refreshed field the ready one, unless a newer frame's is ready already."""
        if self._planner is None or ready[0].stamp_ns >= self._planner[0].stamp_ns:
            self._planner = ready

    def refresh(self, now: float | None = None) -> bool:
        """Compute the latest frame's orientation field here if due; returns whether it did."""
        job = self.refresh_job(now)
        if job is None:
            return False
        try:
            self.install(job())
        except PlanError:
            return False
        return True

    def release(self, path_id: str) -> None:
        """The trajectory service has answered path `path_id`: refreshes may go on."""
        if self._held is not None and self._held[0] == path_id:
            self._held = None

    def probes(self, now: float | None = None) -> PathProbes | None:
        """A new sweep of the can-start region on the frame whose field is ready, when one is due."""
        if self._planner is None or self._planner[2].depth is None:
            return None
        frame = self._planner[0]
        return self.region.probes(frame.stamp_ns, frame.seq, self._planner[2], time.monotonic() if now is None else now)

    def add_region(self, region: PathRegion, now: float | None = None) -> None:
        self.region.add(region, time.monotonic() if now is None else now)

    def answer(self, req: PathRequest, now: float | None = None) -> PathCandidate:
        """A candidate for `req`: a path, or ok=False with the reason in plain words. An ok one holds
        refreshes until `release(path_id)`, at most `hold_field_s` from `now`."""
        candidate = self._answer(req)
        if candidate.ok and self.s.hold_field_s > 0:
            self._held = candidate.path_id, (time.monotonic() if now is None else now) + self.s.hold_field_s
        return candidate

    def _answer(self, req: PathRequest) -> PathCandidate:
        began = time.perf_counter()
        frame_ref = dict(frame_stamp_ns=0, frame_seq=0)
        try:
            frame = self.history.frame(req.frame_seq)
            frame_ref = dict(frame_stamp_ns=frame.stamp_ns, frame_seq=frame.seq)
            frame, planner = self._planner_near(frame)
            frame_ref = dict(frame_stamp_ns=frame.stamp_ns, frame_seq=frame.seq)
            start = (req.x, req.y)
            if req.method == "image" and not req.flip:  # what the region speaks for
                try:
                    start = self.region.start(req.x, req.y)
                except PlanError as exc:
                    raise PlanError(exc.reason, f"{exc}; start inside the region marked on the camera view") from None
            params = replace(DEFAULT_PATH_PARAMS["straight"], straightness=req.straightness) if req.method == "straight" else None
            try:
                result = planner.plan(start, req.method, flip=req.flip, path_params=params)
            except PlanError as exc:
                if start == (req.x, req.y) or exc.reason != "start_outside_hair":
                    raise
                # The region's start, checked on an earlier frame, is off this frame's hair (the
                # head moved): the click's own pixel, which the person saw on the hair.
                start = (req.x, req.y)
                result = planner.plan(start, req.method, flip=req.flip, path_params=params)
            if start != (req.x, req.y):
                result = self._as_checked(planner, (req.x, req.y), start, result)
        except (FrameUnavailable, PlanError) as exc:
            return _refusal(req.request_id, req.method, frame_ref, exc, began)
        if start != (req.x, req.y):
            result = replace(result, params={**result.params, "picked_x": req.x, "picked_y": req.y})
        return _candidate(req.request_id, frame_ref, result, began)

    def _as_checked(self, planner: FramePlanner, picked: tuple[float, float], start: tuple[float, float],
                    result: PlanResult) -> PlanResult:
        """The path the can-start region checked from `start` (the yes cell of `picked`), in place
        of `result`, the one traced from there on the newest field: up to where it leaves this
        frame's hair or meets the face, while that keeps at least half of it (else `result`). The
        same start traced anew on a frame of the swaying head a few seconds on runs elsewhere, and
        fails where the checked path does not: of the clicks at the yes starts of the default
        scene 1-5 s later, 36/60 (left) and 114/123 (right) passed traced anew, 48/60 and 120/123
        along the checked path (`python -m studies.region_truth`, 25 Dec). The preview is still
        planned on the newest frame's depth, with every check."""
        checked = self.region.checked(*picked)
        if checked is None or not np.allclose(checked[0], start):
            return result
        px = np.round(checked).astype(int)
        h, w = planner.mask.shape
        usable = (px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)
        at = np.clip(px, 0, [w - 1, h - 1])
        usable &= planner.mask[at[:, 1], at[:, 0]]
        keep = len(checked) if usable.all() else int(np.argmin(usable))
        if planner.face is not None:  # as the trajectory service judges it: the way between points too
            keep = min(keep, points_before(planner.face, checked))
        if keep < max(2, len(checked) / 2):
            return result
        return replace(result, points=np.asarray(checked[:keep], np.float64), stop_reason="as_checked_by_the_region")

    def neatness(self) -> HairNeatness | None:
        """How neat the hair of the frame whose field is ready looks; None before the first field."""
        if self._planner is None:
            return None
        frame, _, planner = self._planner
        neat = hair_neatness(planner.orientation, planner.mask)
        return HairNeatness(frame_stamp_ns=frame.stamp_ns, frame_seq=frame.seq, score=_score(neat), cell_px=neat.cell_px,
                            cells=np.nan_to_num(neat.cells, nan=-1.0).astype(np.float32))

    def next_stroke(self, req: SessionRequest, now: float | None = None) -> tuple[PathCandidate, SessionState]:
        """A combing session's next stroke on the latest frame (combing_session.py), or its end
        (ok false, params error "session_ended"), and the session's state after it."""
        began = time.perf_counter()
        session = self._sessions.pop(req.session_id, None) or CombingSession(req.session_id, req.max_strokes, self.s.session)
        self._sessions[req.session_id] = session  # the newest last; the oldest is forgotten past MAX_SESSIONS
        while len(self._sessions) > MAX_SESSIONS:
            self._sessions.pop(next(iter(self._sessions)))
        frame_ref = dict(frame_stamp_ns=0, frame_seq=0)
        try:
            frame = self.history.frame(-1)
            frame, planner = self._planner_near(frame)
            frame_ref = dict(frame_stamp_ns=frame.stamp_ns, frame_seq=frame.seq)
        except (FrameUnavailable, PlanError) as exc:
            return _refusal(req.request_id, req.method, frame_ref, exc, began), _state(session, None)
        neat = hair_neatness(planner.orientation, planner.mask)
        session.begin(_score(neat))
        if req.last_path_id:
            session.record(req.last_path_id, req.last_outcome, _score(neat), planner.mask)
        if req.action == "end" and not session.ended:
            session.ended = "ended by the person"
        reason = session.end_reason(planner.mask)
        if not reason:
            checked = session.checked_picks(neat, planner.mask, *self.region.yes()) if req.method == "image" else []
            # The region's yes starts first, as checked; then the least neat cells, traced up the flow
            # (a yes start's stroke may be too short to be worth one on the latest frame).
            picks = [(p, False) for p in checked] + [(p, True) for p in session.picks(neat, planner.mask, planner.face)]
            for pick, trace_up in picks[: self.s.session.picks_per_request]:
                try:
                    start, result = self._session_stroke(planner, pick, req.method, trace_up=trace_up)
                except PlanError:
                    session.refused.append(pick)
                    continue
                candidate = _candidate(req.request_id, frame_ref, result, began)
                session.answered(candidate.path_id, result.points, _swath_px(planner, result.points, self.s.session.comb_width_m), pick)
                if self.s.hold_field_s > 0:
                    self._held = candidate.path_id, (time.monotonic() if now is None else now) + self.s.hold_field_s
                return candidate, _state(session, planner.mask, start)
            reason = "no start point is left on the hair in view that is not combed and that the arm could comb"
        session.ended = reason
        ended = PlanError("session_ended", f"the session has ended: {reason}: {session.summary(planner.mask)}")
        return _refusal(req.request_id, req.method, frame_ref, ended, began), _state(session, planner.mask)

    def _session_stroke(self, planner: FramePlanner, pick: tuple[float, float], method: str,
                        trace_up: bool = True) -> tuple[tuple[float, float], PlanResult]:
        """(start, path) of a session's stroke through `pick`: from half a stroke up the flow
        (combing_session.py), or from `pick` itself (`trace_up` false: a start the can-start region
        checked); PlanError when none, or when it is too short to be worth one."""
        start = pick
        if method != "mesh" and trace_up:  # the mesh path only goes down
            try:
                upstream = planner.plan(pick, method, flip=True).points
                start = float(upstream[len(upstream) // 2][0]), float(upstream[len(upstream) // 2][1])
            except PlanError:
                pass
        if method == "image":
            start = self.region.start(*start)
        result = planner.plan(start, method)
        if method == "image":
            result = self._as_checked(planner, start, start, result)
        least = self.s.session.min_stroke_share * self.s.max_stroke_m
        if (length := planner.length_m(result.points)) < least:  # NaN (no depth under it) passes
            raise PlanError("short_stroke", f"the stroke from {start} is {100 * length:.0f} cm long, under {100 * least:.0f} cm")
        return start, result


MAX_SESSIONS = 8  # sessions remembered at once (a page reloaded, a terminal client restarted)


def _score(neat) -> float:
    return float(neat.score) if np.isfinite(neat.score) else 0.0


def _swath_px(planner: FramePlanner, points: np.ndarray, width_m: float) -> int:
    """How wide the comb's swath is in pixels along a path: at the median depth under it."""
    if planner.depth is None:
        return SWATH_PX_WITHOUT_DEPTH
    h, w = planner.mask.shape
    cols, rows = np.clip(np.round(points).astype(int).T, [[0], [0]], [[w - 1], [h - 1]])
    z = planner.depth.depth_m[rows, cols]
    z = z[z > 0]
    return int(round(planner.depth.k[0, 0] * width_m / float(np.median(z)))) if len(z) else SWATH_PX_WITHOUT_DEPTH


SWATH_PX_WITHOUT_DEPTH = 30  # a 5 cm comb at ~0.9 m from the Kinect


def _state(session: CombingSession, hair: np.ndarray | None, start: tuple[float, float] | None = None) -> SessionState:
    summary = ""
    if session.ended:
        summary = session.ended if hair is None else f"{session.ended}: {session.summary(hair)}"
    return SessionState(session_id=session.session_id, strokes_done=session.strokes_done, refused=len(session.refused),
                        neatness=np.asarray(session.neatness, np.float32),
                        combed=0.0 if hair is None else session.combed_share(hair),
                        next_x=-1.0 if start is None else start[0], next_y=-1.0 if start is None else start[1],
                        ended=bool(session.ended), summary=summary)


def _refusal(request_id: str, method: str, frame_ref: dict, exc: FrameUnavailable | PlanError, began: float) -> PathCandidate:
    return PathCandidate(**frame_ref, request_id=request_id, path_id="", ok=False, reason=str(exc), method=method,
                         params={"error": exc.reason}, points=np.zeros((0, 2), np.float32),
                         compute_ms=(time.perf_counter() - began) * 1e3)


def _candidate(request_id: str, frame_ref: dict, result, began: float) -> PathCandidate:
    return PathCandidate(**frame_ref, request_id=request_id, path_id=uuid.uuid4().hex[:12], ok=True, method=result.method,
                         params=_scalars(result.params), points=result.points.astype(np.float32),
                         stop_reason=result.stop_reason, compute_ms=(time.perf_counter() - began) * 1e3)


def _scalars(params: dict) -> dict[str, float | str | bool]:
    return {k: (v if isinstance(v, (bool, str)) else float(v)) for k, v in params.items() if v is not None}
