"""Another program using hair/mask: only zenoh, msgpack, numpy and the schema in docs/bus.md."""
import msgpack
import numpy as np
import zenoh
from join_bus import bus_config


def on_mask(sample):
    m = msgpack.unpackb(sample.payload.to_bytes())
    mask = np.frombuffer(m["mask"]["data"], np.uint8).reshape(m["mask"]["shape"])
    face = np.frombuffer(m["face"]["data"], np.uint8).reshape(m["face"]["shape"])  # schema version 2 on
    print(f"frame {m['frame_seq']}: {mask.mean():.1%} hair, {face.mean():.1%} face, "
          f"plane normal {np.frombuffer(m['plane_normal']['data']).round(2)}")


with zenoh.open(bus_config()) as session:
    session.declare_subscriber("hair/mask", on_mask)
    input("watching hair/mask; Enter stops\n")
