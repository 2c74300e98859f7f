"""The messages of the bus: one typed, versioned dataclass per topic (see `common.topics`).

Joint angles are in radians in the Kinova SDK's convention; positions in metres in the robot base
frame; pixels are (x right, y down) in the 640x480 colour image the mask and paths refer to.
"""

from __future__ import annotations

import hashlib
import struct
from dataclasses import dataclass

import numpy as np

from common.comb import FORCE_HARD_CAP_N
from common.errors import MessageError
from common.wire import Message, spec

_I64 = 2**63 - 1
MAX_W, MAX_H = 1920, 1080
METHODS = ("image", "straight", "mesh")


PROFILE_MAX_LEN = 32
TEACH_OPS = ("capture", "open", "correct", "suggest", "forget", "train", "cancel", "keep", "restore")


def check_profile_name(name: str) -> None:
    """A profile names a folder on the segmenter's machine: no path, no surprises."""
    if not 0 < len(name) <= PROFILE_MAX_LEN or not all(c.isascii() and (c.isalnum() or c in "-_") for c in name):
        raise MessageError(f"profile {name!r}: use 1-{PROFILE_MAX_LEN} letters, digits, - or _")


def _no_mask() -> np.ndarray:
    return np.zeros((0, 0), np.uint8)


def _id(**kw):  # short identifiers: request, path and trajectory ids
    return spec(max_len=64, **kw)


@dataclass(kw_only=True)
class FromFrame(Message):
    """Anything computed from a camera frame names that frame, so every output traces back to it."""

    frame_stamp_ns: int = spec(lo=0, hi=_I64, doc="stamp_ns of the camera frame this came from")
    frame_seq: int = spec(lo=0, hi=_I64, doc="seq of that frame")


@dataclass(kw_only=True)
class RgbdFrame(Message):
    """A colour image with depth registered to it, its intrinsics and the camera-to-base transform."""

    source: str = spec(choices=("sim", "replay", "kinect", "test"))
    K: np.ndarray = spec(dtype="float64", shape=(3, 3), doc="intrinsics, pixels")
    T_base_cam: np.ndarray = spec(dtype="float64", shape=(4, 4), doc="maps camera-frame points (OpenCV axes) to the base frame")
    depth_scale: float = spec(lo=1e-5, hi=1.0, doc="metres per depth unit (0.001: millimetres)")
    rgb: np.ndarray = spec(dtype="uint8", shape=(None, None, 3), max_elems=MAX_W * MAX_H * 3, compress="jpeg")
    depth: np.ndarray = spec(dtype="uint16", shape=(None, None), max_elems=MAX_W * MAX_H, compress="png", doc="0 = no reading")

    def depth_mm(self) -> np.ndarray:
        """The depth in millimetres (uint16, 0 = no reading), whatever the depth_scale."""
        if self.depth_scale == 0.001:
            return self.depth
        return np.round(self.depth * self.depth_scale * 1000).astype(np.uint16)

    def check(self) -> None:
        h, w = self.rgb.shape[:2]
        if self.depth.shape != (h, w) or not (0 < w <= MAX_W and 0 < h <= MAX_H):
            raise MessageError(f"RgbdFrame: depth {self.depth.shape} must match rgb {self.rgb.shape[:2]} (at most {MAX_W}x{MAX_H})")


@dataclass(kw_only=True)
class HairMask(FromFrame):
    """Where the hair is in a frame, with the plane fitted to its 3D points, and where the face is."""

    VERSION = 2  # 2: the face region

    mask: np.ndarray = spec(dtype="uint8", shape=(None, None), max_elems=MAX_W * MAX_H, lo=0, hi=1, compress="png", doc="1 = hair")
    face: np.ndarray = spec(dtype="uint8", shape=(None, None), max_elems=MAX_W * MAX_H, lo=0, hi=1, compress="png",
                            doc="1 = the person's face (where the depth puts the head's face keep-out, and the "
                            "skin beside it): no stroke starts or goes there; all 0 when face_ok is false")
    face_ok: bool = spec(doc="false: the frame had no depth, so no face region (face all 0); the trajectory "
                         "service and the driver keep the comb off the face either way")
    probability: np.ndarray = spec(dtype="uint8", shape=(None, None), max_elems=MAX_W * MAX_H, compress="png", doc="smoothed network output, 0..255")
    plane_ok: bool = spec(doc="false when too few hair pixels had depth for a plane")
    plane_point: np.ndarray = spec(dtype="float64", shape=(3,), doc="a point of the hair plane, camera frame, m")
    plane_normal: np.ndarray = spec(dtype="float64", shape=(3,), doc="unit normal, camera frame, pointing at the camera")
    infer_ms: float = spec(lo=0, hi=1e6)
    refine_ms: float = spec(lo=0, hi=1e6)

    def check(self) -> None:
        if self.probability.shape != self.mask.shape or self.face.shape != self.mask.shape:
            raise MessageError("HairMask: probability, face and mask shapes differ")


@dataclass(kw_only=True)
class HeadEstimate(FromFrame):
    """Where the head is in a frame: its position in the head reference frame (`hairbot
    head-reference`), moved by the motion the hair shows since then."""

    ok: bool = spec(doc="false: no estimate from this frame; `reason` says why")
    centre_m: np.ndarray = spec(dtype="float64", shape=(3,), doc="head centre, base frame, m")
    motion: np.ndarray = spec(dtype="float64", shape=(4, 4), doc="the head's rigid motion since the reference frame, base frame")
    matched: int = spec(0, lo=0, hi=1_000_000, doc="hair points matched to the reference")
    rms_m: float = spec(0.0, lo=0.0, hi=1.0, doc="their point-to-plane RMS, m")
    reason: str = spec("", max_len=300)
    track_ms: float = spec(0.0, lo=0.0, hi=1e6, doc="the CPU time tracking this frame took the segmenter, ms")


@dataclass(kw_only=True)
class PathRequest(Message):
    """A start point picked by the user (a click on the camera view) and how to plan from it."""

    request_id: str = _id()
    x: float = spec(lo=0, hi=MAX_W, doc="pixel column")
    y: float = spec(lo=0, hi=MAX_H, doc="pixel row")
    method: str = spec("image", choices=METHODS)
    flip: bool = spec(False, doc="go the other way along the flow")
    straightness: float = spec(0.8, lo=0.0, hi=1.0, doc="method straight: 0 follows the flow exactly, 1 is straightest")
    frame_seq: int = spec(-1, lo=-1, hi=_I64, doc="the frame the user clicked on; -1 = the latest")


@dataclass(kw_only=True)
class PathCandidate(FromFrame):
    """The planner's answer to a PathRequest: a pixel path, or the reason there is none."""

    request_id: str = _id()
    path_id: str = _id()
    ok: bool = spec()
    reason: str = spec("", doc="why there is no path (ok false), in plain words")
    method: str = spec(choices=METHODS)
    params: dict[str, float | str | bool] = spec(dict, doc="the parameters used (step_px, straightness, integrator, ...)")
    points: np.ndarray = spec(dtype="float32", shape=(None, 2), max_elems=2 * 4096, doc="(x, y) pixels")
    stop_reason: str = spec("", doc="why the path ended")
    compute_ms: float = spec(0.0, lo=0, hi=1e6)


@dataclass(kw_only=True)
class HairNeatness(FromFrame):
    """How neat the visible hair looks (services/planner/hair_neatness.py): per cell, how parallel
    its strands are; compare one person over a session, not one style with another."""

    score: float = spec(lo=0.0, hi=1.0, doc="the hair's mean neatness, 0 (every way) to 1 (all parallel); 0 without hair")
    cell_px: int = spec(lo=1, hi=MAX_W, doc="cell (r, c) covers rows r*cell_px.. and columns c*cell_px..")
    cells: np.ndarray = spec(dtype="float32", shape=(None, None), max_elems=MAX_W * MAX_H, lo=-1.0, hi=1.0,
                             doc="per cell, 0..1; -1 where the cell has too little hair")


MAX_PROBES = 400  # start points of one probe sweep (a 20 px grid over a head-sized hair region: ~100)
MAX_PROBE_POINTS = 64 * MAX_PROBES


@dataclass(kw_only=True)
class PathProbes(FromFrame):
    """Start points spread over the hair of one frame, each with the path the planner traced from it,
    for the trajectory service to try (path/region answers which of them the arm can comb)."""

    probe_id: str = _id()
    cell_px: int = spec(lo=1, hi=MAX_W, doc="the grid's spacing: each start stands for the cell_px square around it")
    starts: np.ndarray = spec(dtype="float32", shape=(None, 2), max_elems=2 * MAX_PROBES, doc="(x, y) pixels")
    lengths: np.ndarray = spec(dtype="int32", shape=(None,), max_elems=MAX_PROBES, lo=2, hi=4096,
                               doc="points of each start's path, in order, in `points`")
    points: np.ndarray = spec(dtype="float32", shape=(None, 2), max_elems=2 * MAX_PROBE_POINTS,
                              doc="the paths' (x, y) pixels, one after the other")

    def check(self) -> None:
        if len(self.lengths) != len(self.starts) or int(self.lengths.sum()) != len(self.points):
            raise MessageError("PathProbes: one length per start, and they must add up to the points")

    def paths(self) -> list[np.ndarray]:
        """Each start's path (K, 2)."""
        return np.split(np.asarray(self.points, np.float64), np.cumsum(self.lengths)[:-1]) if len(self.lengths) else []


REGION_UNKNOWN, REGION_OK, REGION_REFUSED = 0, 1, 2


@dataclass(kw_only=True)
class PathRegion(FromFrame):
    """Where a stroke can start: the trajectory service's full plan of each probe of a path/probes
    sweep, from the arm's joints at the time, with every check a preview gets."""

    probe_id: str = _id()
    cell_px: int = spec(lo=1, hi=MAX_W, doc="each start stands for the cell_px square around it")
    starts: np.ndarray = spec(dtype="float32", shape=(None, 2), max_elems=2 * MAX_PROBES, doc="(x, y) pixels")
    state: np.ndarray = spec(dtype="uint8", shape=(None,), max_elems=MAX_PROBES, lo=0, hi=2,
                             doc="per start: 1 the arm can comb the stroke from it, 2 it cannot, 0 not known; until a start "
                             "is tried in this sweep, what the sweep before found for its cell")
    tried: np.ndarray = spec(dtype="uint8", shape=(None,), max_elems=MAX_PROBES, lo=0, hi=1,
                             doc="per start: 1 tried in this sweep, on this frame")
    why: np.ndarray = spec(dtype="int16", shape=(None,), max_elems=MAX_PROBES, lo=-1, hi=MAX_PROBES,
                           doc="per refused start, its reason's index in `reasons`; -1 otherwise")
    reasons: list[str] = spec(list, max_len=300, doc="why starts were refused, in plain words")
    complete: bool = spec(False, doc="every start has been tried")
    plan_ms: float = spec(0.0, lo=0, hi=1e7, doc="the CPU time the sweep's plans took so far, ms")

    def check(self) -> None:
        if not len(self.starts) == len(self.state) == len(self.why) == len(self.tried):
            raise MessageError("PathRegion: one state, reason index and tried flag per start")
        if len(self.why) and int(self.why.max(initial=-1)) >= len(self.reasons):
            raise MessageError("PathRegion: a reason index past the reasons")


SESSION_ACTIONS = ("next", "end")
STROKE_OUTCOMES = ("", "done", "stopped", "refused", "skipped")


@dataclass(kw_only=True)
class SessionRequest(Message):
    """A combing session asks the planner for its next stroke (answered with a PathCandidate, as a
    click is) or ends. The planner only picks start points: each stroke is previewed and accepted
    as a single one is."""

    request_id: str = _id()
    session_id: str = _id(doc="one per session, chosen by whoever runs it")
    action: str = spec("next", choices=SESSION_ACTIONS)
    method: str = spec("image", choices=METHODS)
    max_strokes: int = spec(12, lo=1, hi=100, doc="the session ends after this many strokes done")
    last_path_id: str = _id(default="", doc="the path of the previous answer, with how it ended")
    last_outcome: str = spec("", choices=STROKE_OUTCOMES, doc="done / stopped by the arm / refused by the trajectory "
                             "service / skipped by the person; empty for the first request")


@dataclass(kw_only=True)
class SessionState(Message):
    """A combing session's progress: after every request of it."""

    session_id: str = _id()
    strokes_done: int = spec(0, lo=0, hi=1000)
    refused: int = spec(0, lo=0, hi=1000, doc="start points the arm could not comb, or the person skipped")
    neatness: np.ndarray = spec(dtype="float32", shape=(None,), max_elems=1001, lo=0.0, hi=1.0,
                                doc="the camera's neatness score when the session began, then after each stroke done")
    combed: float = spec(0.0, lo=0.0, hi=1.0, doc="share of the hair seen now that lies under the comb's swaths so far")
    next_x: float = spec(-1.0, lo=-1, hi=MAX_W, doc="the start point just picked (pixels); -1 when none")
    next_y: float = spec(-1.0, lo=-1, hi=MAX_H)
    ended: bool = spec(False)
    summary: str = spec("", doc="why it ended and what it did, in plain words (when ended)")


SIGNATURE_DOC = ("on a bus with certificates: ECDSA P-256 signature (hex, DER) by the sender's role key over every other "
                 "field but seq (common/signing.py); receivers drop the message unless a publisher of the topic signed it; "
                 "empty on the plain bus")


@dataclass(kw_only=True)
class TrajectoryPreview(FromFrame):
    """What the arm would do for a path: shown to the user, executed only after an exact accept."""

    VERSION = 2  # 2: content_hash covers trajectory_id

    trajectory_id: str = _id()
    path_id: str = _id()
    request_id: str = _id()
    ok: bool = spec()
    reason: str = spec("", doc="why not, when ok is false; when ok, a note for the person or empty (e.g. a stroke cut shorter than its path)")
    content_hash: str = spec(max_len=64, doc="sha256 hex of trajectory_id, dt, q and comb_poses (see common.messages.trajectory_hash)")
    dt: float = spec(lo=1e-4, hi=1.0, doc="sample period, s")
    q: np.ndarray = spec(dtype="float64", shape=(None, 6), max_elems=6 * 60_000, doc="joint samples, rad")
    comb_poses: np.ndarray = spec(dtype="float64", shape=(None, 4, 4), max_elems=16 * 4096, doc="comb pose per path point, base frame")
    duration_s: float = spec(lo=0, hi=600)
    peak_joint_speed: np.ndarray = spec(dtype="float64", shape=(6,), doc="rad/s")
    peak_comb_speed: float = spec(lo=0, hi=10, doc="m/s")
    expected_force_n: float = spec(0.0, lo=0, hi=1000, doc="estimated peak force on the comb; 0 = not estimated")
    head_centre_m: np.ndarray = spec(lambda: np.zeros(3), dtype="float64", shape=(3,),
                                     doc="the head centre the stroke was planned around, base frame, m")
    unreachable: list[str] = spec(list, doc="one line per path point that failed IK: 'index: reason'")
    signature: str = spec("", max_len=160, doc=SIGNATURE_DOC)


def trajectory_hash(trajectory_id: str, dt: float, q: np.ndarray, comb_poses: np.ndarray) -> str:
    """The content hash a Decision must name: sha256 over the id, dt, the joint samples and the comb
    poses (the id too, so a preview re-sent under a new id needs a new accept)."""
    h = hashlib.sha256(trajectory_id.encode() + b"\0")
    h.update(struct.pack("<d", float(dt)))
    h.update(np.ascontiguousarray(q, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(comb_poses, dtype="<f8").tobytes())
    return h.hexdigest()


@dataclass(kw_only=True)
class Decision(Message):
    """Accept or reject one preview, naming it by id and content hash."""

    trajectory_id: str = _id()
    content_hash: str = spec(max_len=64)
    accept: bool = spec()
    source: str = spec("", max_len=64, doc="who decided: ui, cli, ...")
    signature: str = spec("", max_len=160, doc=SIGNATURE_DOC)


@dataclass(kw_only=True)
class Stop(Message):
    """Halt the arm now. The envelope alone is enough."""

    reason: str = spec("")
    source: str = spec("", max_len=64)


@dataclass(kw_only=True)
class ArmState(Message):
    """The arm at the control rate."""

    VERSION = 2  # 2: the settings it applies

    backend: str = spec(choices=("sim", "jaco"))
    q: np.ndarray = spec(dtype="float64", shape=(6,), doc="rad, Kinova SDK convention")
    dq: np.ndarray = spec(dtype="float64", shape=(6,), doc="rad/s")
    force_n: float = spec(lo=0, hi=1000, doc="estimated force on the comb")
    status: str = spec(choices=("idle", "moving", "stopping", "stopped", "fault"))
    trajectory_id: str = _id(default="")
    progress: float = spec(0.0, lo=0, hi=1)
    stop_reason: str = spec("")
    yield_m: float = spec(0.0, lo=0, hi=0.1, doc="how far the comb has given way out of the hair to keep the force down")
    force_limit_n: float = spec(5.0, lo=0, hi=FORCE_HARD_CAP_N, doc="the force limit the arm applies: the running stroke's, else the next one's")
    comb_speed_m_s: float = spec(0.0, lo=0, hi=1.0, doc="the comb speed the arm applies to the next stroke's corrections (0: its default)")


@dataclass(kw_only=True)
class ArmEvent(Message):
    """A change in what the arm does with a trajectory: started, done, stopped, rejected, fault."""

    trajectory_id: str = _id(default="")
    event: str = spec(choices=("started", "done", "stopped", "rejected", "fault"))
    reason: str = spec("")


@dataclass(kw_only=True)
class Heartbeat(Message):
    """Sent at >= 5 Hz by whoever accepted a stroke while it runs; silence for 0.5 s stops the arm."""

    source: str = spec(max_len=64)
    trajectory_id: str = _id(default="")


@dataclass(kw_only=True)
class UserSettings(Message):
    """What the user chose for their strokes (from the next stroke on) and whose hair it is."""

    VERSION = 2  # 2: profile

    force_limit_n: float = spec(5.0, lo=0.5, hi=FORCE_HARD_CAP_N, doc=f"above this force the comb gives way out of the hair and the arm stops (hard cap {FORCE_HARD_CAP_N:g} N)")
    comb_speed_m_s: float = spec(0.05, lo=0.01, hi=0.15, doc="comb speed along the hair")
    method: str = spec("image", choices=METHODS, doc="path method for new start points")
    straightness: float = spec(0.8, lo=0.0, hi=1.0, doc="method straight: 0 follows the flow, 1 is straightest")
    profile: str = spec("default", max_len=PROFILE_MAX_LEN, doc="whose hair: the segmenter uses this person's taught weights "
                        "(the shipped ones until they are taught); letters, digits, - and _")
    signature: str = spec("", max_len=160, doc=SIGNATURE_DOC)

    def check(self) -> None:
        check_profile_name(self.profile)


@dataclass(kw_only=True)
class SimStroke(Message):
    """A stroke the simulated arm executed, handed to the simulated world so the hair moves."""

    trajectory_id: str = _id()
    poses: np.ndarray = spec(dtype="float64", shape=(None, 4, 4), max_elems=16 * 60_000, doc="comb poses, base frame")
    times_s: np.ndarray = spec(dtype="float64", shape=(None,), max_elems=60_000)
    width_m: float = spec(lo=0, hi=0.5)
    depth_m: float = spec(lo=-0.1, hi=0.1)

    def check(self) -> None:
        if len(self.poses) != len(self.times_s):
            raise MessageError("SimStroke: poses and times_s differ in length")


@dataclass(kw_only=True)
class SimTruth(Message):
    """The simulated hair's ground-truth neatness (sim_world/neatness.py), for benchmarks: when the
    simulated camera starts, and after each stroke it has combed into its world."""

    strokes: int = spec(lo=0, hi=1_000_000, doc="strokes combed into the world so far")
    misalignment_deg: float = spec(lo=0, hi=180, doc="mean angle of the strands to the groomed flow")
    aligned_fraction: float = spec(lo=0, hi=1, doc="share of the strands' chords within 30 degrees of it")


@dataclass(kw_only=True)
class ServiceStats(Message):
    """Once a second from every service: what it received, dropped and published."""

    service: str = spec(max_len=64)
    received: dict[str, float] = spec(dict, doc="messages received per topic since start")
    dropped: dict[str, float] = spec(dict, doc="malformed messages dropped per topic")
    published: dict[str, float] = spec(dict, doc="messages published per topic")


@dataclass(kw_only=True)
class TeachRequest(Message):
    """The caregiver teaching the segmenter this person (issue 24): what the page asked for."""

    request_id: str = _id()
    op: str = spec(choices=TEACH_OPS, doc="capture: keep the frame `frame_seq` (one the page showed) to correct; open: show a taught frame again; "
                   "correct: `mask` is that frame's corrected hair; suggest: snap `mask` to the image's edges and depth; "
                   "forget: drop a taught frame; train: learn the corrected frames, in the background; cancel: stop it; "
                   "keep: use the new weights; restore: go back to the weights used before")
    profile: str = spec("default", max_len=PROFILE_MAX_LEN, doc="the person being taught")
    frame_seq: int = spec(0, lo=0, hi=_I64, doc="capture: the camera frame's seq")
    frame_id: str = spec("", max_len=64, doc="open, correct, suggest, forget: the taught frame")
    mask: np.ndarray = spec(_no_mask, dtype="uint8", shape=(None, None), max_elems=MAX_W * MAX_H, lo=0, hi=1,
                            compress="png", doc="correct, suggest: 1 = hair, the frame's size")

    def check(self) -> None:
        check_profile_name(self.profile)
        if self.op in ("correct", "suggest") and (self.mask.size == 0 or not self.frame_id):
            raise MessageError(f"TeachRequest: {self.op} needs frame_id and the frame's mask")


@dataclass(kw_only=True)
class TeachFrame(Message):
    """A taught frame for the page: a captured (or reopened) frame with its mask to edit, a
    suggestion, or the held-out frame's hair before and after training."""

    request_id: str = spec("", max_len=64, doc="the TeachRequest answered; empty for the before/after picture")
    frame_id: str = spec(max_len=64)
    kind: str = spec(choices=("captured", "suggestion", "before_after"))
    rgb: np.ndarray = spec(dtype="uint8", shape=(None, None, 3), max_elems=MAX_W * MAX_H * 3, compress="jpeg")
    mask: np.ndarray = spec(dtype="uint8", shape=(None, None), max_elems=MAX_W * MAX_H, lo=0, hi=1, compress="png",
                            doc="captured: the hair to edit (the correction, else the segmenter's); suggestion: the suggested hair; "
                            "before_after: the hair before")
    after: np.ndarray = spec(_no_mask, dtype="uint8", shape=(None, None), max_elems=MAX_W * MAX_H, lo=0, hi=1,
                             compress="png", doc="before_after: the hair with the new weights")

    def check(self) -> None:
        if self.mask.shape != self.rgb.shape[:2] or (self.kind == "before_after" and self.after.shape != self.mask.shape):
            raise MessageError("TeachFrame: the masks must have the frame's size")


@dataclass(kw_only=True)
class TeachState(Message):
    """Where teaching stands, from the segmenter: on every change and once a second."""

    profile: str = spec(max_len=PROFILE_MAX_LEN)
    weights: str = spec(max_len=16, choices=("shipped", "taught"), doc="what the segmenter uses for this profile")
    frames: list[str] = spec(list, max_len=64, doc="the profile's captured frames, oldest first")
    corrected: list[str] = spec(list, max_len=64, doc="those with a corrected mask (what training learns)")
    status: str = spec(choices=("idle", "training", "trained", "failed"),
                       doc="trained: new weights wait to be kept or thrown away")
    progress: float = spec(0.0, lo=0.0, hi=1.0)
    iou_before: float = spec(-1.0, lo=-1.0, hi=1.0, doc="the held-out frame's IoU with the weights in use; -1 not known")
    iou_after: float = spec(-1.0, lo=-1.0, hi=1.0, doc="and with the new weights")
    can_restore: bool = spec(False, doc="weights used before are kept and can be restored")
    comb_ok: bool = spec(True, doc="false: the machine cannot train and find the hair at the live rate, so combing waits")
    message: str = spec("", max_len=400, doc="what happened last, in words for the page")
