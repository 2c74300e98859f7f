"""Print the arm's status and comb force from another program, using only zenoh and msgpack.

Run `hairbot up`, then `python examples/watch_arm.py` (schema: docs/bus.md, ArmState).
"""

import msgpack
import zenoh

conf = zenoh.Config()
conf.insert_json5("mode", '"client"')
conf.insert_json5("connect/endpoints", '["tcp/127.0.0.1:7447"]')
conf.insert_json5("scouting/multicast/enabled", "false")

with zenoh.open(conf) as session:
    def show(sample: zenoh.Sample) -> None:
        state = msgpack.unpackb(sample.payload.to_bytes())
        print(f"{state['status']:<9} force {state['force_n']:5.2f} N  trajectory {state['trajectory_id'] or '-'}")

    session.declare_subscriber("arm/state", show)
    input("watching arm/state; press Enter to stop\n")
