"""Print the arm's status and comb force from another program, using only zenoh and msgpack.

Run `hairbot up`, then `python examples/watch_arm.py` (schema: docs/bus.md, ArmState).
"""

import msgpack
import zenoh
from join_bus import bus_config

with zenoh.open(bus_config()) as session:
    def show(sample: zenoh.Sample) -> None:
        state = msgpack.unpackb(sample.payload.to_bytes())
        print(f"{state['status']:<9} force {state['force_n']:5.2f} N  trajectory {state['trajectory_id'] or '-'}")

    session.declare_subscriber("arm/state", show)
    input("watching arm/state; press Enter to stop\n")
