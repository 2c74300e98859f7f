"""The arm driver: the safety layer between the bus and the arm, one `step` per control cycle.

The service loop (main.py) feeds it what arrived (previews, decisions, stops, heartbeats, user
settings) and calls `step` at the control rate; the driver reads the arm, decides, commands one
joint target, and returns the arm's state and any events. Nothing here knows about Zenoh, and time
is whatever monotonic clock the caller passes (s), so tests drive it cycle by cycle.

What it guarantees:
- nothing moves until a Decision names exactly a held preview (`preview_gate.py`), the arm is free,
  and the trajectory passes the driver's own check from the arm's current joints
  (`trajectory_check.py`); otherwise an ArmEvent "rejected" says why;
- a run streams the preview's joint samples, one per cycle, sample 0 first; with force yield on
  (experimental, off by default: `force_yield.py`) the comb gives way along its teeth while the
  force is above half the limit, and comes back to the plan once it has dropped;
- a stop (any `arm/stop`) or heartbeat silence starts the stop ramp (`stop_ramp.py`) on the very
  next command; a force above the limit, while running or while stopping for any reason, makes the
  comb give way out of the hair from the very next command (`give_way.py`), following a head that
  keeps coming, before the arm ramps to rest. Every stop ends with an ArmEvent "stopped" and its
  reason, and is logged; completion gives "done". A backend error gives "fault", after which the
  driver refuses to move.

Status: idle -> moving -> (done) idle, or moving -> stopping -> stopped; "stopped" allows a new run.
The user's force limit and comb speed (`ui/settings`) take effect on the next accepted run.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace

import numpy as np

from common.comb import FORCE_HARD_CAP_N
from common.errors import HardwareUnavailable
from common.jaco import model as jm
from common.jaco.limits import SafetyLimits, pose_violations
from common.jaco.safety_settings import SafetySettings
from common.jaco.timing import TimingSettings
from common.messages import (
    ArmEvent,
    ArmState,
    Decision,
    HeadEstimate,
    Heartbeat,
    SimStroke,
    Stop,
    TrajectoryPreview,
    UserSettings,
)
from services.arm_jaco.backend import ArmBackend, JointReading
from services.arm_jaco.force_yield import ForceYield, YieldSettings
from services.arm_jaco.give_way import GiveWay, GiveWaySettings
from services.arm_jaco.head_motion import HeadMotion, HeadMotionSettings
from services.arm_jaco.preview_gate import PreviewGate, Refused
from services.arm_jaco.stop_ramp import stop_ramp
from services.arm_jaco.stroke_shift import StrokeShift, shifted_joints
from services.arm_jaco.trajectory_check import check_trajectory
from services.arm_jaco.watchdog import HeartbeatWatchdog

# Damped least squares for the yield's small Cartesian moves, and the share of each joint's
# speed limit the yield may use: near a singular pose a small move of the comb needs large joint
# motions, and those (then carried on by a stop ramp) once swung the comb 2.5 cm into the head.
_YIELD_DAMPING = 0.03
_YIELD_SPEED_SHARE = 0.25
# A yielded command keeps the planned comb's orientation and its line along the teeth to within
# these, or it is dropped: near a singular pose the damped solution turns the comb instead of
# backing it out (the sway study's 96 N stop).
_YIELD_MAX_TURN_RAD = np.radians(1.0)
_YIELD_MAX_SIDEWAYS_M = 0.002
# An accept may overtake its own preview on the way here (the preview is large and comes from
# another publisher): it waits this long for the preview before it is refused.
DECISION_WAIT_S = 1.0
CONTROL_RATE_HZ = 100.0  # the rate the trajectory service samples at (TimingSettings.control_rate_hz)


@dataclass(frozen=True, kw_only=True)
class DriverSettings:
    safety: SafetySettings = field(default_factory=SafetySettings)
    force_limit_n: float = 5.0  # until the user sets theirs
    heartbeat_timeout_s: float = 0.5
    max_preview_age_s: float = 60.0
    give_way: GiveWaySettings = field(default_factory=GiveWaySettings)
    force_yield: YieldSettings = field(default_factory=YieldSettings)
    control_rate_hz: float = CONTROL_RATE_HZ
    tool: jm.Tool = field(default_factory=jm.comb_tool)
    joints: jm.JointLimits = field(default_factory=jm.JointLimits)

    def __post_init__(self) -> None:
        if not 0 < self.force_limit_n <= FORCE_HARD_CAP_N:
            raise ValueError(f"the force limit must be in (0, {FORCE_HARD_CAP_N}] N, got {self.force_limit_n}")


@dataclass
class Cycle:
    """What one control cycle produced: the state to publish, events, and a stroke for the sim world."""

    state: ArmState
    events: list[ArmEvent]
    stroke: SimStroke | None = None


@dataclass
class _Run:
    preview: TrajectoryPreview
    force_limit_n: float
    force_yield: ForceYield
    k: int = -1  # the sample commanded last
    planned_prev: np.ndarray | None = None  # the last planned (unyielded) target
    achieved_m: float = 0.0  # yield achieved over the run (what arm/state reports)
    peak_achieved_m: float = 0.0
    gave_way_in_vain: bool = False  # a give-way that ended with the force still high: not again
    head_centre: np.ndarray | None = None  # where the head was when the run was accepted (base frame)
    shift: StrokeShift | None = None  # follow_head: the rest of the stroke follows a head that moved a little
    peak_shift_m: float = 0.0
    shift_dq: np.ndarray = field(default_factory=lambda: np.zeros(jm.N_JOINTS))  # the joints' shift last cycle


class ArmDriver:
    def __init__(self, backend: ArmBackend, settings: DriverSettings, log: logging.Logger | None = None) -> None:
        self.backend, self.settings = backend, settings
        self.log = log or logging.getLogger("hairbot.arm_jaco")
        self.dt = 1.0 / settings.control_rate_hz
        self.gate = PreviewGate(settings.max_preview_age_s)
        self.watchdog = HeartbeatWatchdog(settings.heartbeat_timeout_s)
        self.user: UserSettings | None = None
        self.status, self.stop_reason, self.progress = "idle", "", 0.0
        self.reading: JointReading = backend.read()
        self._q_cmd, self._v_cmd = self.reading.q.copy(), np.zeros(jm.N_JOINTS)
        self._run: _Run | None = None
        self._queue, self._queued = np.empty((0, jm.N_JOINTS)), 0  # stop targets and how many were played
        self._give_way: GiveWay | None = None  # giving way out of the hair, while stopping
        # A stop brakes as hard as the arm itself may (jm.arm_capability: 3x the planned accelerations,
        # as giving way does): from the comb speed within 0.06 s, not the 0.17 s of planned motion.
        self._stop_deceleration = jm.arm_capability(settings.joints).acceleration
        self._ending: tuple[str, str] | None = None  # the run ends with this event after this cycle's command
        self._events: list[ArmEvent] = []
        self._stroke: SimStroke | None = None
        self._waiting: tuple[Decision, float] | None = None  # an accept whose preview has not arrived
        self._head: tuple[HeadEstimate, float] | None = None  # the latest head/estimate and when it came
        self._head_motion = HeadMotion(HeadMotionSettings(lead_s=settings.safety.head_lead_s))

    # ---- inputs, between cycles ----

    def preview(self, preview: TrajectoryPreview, now_s: float) -> None:
        self.gate.offer(preview, now_s)
        if self._waiting is not None and self._waiting[0].trajectory_id == preview.trajectory_id:
            decision, self._waiting = self._waiting[0], None
            self.decide(decision, now_s)

    def head(self, estimate: HeadEstimate, now_s: float) -> None:
        self._head = (estimate, now_s)
        self._head_motion.add(estimate.frame_stamp_ns * 1e-9, estimate.centre_m if estimate.ok else None)

    def head_centre(self, now_s: float) -> tuple[np.ndarray | None, str]:
        """Where the head is to check against ([safety] follow_head), or (None, why)."""
        estimate, arrived = self._head if self._head is not None else (None, 0.0)
        return self.settings.safety.head_to_plan(estimate, now_s - arrived)

    def head_now(self, now_s: float) -> tuple[np.ndarray | None, str]:
        """`head_centre` where the head has moved on to since its frame was taken (head_motion.py)."""
        centre, why = self.head_centre(now_s)
        if centre is None or self._head is None:
            return centre, why
        return self._head_motion.ahead(centre, now_s - self._head[1]), ""

    def user_settings(self, settings: UserSettings) -> None:
        self.user = settings

    def heartbeat(self, heartbeat: Heartbeat, now_s: float) -> None:
        self.watchdog.beat(heartbeat, now_s)

    def decide(self, decision: Decision, now_s: float, waited: bool = False) -> None:
        if not decision.accept:
            self.gate.forget(decision.trajectory_id)
            self.log.info("trajectory %s rejected by %s", decision.trajectory_id, decision.source or "the user")
            return
        if not waited and not self.gate.holds(decision.trajectory_id):
            self._waiting = (decision, now_s)  # refused in `step` if its preview does not come
            return
        try:
            if self.status in ("moving", "stopping"):
                raise Refused(f"the arm is busy with trajectory {self._run.preview.trajectory_id if self._run else '?'}")
            if self.status == "fault":
                raise Refused(f"the arm is in fault ({self.stop_reason}): restart arm_jaco")
            preview = self.gate.open(decision, now_s)
            centre, why = self.head_centre(now_s)
            if centre is None:
                raise Refused(why)
            moved = float(np.linalg.norm(preview.head_centre_m - centre))
            if self.settings.safety.follow_head and moved > self.settings.safety.head_moved_m:
                raise Refused(f"the head moved {moved * 100:.1f} cm since this stroke was planned: plan it again")
            problems = check_trajectory(preview, self.reading.q, self.limits(centre), self.settings.tool)
            if problems:
                raise Refused("; ".join(problems))
        except Refused as exc:
            self.log.info("refused trajectory %s: %s", decision.trajectory_id, exc)
            self._event(decision.trajectory_id, "rejected", str(exc))
            return
        try:
            self.backend.start_stroke()
        except HardwareUnavailable as exc:
            self._fault(str(exc))
            return
        force_limit = self.next_force_limit()
        safety = self.settings.safety
        shift = (StrokeShift(safety.shift_stroke_from_m)
                 if safety.follow_head and safety.shift_stroke_from_m < safety.head_moved_m else None)
        self._run = _Run(preview, force_limit, ForceYield(self.settings.force_yield, force_limit, self.dt),
                         planned_prev=self._q_cmd.copy(), head_centre=centre, shift=shift)
        self.status, self.stop_reason, self.progress = "moving", "", 0.0
        self.watchdog.arm(preview.trajectory_id, now_s)
        self.log.info("running %s (%.1f s, accepted by %s, force limit %.1f N)", preview.trajectory_id,
                      preview.duration_s, decision.source or "?", force_limit)
        self._event(preview.trajectory_id, "started", f"accepted by {decision.source or 'an unnamed sender'}")

    def stop(self, stop: Stop) -> None:
        self._waiting = None  # a stop also cancels an accept still waiting for its preview
        why = f"stop from {stop.source or 'an unnamed sender'}" + (f": {stop.reason}" if stop.reason else "")
        if self.status in ("moving", "stopping"):
            self._begin_stop(why if self.status == "moving" else f"{self.stop_reason}; then {why}")
        else:
            self.log.warning("%s (the arm was not moving)", why)
            self._event("", "stopped", f"{why} (the arm was not moving)")

    def limits(self, head_centre: np.ndarray | None = None) -> SafetyLimits:
        """The limits a run accepted now is checked against (the user's comb speed), the head at
        `head_centre` (default: the run's, else the configured one)."""
        speed = self.user.comb_speed_m_s if self.user else TimingSettings().comb_speed_m_s
        if head_centre is None and self._run is not None:
            head_centre = self._run.head_centre
        return replace(self.settings.safety.limits(speed, head_centre), joints=self.settings.joints,
                       control_rate_hz=self.settings.control_rate_hz)

    # ---- the control cycle ----

    def step(self, now_s: float) -> Cycle:
        if self._waiting is not None and now_s - self._waiting[1] > DECISION_WAIT_S:
            decision, self._waiting = self._waiting[0], None
            self.decide(decision, now_s, waited=True)
        if self.status != "fault":
            try:
                self.reading = self.backend.read()
                if self.status == "moving":
                    self._watch(now_s)
                elif self.status == "stopping":
                    self._watch_stopping()
                self._command(self._next_target())
                if self._ending is not None:  # after the last command, so the stroke includes it
                    self._finish(*self._ending)
            except HardwareUnavailable as exc:
                self._fault(str(exc))
        events, self._events = self._events, []
        stroke, self._stroke = self._stroke, None
        return Cycle(self._state(), events, stroke)

    def _watch(self, now_s: float) -> None:
        run, force = self._run, self.reading.force_n
        run.force_yield.update(force)
        if force > run.force_limit_n:
            self._begin_give_way(f"force {force:.1f} N over the {run.force_limit_n:.1f} N limit")
        elif self.watchdog.expired(now_s):
            self._begin_stop(f"no heartbeat for {self.watchdog.silence_s(now_s):.2f} s "
                             f"(limit {self.watchdog.timeout_s:.2f} s)")
        elif self.settings.safety.follow_head:
            centre, why = self.head_now(now_s)
            if centre is None:  # the comb is in the hair of a head no longer seen: out of it
                self._begin_give_way(f"lost the head: {why}")
            elif (moved := float(np.linalg.norm(centre - run.head_centre))) > self.settings.safety.head_moved_m:
                self._begin_give_way(f"the head moved {moved * 100:.1f} cm since the stroke was planned")
            elif run.shift is not None:
                run.shift.advance(centre - run.head_centre, self.dt)

    def _watch_stopping(self) -> None:
        """While stopping, a force that rises over the limit (a head moving into the comb) makes
        the comb give way too, whatever the stop was for."""
        force = self.reading.force_n
        if self._give_way is None and not self._run.gave_way_in_vain and force > self._run.force_limit_n:
            self._begin_give_way(f"{self.stop_reason}; then force {force:.1f} N over the {self._run.force_limit_n:.1f} N limit")

    def _next_target(self) -> np.ndarray:
        run = self._run
        if self.status == "moving":
            run.k += 1
            last = len(run.preview.q) - 1
            self.progress = run.k / last if last else 1.0
            planned, problem = self._shifted(run.preview.q[run.k])
            if problem:
                self._begin_give_way(f"the stroke could not follow the head ({problem})")
                return self._next_target()
            target = self._yielded(planned)
            if run.k == last:
                self._ending = ("done", "")
            return target
        if self.status == "stopping":
            if self._give_way is not None:
                target = self._give_way.step(self._q_cmd, self._v_cmd, self.reading.force_n)
                if target is not None:
                    return target
                self._end_give_way()
            if self._queued < len(self._queue):
                self._queued += 1
                return self._queue[self._queued - 1]
            self._ending = ("stopped", self.stop_reason)
        return self._q_cmd  # hold

    def _shifted(self, planned: np.ndarray) -> tuple[np.ndarray, str]:
        """The planned sample moved with the head (stroke_shift.py), checked against the limits
        around the moved head and the joints' speeds from the last command; (sample, problem)."""
        run = self._run
        if run.shift is None or not np.any(run.shift.applied):
            return planned, ""
        tool, limits = self.settings.tool, self.limits(run.head_centre + run.shift.applied)
        # The planned comb where it is to the moved head as it was to the planned one: how near the head.
        near = float(limits.speed_zone.nearness(jm.forward_kinematics(planned, tool)[:3, 3] + run.shift.applied))
        offset = run.shift.applied * near
        run.peak_shift_m = max(run.peak_shift_m, float(np.linalg.norm(offset)))
        q = shifted_joints(planned, offset, tool)
        speed = np.abs(q - self._q_cmd) / self.dt
        if np.any(speed > self.settings.joints.velocity):
            # A joint near its speed limit on the plan: keep the last cycle's joint offset (the
            # plan's own joint speeds) this cycle rather than change the shift.
            q = planned + run.shift_dq
            speed = np.abs(q - self._q_cmd) / self.dt
            if np.any(speed > self.settings.joints.velocity * (1.0 + 1e-6)):
                joint = int(np.argmax(speed / self.settings.joints.velocity))
                return q, f"joint {joint + 1} would move at {speed[joint]:.2f} rad/s, over its limit"
        problems = pose_violations(q[None], tool, limits)
        if problems:
            return q, str(problems[0])
        run.shift_dq = q - planned
        return q, ""

    def _yielded(self, planned: np.ndarray) -> np.ndarray:
        """The next command: the planned step taken from the last command, plus this cycle's
        change of the yield offset as a small move of the comb along its teeth (damped least
        squares at that pose, scaled down as a whole to keep every joint within its speed limit,
        and dropped if it would leave a joint's range, not move the comb the asked way, or turn
        the comb or push it across its teeth's line beyond 1 deg / 2 mm off the plan).
        `yield_m` counts what was achieved."""
        run = self._run
        step_planned = planned - run.planned_prev
        run.planned_prev = np.array(planned, dtype=np.float64)
        change = run.force_yield.offset_m - run.achieved_m
        if run.achieved_m == 0.0 and change <= 0.0:
            return planned  # never yielded (or all given back): exactly the plan
        base = self._q_cmd + step_planned
        if change == 0.0:
            return base
        tool, joints = self.settings.tool, self.settings.joints
        J, pose = jm.jacobian(base, tool)
        twist = np.concatenate([-change * pose[:3, 2], np.zeros(3)])
        dq = J.T @ np.linalg.solve(J @ J.T + _YIELD_DAMPING**2 * np.eye(6), twist)
        # Scale the correction as a whole (a joint-by-joint clip would turn the comb) so that no
        # joint steps faster than its limit or leaves its range.
        room = np.minimum(joints.velocity * self.dt - np.abs(step_planned), _YIELD_SPEED_SHARE * joints.velocity * self.dt)
        scale = min(1.0, float(np.min(np.where(np.abs(dq) > 1e-12, np.maximum(room, 0.0) / np.maximum(np.abs(dq), 1e-12), np.inf))))
        q = base + scale * dq
        if np.any(q < joints.lower) or np.any(q > joints.upper):
            return base
        reached = jm.forward_kinematics(q, tool)
        achieved = float((pose[:3, 3] - reached[:3, 3]) @ pose[:3, 2])
        if achieved * change <= 0.0:  # it would not move the comb the way the yield asks
            return base
        plan = jm.forward_kinematics(planned, tool)
        turn, sideways = _off_plan(reached, plan)
        if turn > _YIELD_MAX_TURN_RAD or sideways > _YIELD_MAX_SIDEWAYS_M:
            return base  # it would turn the comb or push it across its teeth's line
        run.achieved_m = max(run.achieved_m + achieved, 0.0)
        run.peak_achieved_m = max(run.peak_achieved_m, run.achieved_m)
        return q

    def _command(self, q: np.ndarray) -> None:
        v = (q - self._q_cmd) / self.dt
        self.backend.command(q, v)
        self._q_cmd, self._v_cmd = np.array(q, dtype=np.float64), v

    def _begin_stop(self, reason: str) -> None:
        self._queue, self._queued = stop_ramp(self._q_cmd, self._v_cmd, self._stop_deceleration, self.dt), 0
        self._give_way = None
        self.status, self.stop_reason = "stopping", reason
        self.watchdog.disarm()
        self.log.warning("stopping %s: %s", self._run.preview.trajectory_id, reason)

    def _begin_give_way(self, reason: str) -> None:
        """From this cycle on the comb gives way out of the hair (give_way.py), then ramps to rest."""
        run, s = self._run, self.settings
        self._queue, self._queued = np.empty((0, jm.N_JOINTS)), 0
        self._give_way = GiveWay(s.give_way, self._q_cmd, s.tool, self.limits(), run.force_limit_n,
                                 run.head_centre if run.head_centre is not None else s.safety.head_centre, self.dt)
        self.status, self.stop_reason = "stopping", reason
        self.watchdog.disarm()
        self.log.warning("stopping %s: %s; giving way", run.preview.trajectory_id, reason)

    def _end_give_way(self) -> None:
        """Given way far enough (or as far as the arm may): ramp to rest from the motion it has."""
        give_way, self._give_way = self._give_way, None
        self._run.gave_way_in_vain = bool(give_way.problem)
        self.stop_reason += f"; gave way {give_way.moved_m(self._q_cmd) * 100:.1f} cm" + (
            f" ({give_way.problem})" if give_way.problem else "")
        self._queue, self._queued = stop_ramp(self._q_cmd, self._v_cmd, self._stop_deceleration, self.dt), 0

    def _finish(self, event: str, reason: str) -> None:
        run, self._run, self._ending = self._run, None, None
        self.watchdog.disarm()
        self.status = "idle" if event == "done" else "stopped"
        executed = self.backend.end_stroke()
        if executed is not None:
            self._stroke = SimStroke(trajectory_id=run.preview.trajectory_id, poses=executed.poses,
                                     times_s=executed.times_s, width_m=executed.width_m, depth_m=executed.depth_m)
        yielded_mm = run.peak_achieved_m * 1000
        if run.peak_shift_m >= 0.0005:
            reason += ("; " if reason else "") + f"the stroke followed the head by up to {run.peak_shift_m * 1000:.0f} mm"
        if yielded_mm >= 0.5:
            reason += ("; " if reason else "") + f"the comb gave way up to {yielded_mm:.0f} mm to keep the force down"
        if event == "done":
            self.log.info("trajectory %s done", run.preview.trajectory_id)
        else:
            self.log.warning("trajectory %s stopped: %s", run.preview.trajectory_id, reason)
        self._event(run.preview.trajectory_id, event, reason)

    def _fault(self, reason: str) -> None:
        self.log.error("arm fault: %s", reason)
        trajectory_id = self._run.preview.trajectory_id if self._run else ""
        self._run, self._ending, self.status, self.stop_reason = None, None, "fault", reason
        self.watchdog.disarm()
        self._event(trajectory_id, "fault", reason)

    def _event(self, trajectory_id: str, event: str, reason: str) -> None:
        self._events.append(ArmEvent(trajectory_id=trajectory_id, event=event, reason=reason[:4000]))

    def _state(self) -> ArmState:
        r = self.reading
        return ArmState(backend=self.backend.name, q=r.q, dq=r.dq, force_n=float(np.clip(r.force_n, 0.0, 1000.0)),
                        status=self.status, trajectory_id=self._run.preview.trajectory_id if self._run else "",
                        progress=float(self.progress), stop_reason=self.stop_reason,
                        yield_m=min(self._run.achieved_m, 0.1) if self._run else 0.0,
                        force_limit_n=self._run.force_limit_n if self._run else self.next_force_limit(),
                        comb_speed_m_s=self.user.comb_speed_m_s if self.user else 0.0)

    def next_force_limit(self) -> float:
        """The limit the next accepted stroke runs under: the user's, else the configured one."""
        return min(self.user.force_limit_n if self.user else self.settings.force_limit_n, FORCE_HARD_CAP_N)


def _off_plan(pose: np.ndarray, plan: np.ndarray) -> tuple[float, float]:
    """How far a comb pose (4, 4) is off the planned one: its turn (rad) and its offset across
    the planned teeth's line (m)."""
    off = pose[:3, 3] - plan[:3, 3]
    sideways = float(np.linalg.norm(off - (off @ plan[:3, 2]) * plan[:3, 2]))
    return float(np.linalg.norm(jm.rotation_error(pose[:3, :3], plan[:3, :3]))), sideways
