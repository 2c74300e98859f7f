"""Every topic of the bus: its message, quality of service, publishers and subscribers.

This table is the public contract; `docs/bus.md` is generated from it (`python -m tools.docs`) and
a test keeps the two in step.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from common import messages as m
from common.wire import Message


class QoS(Enum):
    """How a topic is delivered.

    STREAM: latest-only, express. Publishers drop under congestion; subscribers keep only the newest message
    (a slow subscriber skips frames, never queues them).
    COMMAND: reliable, high priority, express; subscribers queue every message in order.
    STOP: as COMMAND, at the highest priority.
    """

    STREAM = "stream"
    COMMAND = "command"
    STOP = "stop"


@dataclass(frozen=True)
class Topic:
    name: str
    message: type[Message]
    qos: QoS
    publishers: tuple[str, ...]
    subscribers: tuple[str, ...]
    doc: str
    signed: bool = False  # on a bus with certificates: signed by a publisher, verified by every subscriber (common.signing)


TOPICS: dict[str, Topic] = {t.name: t for t in (
    Topic("camera/rgbd", m.RgbdFrame, QoS.STREAM, ("camera_kinect", "replay"), ("segmenter", "planner", "trajectory", "ui_bridge"),
          "Colour + registered depth at the camera's rate (30 Hz)."),
    Topic("hair/mask", m.HairMask, QoS.STREAM, ("segmenter",), ("planner", "trajectory", "ui_bridge"),
          "Hair mask of each processed frame, its probability and the hair plane."),
    Topic("head/estimate", m.HeadEstimate, QoS.STREAM, ("segmenter",), ("trajectory", "arm_jaco", "ui_bridge", "any app"),
          "Where the head is, per processed frame, when the segmenter has a head reference ([segmenter] head_reference)."),
    Topic("path/request", m.PathRequest, QoS.COMMAND, ("ui_bridge", "hairbot stroke"), ("planner",),
          "A start point to plan from. Also served as a Zenoh query on the same key (reply: PathCandidate)."),
    Topic("path/candidate", m.PathCandidate, QoS.COMMAND, ("planner",), ("trajectory", "ui_bridge"),
          "A planned pixel path, or the reason there is none."),
    Topic("path/probes", m.PathProbes, QoS.STREAM, ("planner",), ("trajectory",),
          "Start points over the hair with the paths traced from them, for the trajectory service to try; one sweep at a time."),
    Topic("path/region", m.PathRegion, QoS.STREAM, ("trajectory",), ("planner", "ui_bridge", "any app"),
          "Where a stroke can start: which probes of the latest sweep the arm can comb, and why not; as the sweep goes."),
    Topic("hair/neatness", m.HairNeatness, QoS.STREAM, ("planner",), ("hairbot session", "any app"),
          "How neat the visible hair looks, per cell and overall, for the latest frame the planner has a field of (<= 5 Hz)."),
    Topic("session/request", m.SessionRequest, QoS.COMMAND, ("ui_bridge", "hairbot session"), ("planner",),
          "A combing session's next stroke, or its end; also a query, answered with a path/candidate."),
    Topic("session/state", m.SessionState, QoS.COMMAND, ("planner",), ("ui_bridge", "hairbot session"),
          "A combing session's strokes, neatness and coverage so far, and its end with a summary."),
    Topic("arm/trajectory", m.TrajectoryPreview, QoS.COMMAND, ("trajectory",), ("arm_jaco", "ui_bridge", "planner"),
          "The preview of what the arm would do; nothing moves until a Decision names its id and hash.", signed=True),
    Topic("arm/decision", m.Decision, QoS.COMMAND, ("ui_bridge", "hairbot stroke", "hairbot session"), ("arm_jaco", "trajectory"),
          "Accept or reject a preview.", signed=True),
    Topic("arm/stop", m.Stop, QoS.STOP, ("ui_bridge", "hairbot stroke", "hairbot session", "any app"), ("arm_jaco",),
          "Halt now. Any well-formed message stops motion within one control cycle."),
    Topic("arm/state", m.ArmState, QoS.STREAM, ("arm_jaco",), ("ui_bridge", "trajectory"),
          "Joint state, force and status at the control rate (100 Hz)."),
    Topic("arm/event", m.ArmEvent, QoS.COMMAND, ("arm_jaco",), ("ui_bridge", "hairbot stroke", "hairbot session"),
          "Trajectory started / done / stopped (with the reason) / rejected / fault."),
    Topic("ui/heartbeat", m.Heartbeat, QoS.COMMAND, ("ui_bridge", "hairbot stroke", "hairbot session"), ("arm_jaco",),
          "Liveness of whoever accepted the running stroke; 0.5 s of silence stops the arm."),
    Topic("ui/settings", m.UserSettings, QoS.COMMAND, ("ui_bridge",), ("segmenter", "trajectory", "arm_jaco"),
          "The user's force limit, comb speed, path method and profile; sent on change and once a second.", signed=True),
    Topic("teach/request", m.TeachRequest, QoS.COMMAND, ("ui_bridge",), ("segmenter",),
          "The caregiver teaching the segmenter this person: capture, correct, suggest, train, cancel, keep, restore."),
    Topic("teach/frame", m.TeachFrame, QoS.COMMAND, ("segmenter",), ("ui_bridge",),
          "A captured frame with its mask, a suggestion, or the held-out frame before and after training."),
    Topic("teach/state", m.TeachState, QoS.COMMAND, ("segmenter",), ("ui_bridge",),
          "Teaching's progress and outcome; on change and once a second."),
    Topic("sim/stroke", m.SimStroke, QoS.COMMAND, ("arm_jaco",), ("camera_kinect",),
          "Strokes the simulated arm executed, so the simulated hair moves (sim backends only)."),
    Topic("sim/truth", m.SimTruth, QoS.COMMAND, ("camera_kinect",), ("hairbot bench",),
          "The simulated hair's ground-truth neatness, at the start and after each stroke combed into it (sim only)."),
    Topic("service/stats", m.ServiceStats, QoS.COMMAND, ("every service",), ("hairbot up",),
          "Per-service counters once a second."),
)}


def topic(name: str) -> Topic:
    try:
        return TOPICS[name]
    except KeyError:
        raise ValueError(f"unknown topic {name!r}; topics: {', '.join(TOPICS)}") from None
