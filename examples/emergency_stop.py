"""Stop the arm from any program: one well-formed message on arm/stop is enough (docs/bus.md, Stop)."""

import sys
import time

import msgpack
import zenoh
from join_bus import bus_config

with zenoh.open(bus_config()) as session:
    reason = " ".join(sys.argv[1:]) or "stop from examples/emergency_stop.py"
    payload = msgpack.packb({"v": 1, "stamp_ns": time.time_ns(), "seq": 0, "reason": reason, "source": "example"})
    session.put("arm/stop", payload, priority=zenoh.Priority.REAL_TIME, congestion_control=zenoh.CongestionControl.BLOCK)
    print("sent arm/stop:", reason)
