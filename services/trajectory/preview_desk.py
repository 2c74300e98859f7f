"""The trajectory service's logic, free of the bus: a path candidate in, a trajectory preview out.

The candidate names the frame it was planned on; that frame's depth and its mask's hair plane turn
the pixel path into comb poses, IK from the arm's latest reported joints, timing at the user's comb
speed, and the same validation the arm driver repeats. The ready configuration of the hair's side
is found when a mask arrives (`prepare`), before the click that needs it, and kept for later
clicks. The preview's expected force is the peak of `expected_force` along the stroke, on the
same frame. The preview carries a content hash: the arm moves only for a Decision naming that
exact id and hash.
"""

from __future__ import annotations

import time
import uuid
from dataclasses import replace

import numpy as np

from common.frame_history import FrameHistory, FrameUnavailable
from common.hair_plane import HairPlane
from common.jaco.limits import SafetyLimits
from common.jaco.safety_settings import SafetySettings
from common.messages import (
    ArmState,
    HairMask,
    HeadEstimate,
    PathCandidate,
    PathProbes,
    PathRegion,
    RgbdFrame,
    TrajectoryPreview,
    UserSettings,
    trajectory_hash,
)
from common.path_region import points_before
from services.trajectory.comb_poses import StrokeGeometry
from services.trajectory.depth_lookup import MissingDepthError
from services.trajectory.expected_force import expected_force
from services.trajectory.ready import ReadyCache
from services.trajectory.region_sweep import RegionSweep
from services.trajectory.stroke_plan import PlannerSettings, PlanProfile, StrokePlan, fallback_seeds, plan_stroke, timed_within


class PreviewDesk:
    def __init__(self, safety: SafetySettings, planner: PlannerSettings | None = None, history_s: float = 5.0):
        self.safety = safety
        self.planner = planner or PlannerSettings(geometry=StrokeGeometry(comb_depth_m=safety.comb_depth_m))
        self.history = FrameHistory(history_s)
        self.arm: ArmState | None = None
        self.user = UserSettings()
        self.ready = ReadyCache()
        self.last_profile: PlanProfile | None = None  # where the last preview's planning time went
        self.head: tuple[HeadEstimate, float] | None = None  # the latest head/estimate and when it came (s)
        self.sweep: RegionSweep | None = None  # the can-start region being swept
        self._region_sent: float | None = None  # when its region last went out; None: complete and sent

    def add_head(self, estimate: HeadEstimate, now_s: float) -> None:
        self.head = (estimate, now_s)

    def head_centre(self, now_s: float | None = None) -> tuple[np.ndarray | None, str]:
        """Where the head is for planning ([safety] follow_head) at `now_s` (monotonic s; default
        now), or (None, why)."""
        now_s = time.monotonic() if now_s is None else now_s
        estimate, arrived = self.head if self.head is not None else (None, 0.0)
        return self.safety.head_to_plan(estimate, now_s - arrived)

    def add_frame(self, frame: RgbdFrame) -> None:
        self.history.add_frame(frame)

    def add_mask(self, mask: HairMask) -> None:
        self.history.add_mask(mask)

    def prepare(self, mask: HairMask, now_s: float | None = None) -> bool:
        """Find the ready configuration for this mask's hair plane and the arm's joints now, unless
        known (~0.1-0.3 s once per side of the head and rest position). True if it searched."""
        if self.arm is None or self.arm.status in ("moving", "stopping") or not mask.plane_ok:
            return False
        try:
            frame = self.history.frame(mask.frame_seq)
        except FrameUnavailable:
            return False
        centre, _ = self.head_centre(now_s)
        if centre is None:
            return False
        settings, limits = self._settings(centre)
        outward = HairPlane(mask.plane_point, mask.plane_normal).in_base(np.asarray(frame.T_base_cam))[1]
        searched = self.ready.computed
        self.ready.configuration(outward, self.arm.q, limits, fallback_seeds(settings.fallback_seeds, settings.joints),
                                 settings.tool, settings.ik, settings.timing)
        return self.ready.computed > searched

    def _settings(self, head_centre: np.ndarray) -> tuple[PlannerSettings, SafetyLimits]:
        """The planner settings and limits at the user's comb speed, the head at `head_centre`."""
        limits = self.safety.limits(self.user.comb_speed_m_s, head_centre)
        return timed_within(self.planner, limits), limits

    def preview(self, c: PathCandidate, now_s: float | None = None) -> TrajectoryPreview:
        """The preview of what the arm would do along candidate `c`, or ok=False with the reason."""
        base = dict(frame_stamp_ns=c.frame_stamp_ns, frame_seq=c.frame_seq, trajectory_id=uuid.uuid4().hex[:12],
                    path_id=c.path_id, request_id=c.request_id)
        self.last_profile = None
        centre, why = self.head_centre(now_s)
        if centre is None:
            return _refusal(base, why)
        try:
            plan = self._plan(c, centre)
        except (FrameUnavailable, MissingDepthError, ValueError) as exc:
            return _refusal(base, str(exc))
        self.last_profile = plan.profile
        if not plan.ok:
            return _refusal(base, "the arm cannot comb this path: " + _plain_words(plan),
                            unreachable=[f"{r.index}: {r.failure.value}" for r in plan.ik.failures])
        t = plan.trajectory
        dt = 1.0 / self.planner.timing.control_rate_hz
        poses = np.ascontiguousarray(plan.comb.poses, dtype=np.float64)
        q = np.ascontiguousarray(t.q, dtype=np.float64)
        frame = self.history.frame(c.frame_seq)  # the frame the plan used
        force = expected_force(plan.comb.poses[plan.comb.stroke], frame.depth_mm(), frame.K, np.asarray(frame.T_base_cam))
        return TrajectoryPreview(**base, ok=True, reason=_cut_words(plan), content_hash=trajectory_hash(base["trajectory_id"], dt, q, poses), dt=dt, q=q,
                                 comb_poses=poses, duration_s=float(t.duration),
                                 peak_joint_speed=np.asarray(t.peak_joint_speed, float),
                                 peak_comb_speed=float(t.peak_comb_speed), expected_force_n=min(force.peak_n, 1000.0),
                                 head_centre_m=centre)

    def _plan(self, c: PathCandidate, head_centre: np.ndarray) -> StrokePlan:
        if not c.ok or len(c.points) < 2:
            raise ValueError(f"no path to follow: {c.reason or 'the path has fewer than 2 points'}")
        frame = self.history.frame(c.frame_seq)
        return self._plan_path(np.asarray(c.points, np.float64), frame, self.history.mask_for(frame), head_centre)

    def _plan_path(self, points: np.ndarray, frame: RgbdFrame, mask: HairMask, head_centre: np.ndarray,
                   probe: bool = False) -> StrokePlan:
        """`probe`: whether a stroke can start here, not which plan is fastest (the first that passes)."""
        if self.arm is None:
            raise ValueError("the arm has not reported its joints yet: is arm_jaco running?")
        if self.arm.status in ("moving", "stopping"):
            raise ValueError("the arm is still moving: wait for the current stroke to end")
        if points_before(mask.face != 0, points) < len(points):  # a path from anywhere: the planner ends its own before it
            raise ValueError("the path goes over the person's face: start higher on the hair, away from the face")
        if not mask.plane_ok:
            raise ValueError("too few hair pixels had depth to fit the hair plane: move the camera or the head")
        T_cam = np.asarray(frame.T_base_cam)
        plane = HairPlane(mask.plane_point, mask.plane_normal)
        settings, limits = self._settings(head_centre)
        if probe:
            settings = replace(settings, more_branches=0)
        return plan_stroke(points, frame.depth_mm(), frame.K, T_cam, plane, self.arm.q,
                           limits, settings, self.ready)


    def add_probes(self, probes: PathProbes) -> str:
        """Begin a sweep of the can-start region (region_sweep.py), replacing the one before; empty,
        or why it cannot begin (its frame or mask is no longer here)."""
        try:
            frame = self.history.frame(probes.frame_seq)
            self.sweep = RegionSweep(probes, frame, self.history.mask_for(frame), before=self.sweep)
        except FrameUnavailable as exc:
            return str(exc)
        self._region_sent = -1.0
        return ""

    def probing(self) -> bool:
        """Whether a sweep has probes left to try."""
        return self.sweep is not None and self.sweep.next() is not None

    def probe_step(self, now_s: float | None = None) -> bool:
        """Plan the sweep's next probe, as a click's path is planned, unless the sweep is complete,
        the arm is moving or has not reported, or there is no head to plan around; True if it did."""
        if self.sweep is None or (index := self.sweep.next()) is None:
            return False
        if self.arm is None or self.arm.status in ("moving", "stopping"):
            return False
        centre, _ = self.head_centre(now_s)
        if centre is None:
            return False
        began = time.process_time()
        try:
            plan = self._plan_path(self.sweep.paths[index], self.sweep.frame, self.sweep.mask, centre, probe=True)
            reason = "" if plan.ok else _plain_words(plan, counted=False)
        except (MissingDepthError, ValueError) as exc:
            reason = str(exc)
        self.sweep.record(index, reason, (time.process_time() - began) * 1e3)
        return True

    def region_due(self, now_s: float, every_s: float = 0.5) -> PathRegion | None:
        """The sweep's region, at most every `every_s` while it goes on and once when complete."""
        if self.sweep is None or self._region_sent is None:
            return None
        complete = self.sweep.next() is None
        if not complete and now_s - self._region_sent < every_s:
            return None
        self._region_sent = None if complete else now_s  # None: the complete one went
        return self.sweep.region()


# What each IK failure and limit violation means to the person watching (IKFailure / ViolationKind values).
_IK_WORDS = {"position_error": "out of the arm's reach", "orientation_error": "reachable only with the comb tilted",
             "joint_limit": "past a joint's limit", "joint_jump": "only by flipping the arm's wrist midway"}
_LIMIT_WORDS = {"workspace": "the arm would leave its safe box around the head",
                "head_keep_out": "the arm would pass too close to the head",
                "body_keep_out": "the arm would pass through the person's shoulders or chest",
                "skull_keep_out": "the comb would press into the head",
                "face_keep_out": "the comb would go over the face: start higher on the hair, away from the face",
                "duration": "the stroke would take too long", "start_state": "the arm is not where the stroke starts",
                "comb_speed": "the comb would move too fast", "joint_range": "a joint would pass its limit"}


def _plain_words(plan: StrokePlan, counted: bool = True) -> str:
    """Why the plan cannot run; `counted`: with how many comb poses fail and where (a preview's
    words), else the same words for every plan that fails the same way (the region's)."""
    failures = plan.ik.failures
    if failures:
        kinds: dict[str, int] = {}
        for r in failures:
            kinds[r.failure.value] = kinds.get(r.failure.value, 0) + 1
        worst = max(kinds, key=kinds.get)
        if not counted:
            return f"the comb poses are {_IK_WORDS.get(worst, worst)}"
        return (f"{len(failures)} of {len(plan.ik.reports)} comb poses are {_IK_WORDS.get(worst, worst)} "
                f"(first at pose {failures[0].index}); try a start point nearer the top of the head")
    kinds = sorted({v.kind.value for v in plan.violations})
    return "; ".join(_LIMIT_WORDS.get(k, f"{k} limit exceeded") for k in kinds)


def _cut_words(plan: StrokePlan) -> str:
    """What an ok preview of a cut stroke says (stroke_plan.plan_stroke): how much shorter, and why."""
    if plan.whole is None:
        return ""
    def length(points: np.ndarray) -> float:
        return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
    kept, whole = length(plan.comb.surface_points), length(plan.whole.comb.surface_points)
    return (f"a shorter stroke: {100 * kept:.0f} of the path's {100 * whole:.0f} cm, "
            f"as beyond that {_plain_words(plan.whole, counted=False)}")


def _refusal(base: dict, reason: str, unreachable: list[str] | None = None) -> TrajectoryPreview:
    return TrajectoryPreview(**base, ok=False, reason=reason, content_hash="", dt=0.01, q=np.zeros((0, 6)),
                             comb_poses=np.zeros((0, 4, 4)), duration_s=0.0, peak_joint_speed=np.zeros(6),
                             peak_comb_speed=0.0, unreachable=(unreachable or [])[:200])

