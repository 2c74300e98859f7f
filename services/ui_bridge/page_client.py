"""One connected page: latest-only outbound slots and one camera frame in flight.

Nothing queues for a slow page. Each kind of update (session, arm, services, settings, pong) has one
slot holding the newest text; a camera frame goes out only after the page has acknowledged drawing
the previous one, and then it is the newest frame there is. A page that stalls falls behind by at
most one message of each kind.
"""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import Awaitable, Callable
from typing import Protocol

SEND_ORDER = ("session", "services", "settings", "arm", "region", "teach", "teach_note", "teach_frame", "pong")  # what the person must see first goes first


class Socket(Protocol):
    async def send_str(self, data: str) -> None: ...
    async def send_bytes(self, data: bytes) -> None: ...


# frame_seq the page has -> (new frame_seq, encoded bytes), or None when nothing newer is ready
NextFrame = Callable[[int], Awaitable[tuple[int, bytes] | None]]


class PageClient:
    def __init__(self, client_id: int, ws: Socket, clock: Callable[[], float] = time.monotonic):
        self.id, self.ws, self._clock = client_id, ws, clock
        self.last_heard = clock()  # any message from the page counts as a ping
        self.frame_ready = True  # no frame in flight
        self.frame_seq = -1  # the last frame sent
        self._slots: dict[str, str] = {}
        self._wake = asyncio.Event()
        self.closed = False

    def heard(self) -> None:
        self.last_heard = self._clock()

    def ping_age(self) -> float:
        return self._clock() - self.last_heard

    def offer(self, kind: str, message: dict) -> None:
        """Replace the pending message of this kind with `message` (sent as JSON)."""
        if kind not in SEND_ORDER:
            raise ValueError(f"unknown update kind {kind!r}; kinds: {', '.join(SEND_ORDER)}")
        self._slots[kind] = json.dumps(message, separators=(",", ":"))
        self._wake.set()

    def frame_acked(self) -> None:
        self.frame_ready = True
        self._wake.set()

    def wake(self) -> None:
        self._wake.set()

    def close(self) -> None:
        self.closed = True
        self._wake.set()

    async def pump(self, next_frame: NextFrame) -> None:
        """Send until `close()`: pending texts in SEND_ORDER, then a frame if the page is ready for one."""
        while not self.closed:
            await self._wake.wait()
            self._wake.clear()
            for kind in SEND_ORDER:
                text = self._slots.pop(kind, None)
                if text is not None and not self.closed:
                    await self.ws.send_str(text)
            if self.frame_ready and not self.closed:
                got = await next_frame(self.frame_seq)
                if got is not None:
                    self.frame_seq, data = got
                    self.frame_ready = False
                    await self.ws.send_bytes(data)
