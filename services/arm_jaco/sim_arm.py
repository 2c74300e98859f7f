"""The simulated JACO 2: joint servo at the control rate, force from the simulated world's contact model.

Servo: exact tracking of the commanded joint positions, one control cycle at a time, within the
arm's own velocity and acceleration limits (`jm.arm_capability()`: the planned speeds, 3x the
planned accelerations): the velocity that reaches the target in one cycle is
clamped to the velocity limit and to the speed from which the target (moving at the commanded
velocity) can still be met without overshoot, then to a change of at most acceleration * dt from
the previous cycle's. A validated trajectory is within those limits, so the arm follows it
exactly; a command that is not (a jump) is followed as fast as the limits allow, without ringing.

Force: the contact model of sim_world/ (`World.contact_force`'s model) at the comb's pose,
with the head where it is at that moment of the simulated world's clock (Unix time in seconds, the
clock of message stamps). After each run the executed comb poses go to the world (`WorldContact.comb`),
in a background thread (about 1.5 s per stroke) so the control loop never waits; the contact model
is swapped for the combed hair's when it is ready.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

from common.comb import COMB_TEETH_M, COMB_WIDTH_M
from common.config import Config
from common.jaco import model as jm
from services.arm_jaco.backend import ArmBackend, ExecutedStroke, JointReading
from sim_world.head import HEAD_PARTS_REACH_M, NECK_CAPSULE

_LIMIT_SLACK = 1.0 + 1e-6  # the validator's relative tolerance: validated motion is never clamped


class WorldContact:
    """Force on the comb from a simulated World (sim_world/world.py); strokes comb its hair."""

    def __init__(self, world, width_m: float = COMB_WIDTH_M) -> None:
        from sim_world.contact import ContactModel

        self._world, self._width_m, self._model_type = world, width_m, ContactModel
        self._model = ContactModel(world.head, world.hair_layer())
        # Where the comb touches nothing, the ~1 ms contact evaluation is skipped (the arm waits at
        # HOME, 0.37 m from the head centre, most of the time): head.py's head is its skull, face
        # and ears, all within HEAD_PARTS_REACH_M of the head centre, and its neck, a capsule;
        # smooth blends swell them by < 0.025 m. Add the hair (<= 5 cm, hair_layer.py) and half the comb.
        params = world.head.params
        size = params.scale * max(1.0, params.width)
        top, bottom, radius = NECK_CAPSULE
        self._skull_m = HEAD_PARTS_REACH_M * size
        self._neck = (np.array(top) * params.scale, np.array(bottom) * params.scale, radius * size)
        self._clear_m = 0.025 * size + 0.05 + width_m / 2
        self._combing = threading.Lock()

    def touches(self, T_base_comb: np.ndarray, T_base_head: np.ndarray) -> bool:
        """False where the comb is too far from the head and neck to touch them or their hair."""
        p = T_base_head[:3, :3].T @ (T_base_comb[:3, 3] - T_base_head[:3, 3])  # head frame
        top, bottom, radius = self._neck
        along = np.clip((p - top) @ (bottom - top) / ((bottom - top) @ (bottom - top)), 0.0, 1.0)
        neck = float(np.linalg.norm(p - top - along * (bottom - top))) - radius
        return min(float(np.linalg.norm(p)) - self._skull_m, neck) <= self._clear_m

    def __call__(self, T_base_comb: np.ndarray, t_s: float) -> float:
        """Force magnitude (N) on a comb at T_base_comb (4, 4) at world time t_s."""
        head = self._world.head_pose(t_s)
        if not self.touches(T_base_comb, head):
            return 0.0
        return self._model.force(T_base_comb, head, self._width_m).force_n

    def comb(self, stroke: ExecutedStroke) -> threading.Thread:
        """Apply an executed stroke to the world's hair in the background; returns the worker thread."""
        def work() -> None:
            with self._combing:  # strokes reach the hair in the order they were made
                self._world.apply_stroke(stroke.poses, stroke.times_s, stroke.width_m, stroke.depth_m)
                self._model = self._model_type(self._world.head, self._world.hair_layer())

        worker = threading.Thread(target=work, name="sim-comb", daemon=True)
        worker.start()
        return worker


class SimArm(ArmBackend):
    name = "sim"

    def __init__(
        self,
        contact: Callable[[np.ndarray, float], float],
        *,
        dt: float,
        joints: jm.JointLimits | None = None,  # the arm's own limits (default: jm.arm_capability())
        tool: jm.Tool | None = None,
        q0: np.ndarray = jm.HOME_Q,
        clock: Callable[[], float] = time.time,
        on_stroke: Callable[[ExecutedStroke], object] | None = None,
        max_stroke_s: float = 700.0,
    ) -> None:
        """contact(T_base_comb, t_s) -> N; clock: the world's time in s; on_stroke: called with each
        executed stroke (`WorldContact.comb`); max_stroke_s: the longest run recorded."""
        self.contact, self.dt, self.clock, self.on_stroke = contact, dt, clock, on_stroke
        self.joints = joints or jm.arm_capability()
        self.tool = tool or jm.comb_tool()
        self._q = np.array(q0, dtype=np.float64)
        self._v = np.zeros(jm.N_JOINTS)
        self._vmax = self.joints.velocity * _LIMIT_SLACK
        self._dv = self.joints.acceleration * dt * _LIMIT_SLACK
        # Preallocated once: recording a run allocates nothing per cycle.
        size = int(max_stroke_s / dt)
        self._log_q, self._log_t = np.empty((size, jm.N_JOINTS)), np.empty(size)
        self._logged: int | None = None  # None: not recording

    def read(self) -> JointReading:
        pose = jm.forward_kinematics(self._q, self.tool)
        return JointReading(self._q.copy(), self._v.copy(), float(self.contact(pose, self.clock())))

    def command(self, q: np.ndarray, dq: np.ndarray) -> None:
        error = np.asarray(q, dtype=np.float64) - self._q
        # Braking cap: no faster than a target moving at dq can be met without overshoot when
        # braking at the acceleration limit in steps of dt (distance v^2 / 2a + v dt / 2). Exact
        # tracking never reaches it: the cap is at least |dq|.
        half_step = self.joints.acceleration * self.dt / 2
        brake = np.sqrt(half_step**2 + 2.0 * self.joints.acceleration * np.abs(error)) - half_step
        cap = np.minimum(self._vmax, brake + np.abs(np.asarray(dq, dtype=np.float64)))
        v = np.clip(error / self.dt, -cap, cap)
        self._v = np.clip(v, self._v - self._dv, self._v + self._dv)
        self._q += self._v * self.dt
        n = self._logged
        if n is not None and n < len(self._log_t):
            self._log_q[n], self._log_t[n] = self._q, self.clock()
            self._logged = n + 1

    def start_stroke(self) -> None:
        self._logged = 0

    def end_stroke(self) -> ExecutedStroke | None:
        n, self._logged = self._logged, None
        if not n:
            return None
        poses = jm.forward_kinematics(self._log_q[:n], self.tool)
        stroke = ExecutedStroke(poses, self._log_t[:n].copy(), COMB_WIDTH_M, COMB_TEETH_M)
        if self.on_stroke is not None:
            self.on_stroke(stroke)
        return stroke


def open_sim_arm(config: Config, dt: float) -> SimArm:
    """The simulated arm in the world that [sim] describes; its strokes comb that world's hair."""
    from sim_world.settings import SimSettings, build_world

    contact = WorldContact(build_world(config.section("sim", SimSettings)))
    return SimArm(contact, dt=dt, on_stroke=contact.comb)
