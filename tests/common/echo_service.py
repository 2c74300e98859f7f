"""A tiny second process for the bus tests: answers every PathRequest with a PathCandidate naming it."""

import signal
import sys
import threading

import numpy as np

from common.bus import BusSettings, open_bus
from common.messages import PathCandidate

stop = threading.Event()
signal.signal(signal.SIGTERM, lambda *_: stop.set())
with open_bus(BusSettings(connect=[sys.argv[1]], certs_dir=""), "echo") as bus:
    inbox = bus.inbox("path/request")
    out = bus.publisher("path/candidate")
    while not stop.is_set():
        got = inbox.get(timeout=0.1)
        if got is not None:
            req = got.message
            out.put(PathCandidate(frame_stamp_ns=req.stamp_ns, frame_seq=req.seq, request_id=req.request_id,
                                  path_id=f"echo-{req.request_id}", ok=True, method=req.method,
                                  points=np.array([[req.x, req.y]], dtype=np.float32)))
