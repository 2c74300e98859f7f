"""Every schema round-trips; every decoder turns any malformed payload into MessageError only."""

from __future__ import annotations

import dataclasses

import msgpack
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from common import messages as m
from common.errors import MessageError
from common.topics import TOPICS

from .samples import samples

SAMPLES = samples()


def _equal(a, b) -> bool:
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            if x.dtype != y.dtype or x.shape != y.shape or not np.array_equal(x, y):
                return False
        elif x != y:
            return False
    return True


@pytest.mark.parametrize("name", list(TOPICS))
def test_round_trip(name):
    msg = SAMPLES[name]
    back = TOPICS[name].message.decode(msg.encode())
    assert _equal(msg, back)


def test_compressed_frame_round_trip_is_lossless_for_depth_and_close_for_colour():
    frame = SAMPLES["camera/rgbd"]
    smooth = frame.rgb.copy()
    smooth[:] = np.linspace(0, 255, smooth.shape[1], dtype=np.uint8)[None, :, None]
    frame = dataclasses.replace(frame, rgb=smooth)
    back = m.RgbdFrame.decode(frame.encode(compress=True))
    assert np.array_equal(back.depth, frame.depth)
    assert np.abs(back.rgb.astype(int) - frame.rgb).mean() < 3
    mask = SAMPLES["hair/mask"]
    assert np.array_equal(m.HairMask.decode(mask.encode(compress=True)).mask, mask.mask)


def test_empty_arrays_round_trip():
    c = dataclasses.replace(SAMPLES["path/candidate"], ok=False, points=np.zeros((0, 2), np.float32))
    assert m.PathCandidate.decode(c.encode()).points.shape == (0, 2)


def test_envelope_fields_are_required_on_the_wire():
    raw = msgpack.unpackb(SAMPLES["arm/stop"].encode())
    del raw["seq"]
    with pytest.raises(MessageError, match="seq: missing"):
        m.Stop.decode(msgpack.packb(raw))


def test_stop_needs_only_the_envelope():
    stop = m.Stop.decode(msgpack.packb({"v": 1, "stamp_ns": 5, "seq": 0}))
    assert stop.reason == ""


@pytest.mark.parametrize("field,value,why", [
    ("v", 99, "schema version"),
    ("force_n", float("nan"), "not finite"),
    ("force_n", -1.0, "below the minimum"),
    ("status", "dancing", "not one of"),
    ("backend", 3, "expected str"),
    ("q", {"dtype": "float64", "shape": [7], "data": b"\0" * 56}, "shape"),
    ("q", {"dtype": "float32", "shape": [6], "data": b"\0" * 24}, "dtype"),
    ("q", {"dtype": "float64", "shape": [6], "data": b"\0" * 47}, "bytes do not hold"),
    ("q", {"dtype": "float64", "shape": [6], "data": np.full(6, np.nan).tobytes()}, "NaN"),
    ("seq", True, "expected int"),
])
def test_specific_violations_name_the_field(field, value, why):
    raw = msgpack.unpackb(SAMPLES["arm/state"].encode())
    raw[field] = value
    with pytest.raises(MessageError, match=why):
        m.ArmState.decode(msgpack.packb(raw))


def test_huge_declared_array_is_refused_before_allocation():
    raw = msgpack.unpackb(SAMPLES["camera/rgbd"].encode())
    raw["depth"] = {"dtype": "uint16", "shape": [100000, 100000], "data": b""}
    with pytest.raises(MessageError, match="exceed|bad shape"):
        m.RgbdFrame.decode(msgpack.packb(raw))


def test_mismatched_image_shapes_are_refused():
    raw = msgpack.unpackb(SAMPLES["camera/rgbd"].encode())
    raw["depth"] = {"dtype": "uint16", "shape": [4, 4], "data": b"\0" * 32}
    with pytest.raises(MessageError, match="must match"):
        m.RgbdFrame.decode(msgpack.packb(raw))


def test_trajectory_hash_changes_with_content():
    pre = SAMPLES["arm/trajectory"]
    q2 = pre.q.copy()
    q2[3, 2] += 1e-9
    assert m.trajectory_hash(pre.trajectory_id, pre.dt, q2, pre.comb_poses) != pre.content_hash
    assert m.trajectory_hash(pre.trajectory_id, pre.dt, pre.q, pre.comb_poses) == pre.content_hash


wire_values = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**63), 2**64 - 1) | st.floats(allow_nan=True)
    | st.text(max_size=20) | st.binary(max_size=64),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)
fuzz = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _decode_only_message_error(cls, payload: bytes) -> None:
    try:
        cls.decode(payload)
    except MessageError:
        pass


@pytest.mark.parametrize("name", list(TOPICS))
@fuzz
@given(data=st.binary(max_size=256))
def test_fuzz_random_bytes(name, data):
    _decode_only_message_error(TOPICS[name].message, data)


@pytest.mark.parametrize("name", list(TOPICS))
@fuzz
@given(data=st.data())
def test_fuzz_mutated_fields(name, data):
    raw = msgpack.unpackb(SAMPLES[name].encode())
    for field in data.draw(st.lists(st.sampled_from(sorted(raw)), min_size=1, max_size=3, unique=True)):
        action = data.draw(st.sampled_from(["replace", "delete"]))
        if action == "delete":
            del raw[field]
        else:
            raw[field] = data.draw(wire_values)
    _decode_only_message_error(TOPICS[name].message, msgpack.packb(raw, use_bin_type=True))


@pytest.mark.parametrize("name", list(TOPICS))
@fuzz
@given(cut=st.floats(0, 1, exclude_max=True))
def test_fuzz_truncated(name, cut):
    payload = SAMPLES[name].encode()
    with pytest.raises(MessageError):
        TOPICS[name].message.decode(payload[: int(len(payload) * cut)])
