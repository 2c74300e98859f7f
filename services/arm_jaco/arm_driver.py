"""The arm driver: the safety layer between the bus and the arm, one `step` per control cycle.

The service loop (main.py) feeds it what arrived (previews, decisions, stops, heartbeats, user
settings) and calls `step` at the control rate; the driver reads the arm, decides, commands one
joint target, and returns the arm's state and any events. Nothing here knows about Zenoh, and time
is whatever monotonic clock the caller passes (s), so tests drive it cycle by cycle.

What it guarantees:
- nothing moves until a Decision names exactly a held preview (`preview_gate.py`), the arm is free,
  and the trajectory passes the driver's own check from the arm's current joints
  (`trajectory_check.py`); otherwise an ArmEvent "rejected" says why;
- a run streams the preview's joint samples, one per cycle, sample 0 first; while the force is
  above half the limit the comb gives way out of the hair, never towards the person
  (`force_yield.py`);
- a stop (any `arm/stop`), a force above the limit, or heartbeat silence starts the stop ramp
  (`stop_ramp.py`) on the very next command; after a force stop the comb then backs out
  (`retract.py`). Every stop ends with an ArmEvent "stopped" and its reason, and is logged;
  completion gives "done". A backend error gives "fault", after which the driver refuses to move.

Status: idle -> moving -> (done) idle, or moving -> stopping -> stopped; "stopped" allows a new run.
The user's force limit and comb speed (`ui/settings`) take effect on the next accepted run.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace

import numpy as np

from common.errors import HardwareUnavailable
from common.messages import (
    ArmEvent,
    ArmState,
    Decision,
    Heartbeat,
    SimStroke,
    Stop,
    TrajectoryPreview,
    UserSettings,
)
from services.arm_jaco.backend import ArmBackend, JointReading
from services.arm_jaco.force_yield import ForceYield, YieldSettings, yielded_joints
from services.arm_jaco.preview_gate import PreviewGate, Refused
from services.arm_jaco.retract import plan_retract, retract_direction
from services.arm_jaco.stop_ramp import stop_ramp
from services.arm_jaco.trajectory_check import check_trajectory
from services.arm_jaco.watchdog import HeartbeatWatchdog
from services.trajectory import jaco_model as jm
from services.trajectory.limits import SafetyLimits
from services.trajectory.safety_settings import SafetySettings
from services.trajectory.timing import TimingSettings

# An accept may overtake its own preview on the way here (the preview is large and comes from
# another publisher): it waits this long for the preview before it is refused.
DECISION_WAIT_S = 1.0
CONTROL_RATE_HZ = 100.0  # the rate the trajectory service samples at (TimingSettings.control_rate_hz)
FORCE_HARD_CAP_N = 15.0  # the seed paper's measured maximum; no setting goes above it


@dataclass(frozen=True, kw_only=True)
class DriverSettings:
    safety: SafetySettings = field(default_factory=SafetySettings)
    force_limit_n: float = 5.0  # until the user sets theirs
    heartbeat_timeout_s: float = 0.5
    max_preview_age_s: float = 60.0
    retract_m: float = 0.05
    retract_speed_m_s: float = 0.02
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
    yield_base_m: float = 0.0  # offset already in the stop ramp's (or retract's) start joints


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
        self._retract_pending = False
        self._ending: tuple[str, str] | None = None  # the run ends with this event after this cycle's command
        self._events: list[ArmEvent] = []
        self._stroke: SimStroke | None = None
        self._waiting: tuple[Decision, float] | None = None  # an accept whose preview has not arrived

    # ---- inputs, between cycles ----

    def preview(self, preview: TrajectoryPreview, now_s: float) -> None:
        self.gate.offer(preview, now_s)
        if self._waiting is not None and self._waiting[0].trajectory_id == preview.trajectory_id:
            decision, self._waiting = self._waiting[0], None
            self.decide(decision, now_s)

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
            problems = check_trajectory(preview, self.reading.q, self.limits(), self.settings.tool)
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
        force_limit = min(self.user.force_limit_n if self.user else self.settings.force_limit_n, FORCE_HARD_CAP_N)
        self._run = _Run(preview, force_limit, ForceYield(self.settings.force_yield, force_limit, self.dt))
        self.status, self.stop_reason, self.progress = "moving", "", 0.0
        self.watchdog.arm(preview.trajectory_id, now_s)
        self.log.info("running %s (%.1f s, accepted by %s, force limit %.1f N)", preview.trajectory_id,
                      preview.duration_s, decision.source or "?", force_limit)
        self._event(preview.trajectory_id, "started", f"accepted by {decision.source or 'an unnamed sender'}")

    def stop(self, stop: Stop) -> None:
        self._waiting = None  # a stop also cancels an accept still waiting for its preview
        why = f"stop from {stop.source or 'an unnamed sender'}" + (f": {stop.reason}" if stop.reason else "")
        if self.status in ("moving", "stopping"):
            self._begin_stop(why if self.status == "moving" else f"{self.stop_reason}; then {why}", retract=False)
        else:
            self.log.warning("%s (the arm was not moving)", why)
            self._event("", "stopped", f"{why} (the arm was not moving)")

    def limits(self) -> SafetyLimits:
        """The limits a run accepted now is checked against (the user's comb speed)."""
        speed = self.user.comb_speed_m_s if self.user else TimingSettings().comb_speed_m_s
        return replace(self.settings.safety.limits(speed), joints=self.settings.joints,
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
                    self._run.force_yield.update(self.reading.force_n, may_return=False)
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
            self._begin_stop(f"force {force:.1f} N over the {run.force_limit_n:.1f} N limit", retract=True)
        elif self.watchdog.expired(now_s):
            self._begin_stop(f"no heartbeat for {self.watchdog.silence_s(now_s):.2f} s "
                             f"(limit {self.watchdog.timeout_s:.2f} s)", retract=False)

    def _next_target(self) -> np.ndarray:
        run = self._run
        if self.status == "moving":
            run.k += 1
            last = len(run.preview.q) - 1
            self.progress = run.k / last if last else 1.0
            target = self._yielded(run.preview.q[run.k])
            if run.k == last:
                self._ending = ("done", "")
            return target
        if self.status == "stopping":
            if self._queued == len(self._queue) and self._retract_pending:
                self._plan_retract()
            if self._queued < len(self._queue):
                self._queued += 1
                return self._yielded(self._queue[self._queued - 1])
            self._ending = ("stopped", self.stop_reason)
        return self._q_cmd  # hold

    def _yielded(self, planned: np.ndarray) -> np.ndarray:
        """The planned joints with the comb moved back by the run's yield offset, each joint's step
        from the last command kept within its speed limit and its range (the offset changes at a
        few cm/s, so the step limit only ever smooths, it never jumps towards the person)."""
        run = self._run
        offset = max(run.force_yield.offset_m - run.yield_base_m, 0.0)
        if offset <= 0.0 and not run.force_yield.peak_offset_m:
            return planned
        joints, step = self.settings.joints, self.settings.joints.velocity * self.dt
        q = yielded_joints(planned, offset, self.settings.tool)
        return np.clip(self._q_cmd + np.clip(q - self._q_cmd, -step, step), joints.lower, joints.upper)

    def _command(self, q: np.ndarray) -> None:
        v = (q - self._q_cmd) / self.dt
        self.backend.command(q, v)
        self._q_cmd, self._v_cmd = np.array(q, dtype=np.float64), v

    def _begin_stop(self, reason: str, retract: bool) -> None:
        self._queue, self._queued = stop_ramp(self._q_cmd, self._v_cmd, self.settings.joints.acceleration, self.dt), 0
        self._retract_pending = retract and self.settings.retract_m > 0
        self._run.yield_base_m = self._run.force_yield.offset_m  # the ramp starts from yielded joints
        self.status, self.stop_reason = "stopping", reason
        self.watchdog.disarm()
        self.log.warning("stopping %s: %s", self._run.preview.trajectory_id, reason)

    def _plan_retract(self) -> None:
        """The ramp is played out and the arm is at rest: plan the way out of the hair."""
        self._retract_pending = False
        run, s = self._run, self.settings
        approach = run.preview.comb_poses[0] if len(run.preview.comb_poses) else None
        comb = jm.forward_kinematics(self._q_cmd, s.tool)[:3, 3]
        direction = retract_direction(approach, comb, s.safety.head_centre)
        plan = plan_retract(self._q_cmd, direction, s.retract_m, s.retract_speed_m_s, s.tool, self.limits())
        run.yield_base_m = run.force_yield.offset_m  # the retract starts from yielded joints
        if plan.q is None:
            self.stop_reason += f"; not retracted: {plan.problem}"
            return
        self.stop_reason += f"; retracted {plan.distance_m * 100:.1f} cm" + (f" ({plan.problem})" if plan.problem else "")
        self._queue, self._queued = plan.q[1:], 0

    def _finish(self, event: str, reason: str) -> None:
        run, self._run, self._ending = self._run, None, None
        self.watchdog.disarm()
        self.status = "idle" if event == "done" else "stopped"
        executed = self.backend.end_stroke()
        if executed is not None:
            self._stroke = SimStroke(trajectory_id=run.preview.trajectory_id, poses=executed.poses,
                                     times_s=executed.times_s, width_m=executed.width_m, depth_m=executed.depth_m)
        yielded_cm = run.force_yield.peak_offset_m * 100
        if yielded_cm >= 0.1:
            reason += ("; " if reason else "") + f"the comb gave way up to {yielded_cm:.1f} cm to keep the force down"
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
                        yield_m=self._run.force_yield.offset_m if self._run else 0.0)
