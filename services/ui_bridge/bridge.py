"""The hub between the bus and the pages. Lives in the web server's asyncio loop.

Bus messages and liveliness changes reach it from the bus thread through
`loop.call_soon_threadsafe`; page messages come from the WebSocket handlers. All its state is
touched from the loop's thread only, so there are no locks. Frames are composed lazily: only when a
page is ready for one, once per frame however many pages watch, in a worker thread.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import struct
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from common.errors import MessageError
from common.messages import REGION_OK, ArmState, HairMask, HeadEstimate, PathRegion, RgbdFrame, UserSettings
from common.wire import Message
from services.ui_bridge.comb_projection import comb_pixel, project_to_pixels
from services.ui_bridge.mask_overlay import compose_view_bgr, encode_jpeg
from services.ui_bridge.page_client import PageClient, Socket
from services.ui_bridge.service_health import health
from services.ui_bridge.settings_store import (
    SettingsStore,
    as_dict,
    field_limits,
    with_changes,
)
from services.ui_bridge.shown_views import ShownView, ShownViews, hair_guide
from services.ui_bridge.stroke_session import SessionTiming, StrokeSession
from services.ui_bridge.teach_relay import COMB_WAITS, frame_message, state_message, teach_request

ARM_UPDATE_PERIOD_S = 0.05  # arm/state comes at 100 Hz; 20 Hz is smooth on the page
ARM_STALE_S = 1.0
HEAD_STALE_S = 1.0  # head/estimate comes with each hair mask (~25 Hz)
TEACH_STALE_S = 3.0  # teach/state comes once a second
REGION_STALE_S = 60.0  # path/region comes as each sweep goes (a sweep takes seconds); older, it no longer describes the head
SETTINGS_SETTLE_S = 1.5  # the arm applies a change within one settings message; longer than this, it heard other ones
TEACH_FRAMES_KEPT = 64  # taught frames a page may send corrections of (as many as teach/state lists)


def frame_packet(header: dict, jpeg: bytes) -> bytes:
    """What a page receives per frame: uint32 little-endian header length, JSON header, JPEG."""
    head = json.dumps(header, separators=(",", ":")).encode()
    return struct.pack("<I", len(head)) + head + jpeg


def compose(frame: RgbdFrame, mask: HairMask | None) -> tuple[bytes, ShownView]:
    """The page's view of `frame` (with `mask` tinted on it) and the record of what it showed. The
    face region is never shown as hair: a click there is answered at once as off the hair."""
    m = mask.mask & (mask.face == 0) if mask is not None else None
    jpeg = encode_jpeg(compose_view_bgr(frame.rgb, m))
    h, w = frame.rgb.shape[:2]
    mask_seq = mask.frame_seq if mask is not None else -1
    header = {"seq": frame.seq, "w": w, "h": h, "mask": m is not None, "mask_seq": mask_seq, "hair": hair_guide(m)}
    return frame_packet(header, jpeg), ShownView(frame.seq, frame.stamp_ns, w, h, m, mask_seq, frame.K, frame.T_base_cam)


class Bridge:
    def __init__(self, publish: Callable[[str, Message], Any], store: SettingsStore, log: logging.Logger,
                 timing: SessionTiming | None = None, mask_max_age_s: float = 0.5, hold_view_s: float = 0.3,
                 clock: Callable[[], float] = time.monotonic, head_centre_m: tuple[float, float, float] | None = None):
        """head_centre_m: where the arm was set up for the head ([safety] head_x/y/z_m); the page
        says how far the head estimate is from it."""
        self._publish, self.store, self.log, self._clock = publish, store, log, clock
        self.settings, warning = store.load()
        if warning:
            log.warning("%s", warning)
        self.session = StrokeSession(timing or SessionTiming())
        self.views = ShownViews()
        self.clients: dict[int, PageClient] = {}
        self.alive: set[str] = set()
        self.mask_max_age_s, self.hold_view_s = mask_max_age_s, hold_view_s
        self._frame: RgbdFrame | None = None
        self._mask: HairMask | None = None
        self._packet: tuple[int, bytes] | None = None  # (frame seq, packet) of the newest composed view
        self._encoding = asyncio.Lock()
        self._arm: ArmState | None = None
        self._head: HeadEstimate | None = None
        self._head_at = -math.inf
        self._head_home = None if head_centre_m is None else np.asarray(head_centre_m, dtype=np.float64)
        self._arm_at = self._arm_sent_at = -math.inf
        self._last_event: dict | None = None
        self._session_version = -1
        self._next_client = 0
        self._teach = None
        self._teach_at = -math.inf
        self._differs_since: float | None = None  # since when the arm applies another force limit than the page's
        self._teach_shapes: dict[str, tuple[int, int]] = {}  # taught frames sent to pages: their masks' size
        self._teach_count = 0
        self._region: PathRegion | None = None
        self._region_at = -math.inf

    # --- bus side (from the bus thread, via call_soon_threadsafe) ------------------------------

    def on_bus(self, topic: str, msg: Message) -> None:
        now = self._clock()
        if topic == "camera/rgbd":
            self._frame = msg
            for c in self.clients.values():
                c.wake()
        elif topic == "hair/mask":
            self._mask = msg
        elif topic == "path/candidate":
            self.session.on_candidate(msg)
        elif topic == "arm/trajectory":
            req = self.session.request
            self.session.on_preview(msg, self.views.get(req.frame_seq) if req else None, now)
        elif topic == "arm/state":
            self._arm, self._arm_at = msg, now
            if now - self._arm_sent_at >= ARM_UPDATE_PERIOD_S:
                self._offer_all("arm", self._arm_message())
        elif topic == "head/estimate":
            self._head, self._head_at = msg, now
        elif topic == "teach/state":
            self._teach, self._teach_at = msg, now
            self._offer_all("teach", state_message(msg))
        elif topic == "teach/frame":
            self._teach_shapes[msg.frame_id] = msg.rgb.shape[:2]
            while len(self._teach_shapes) > TEACH_FRAMES_KEPT:
                self._teach_shapes.pop(next(iter(self._teach_shapes)))
            self._offer_all("teach_frame", frame_message(msg))
        elif topic == "session/state":
            self.session.on_session_state(msg)
        elif topic == "path/region":
            self._region, self._region_at = msg, now
            self._offer_all("region", self._region_message())
        elif topic == "arm/event":
            self._last_event = {"event": msg.event, "reason": msg.reason, "trajectory_id": msg.trajectory_id}
            self.session.on_arm_event(msg)
            self._offer_all("arm", self._arm_message())
        self._sync_session()

    def on_liveliness(self, service: str, up: bool) -> None:
        (self.alive.add if up else self.alive.discard)(service)
        self._offer_all("services", self._services_message())

    # --- page side ----------------------------------------------------------------------------

    def connect(self, ws: Socket) -> PageClient:
        self._next_client += 1
        client = PageClient(self._next_client, ws, self._clock)
        self.clients[client.id] = client
        client.offer("session", self.session.snapshot())
        client.offer("services", self._services_message())
        client.offer("settings", self._settings_message())
        client.offer("arm", self._arm_message())
        client.offer("teach", state_message(self._teach_state()))
        client.offer("region", self._region_message())
        return client

    def disconnect(self, client: PageClient) -> None:
        client.close()
        self.clients.pop(client.id, None)

    def on_page(self, client: PageClient, text: str) -> None:
        """One JSON message from a page. STOP is handled before anything else is even parsed further."""
        client.heard()
        try:
            msg = json.loads(text)
            kind = msg["type"]
        except (ValueError, TypeError, KeyError, RecursionError):  # RecursionError: JSON nested too deep
            self.log.warning("page %d sent a message that is not JSON with a type: %.80r", client.id, text)
            return
        if kind == "stop":
            self.stop()
            return
        try:
            self._on_page(client, kind, msg)
        except (KeyError, TypeError, ValueError, RecursionError) as exc:
            self.log.warning("page %d: malformed %r message (%.200s)", client.id, kind, exc)
        self._sync_session()

    def stop(self) -> None:
        """STOP from a page (WebSocket or the HTTP fallback)."""
        self._send(self.session.stop())
        self._sync_session()

    def _on_page(self, client: PageClient, kind: str, msg: dict) -> None:
        now = self._clock()
        if kind == "ping":
            client.offer("pong", {"type": "pong", "t": msg.get("t")})
        elif kind == "frame_ack":
            client.frame_acked()
        elif kind == "pick":
            x, y, seq = float(msg["x"]), float(msg["y"]), int(msg["frame_seq"])
            if not (math.isfinite(x) and math.isfinite(y)):
                raise ValueError("x and y must be finite")
            self._send(self.session.pick(self.views.get(seq), x, y, self.settings, now, str(msg.get("click_id", ""))[:64],
                                         blocked=health(self.alive).blocked["pick"] or self._teach_blocks()))
        elif kind == "accept":
            blocked = health(self.alive).blocked["accept"] or self._teach_blocks()
            if blocked:
                self.session.refuse(blocked)
            else:
                self._send(self.session.accept(str(msg["trajectory_id"]), str(msg["content_hash"]), client.id, now))
        elif kind == "try_another":
            self._send(self.session.try_another())
        elif kind == "comb_start":
            accept_each = msg["accept_each"]
            if not isinstance(accept_each, bool):
                raise TypeError("accept_each must be true or false")
            blocked = health(self.alive).blocked["pick"] or health(self.alive).blocked["accept"] or self._teach_blocks()
            self._send(self.session.start_combing(self.settings, accept_each, client.id, now, blocked=blocked))
        elif kind == "comb_pause":
            self._send(self.session.pause_combing())
        elif kind == "comb_resume":
            self._send(self.session.resume_combing(now))
        elif kind == "comb_end":
            self._send(self.session.end_combing())
        elif kind == "settings":
            self._change_settings(client, msg["values"])
        elif kind == "teach":
            self._teach_request(client, msg)
        else:
            raise ValueError(f"unknown type {kind!r}")

    def _change_settings(self, client: PageClient, values: Any) -> None:
        if not isinstance(values, dict):
            raise TypeError("values must be an object")
        try:
            self.settings = with_changes(self.settings, values)
        except MessageError as exc:
            client.offer("settings", self._settings_message(error=f"Not changed: {exc}"))
            return
        error = ""
        try:
            self.store.save(self.settings)
        except OSError as exc:
            error = f"Changed for now, but could not be saved to {self.store.path}: {exc}"
            self.log.error("%s", error)
        self._send([("ui/settings", UserSettings(**as_dict(self.settings)))])
        self._offer_all("settings", self._settings_message(error=error))

    def _teach_request(self, client: PageClient, msg: dict) -> None:
        if msg.get("op") == "capture" and self.views.get(msg.get("frame_seq")) is None:
            client.offer("teach_note", {"type": "teach_note", "text": "That frame is no longer held: capture again."})
            return
        self._teach_count += 1
        try:
            request = teach_request(msg, self.settings.profile, self._teach_shapes, f"t{client.id}-{self._teach_count}")
        except (ValueError, MessageError) as exc:
            client.offer("teach_note", {"type": "teach_note", "text": f"Not sent: {exc}"})
            return
        self._send([("teach/request", request)])

    def _teach_state(self):
        return self._teach if self._clock() - self._teach_at <= TEACH_STALE_S else None

    def _teach_blocks(self) -> str:
        """Why combing must wait for the Teach mode's training, or "" when it need not."""
        state = self._teach_state()
        return COMB_WAITS if state is not None and not state.comb_ok else ""

    # --- periodic (from the loop) -------------------------------------------------------------

    def tick(self) -> None:
        """Every heartbeat period (0.1 s): heartbeat, lapse and timeouts."""
        watched = self.session.watched_client
        client = self.clients.get(watched) if watched is not None else None
        self._send(self.session.tick(self._clock(), client.ping_age() if client is not None else None))
        self._sync_session()

    def every_second(self) -> None:
        self._send([("ui/settings", UserSettings(**as_dict(self.settings)))])
        if self._clock() - self._arm_at > ARM_STALE_S:
            self._offer_all("arm", self._arm_message())
        if self._teach is not None and self._teach_state() is None:
            self._offer_all("teach", state_message(None))
        if self._region is not None and self._clock() - self._region_at > REGION_STALE_S:
            self._region = None
            self._offer_all("region", self._region_message())

    async def next_frame(self, have_seq: int) -> tuple[int, bytes] | None:
        """The newest view as a packet, if its frame differs from `have_seq`; composed at most once
        per frame. None while a pick waits for its answer, for at most `hold_view_s`: on a small
        machine the pages' video (composing, and the browser drawing it) takes cores from the
        planning the person is waiting for."""
        frame = self._frame
        if frame is None or frame.seq == have_seq or self._view_held():
            return None
        async with self._encoding:
            if self._packet is None or self._packet[0] != frame.seq:
                mask = self._mask
                if mask is not None and (mask.mask.shape != frame.rgb.shape[:2]
                                         or frame.stamp_ns - mask.frame_stamp_ns > self.mask_max_age_s * 1e9):
                    mask = None  # a stale mask (segmenter stopped) would show hair where there is none
                packet, view = await asyncio.get_running_loop().run_in_executor(None, compose, frame, mask)
                self.views.add(view)
                self._packet = (frame.seq, packet)
        return self._packet

    # --- internals ----------------------------------------------------------------------------

    def _view_held(self) -> bool:
        since = self.session.planning_since()
        return since is not None and self._clock() - since < self.hold_view_s

    def _send(self, out: list[tuple[str, Message]]) -> None:
        for topic, message in out:
            self._publish(topic, message)

    def _sync_session(self) -> None:
        if self.session.version != self._session_version:
            self._session_version = self.session.version
            self._offer_all("session", self.session.snapshot())

    def _offer_all(self, kind: str, message: dict) -> None:
        if kind == "arm":
            self._arm_sent_at = self._clock()
        for c in self.clients.values():
            c.offer(kind, message)

    def _services_message(self) -> dict:
        h = health(self.alive)
        return {"type": "services", "services": h.services, "blocked": h.blocked, "stop_note": h.stop_note}

    def _settings_message(self, error: str = "") -> dict:
        return {"type": "settings", "values": as_dict(self.settings), "limits": field_limits(), "error": error}

    def _head_message(self) -> dict | None:
        """What the page shows of the head estimate: None when there is none (no head reference)."""
        h, age = self._head, self._clock() - self._head_at
        if h is None or age > HEAD_STALE_S:
            return None
        off = None if self._head_home is None else round(1000 * float(np.linalg.norm(h.centre_m - self._head_home)), 0)
        f = self._frame
        px = project_to_pixels(np.asarray(h.centre_m)[None], f.K, f.T_base_cam) if f is not None and h.ok else []
        return {"ok": h.ok, "reason": h.reason, "off_mm": off,
                "px": [round(float(px[0, 0]), 1), round(float(px[0, 1]), 1)] if len(px) else None}

    def _region_message(self) -> dict:
        """The can-start region for the page: the cells where a stroke can start, and how many were tried."""
        r = self._region
        if r is None:
            return {"type": "region", "known": False}
        ok = np.asarray(r.starts)[np.asarray(r.state) == REGION_OK]
        cells = np.unique(np.floor(ok / r.cell_px).astype(int), axis=0) * r.cell_px
        return {"type": "region", "known": True, "frame_seq": r.frame_seq, "cell_px": r.cell_px, "ok": cells.tolist(),
                "tried": int(np.sum(r.tried)), "probes": len(r.state), "complete": r.complete}

    def _arm_message(self) -> dict:
        a, age = self._arm, self._clock() - self._arm_at
        base = {"type": "arm", "force_limit_n": self.settings.force_limit_n, "last_event": self._last_event,
                "head": self._head_message()}
        if a is None or age > ARM_STALE_S:
            return base | {"known": False, "age_s": None if a is None else round(age, 1)}
        f = self._frame
        comb = comb_pixel(a.q, f.K, f.T_base_cam) if f is not None else None
        applied = a.force_limit_n
        differs = abs(applied - self.settings.force_limit_n) > 0.05 and a.status in ("idle", "stopped")  # a run keeps its own
        self._differs_since = (self._differs_since or self._clock()) if differs else None
        differs = differs and self._clock() - self._differs_since > SETTINGS_SETTLE_S
        return base | {"known": True, "force_limit_n": applied,
                       "settings_warning": (f"The arm applies a force limit of {applied:.1f} N, not the {self.settings.force_limit_n:.1f} N "
                                            "set here: settings reached it from elsewhere. Check who else controls it.") if differs else "",
                       "status": a.status, "force_n": round(a.force_n, 2), "yield_mm": round(1000 * a.yield_m, 1),
                       "progress": round(a.progress, 3),
                       "trajectory_id": a.trajectory_id, "stop_reason": a.stop_reason, "backend": a.backend,
                       "comb_px": None if comb is None else [round(comb[0], 1), round(comb[1], 1)]}
