"""MessagePack encoding of typed, versioned message dataclasses, validated on decode.

A message class is a keyword-only dataclass deriving from `Message`. Its fields' annotations and
`spec(...)` metadata are the schema: the generic codec here encodes them to a MessagePack map and
checks every type, shape, dtype and range on the way back. Anything wrong raises `MessageError`,
the only error a decoder raises.

Arrays travel as {"dtype", "shape", "data"} maps (raw bytes, zero-copy on decode). Image fields
marked `compress="jpeg"` (colour) or `compress="png"` (lossless, 8/16-bit) travel as {"enc", "data"}
when a message is encoded with `compress=True`, for links between machines.
"""

from __future__ import annotations

import dataclasses
import math
import time
import typing
from dataclasses import dataclass, field
from typing import Any, ClassVar, Self

import msgpack
import numpy as np

from common.errors import MessageError

MAX_PAYLOAD = 64 * 1024 * 1024  # no message of ours is near this; bigger payloads are refused unread
MAX_STR = 4096
MAX_LIST = 4096
_INT64 = (-(2**63), 2**63 - 1)
_ENVELOPE = ("stamp_ns", "seq")  # required on the wire even though the dataclass has defaults


@dataclass(frozen=True)
class Spec:
    """Constraints of one field, given with `spec(...)`."""

    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] | None = None
    max_len: int = MAX_STR
    dtype: str | None = None  # arrays: the exact numpy dtype name
    shape: tuple[int | None, ...] | None = None  # arrays: None = any size on that axis
    max_elems: int = 640 * 480 * 4
    compress: str | None = None  # "jpeg" or "png" for image arrays
    doc: str = ""


def spec(default: Any = dataclasses.MISSING, **kwargs: Any) -> Any:
    """A dataclass field with constraints; `default` may be a value or a zero-argument factory."""
    meta = {"spec": Spec(**kwargs)}
    if callable(default) and not isinstance(default, (int, float, str, bool)):
        return field(default_factory=default, metadata=meta)
    return field(default=default, metadata=meta)


def _fail(cls: type, name: str, why: str) -> MessageError:
    return MessageError(f"{cls.__name__}.{name}: {why}")


@dataclass(kw_only=True)
class Message:
    """Envelope every message carries: schema version, production time (ns since the Unix epoch), sequence."""

    VERSION: ClassVar[int] = 1

    stamp_ns: int = spec(time.time_ns, lo=0, hi=_INT64[1], doc="when the content was produced, ns since the Unix epoch")
    seq: int = spec(0, lo=0, hi=_INT64[1], doc="per-publisher sequence number, set by the publisher")

    def check(self) -> None:
        """Cross-field checks (shapes that must agree); override and raise MessageError."""

    def encode(self, compress: bool = False) -> bytes:
        out: dict[str, Any] = {"v": self.VERSION}
        for f in dataclasses.fields(self):
            out[f.name] = _encode_value(getattr(self, f.name), spec_of(f), compress)
        return msgpack.packb(out, use_bin_type=True)

    @classmethod
    def decode(cls, payload: bytes | bytearray | memoryview) -> Self:
        if len(payload) > MAX_PAYLOAD:
            raise MessageError(f"{cls.__name__}: payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}")
        try:
            raw = msgpack.unpackb(
                payload, raw=False, strict_map_key=True, max_bin_len=MAX_PAYLOAD,
                max_str_len=MAX_STR * 4, max_array_len=MAX_LIST * 4, max_map_len=256,
            )
        except Exception as exc:  # msgpack raises a zoo of types for bad bytes
            raise MessageError(f"{cls.__name__}: not a MessagePack payload ({exc.__class__.__name__}: {exc})") from None
        if not isinstance(raw, dict):
            raise MessageError(f"{cls.__name__}: expected a map, got {type(raw).__name__}")
        version = raw.get("v")
        if type(version) is not int or version != cls.VERSION:
            raise MessageError(f"{cls.__name__}: schema version {version!r} not supported (expected {cls.VERSION})")
        values = {}
        for f, hint in _fields(cls):
            if f.name not in raw:
                if f.name in _ENVELOPE or _has_no_default(f):
                    raise _fail(cls, f.name, "missing")
                continue
            values[f.name] = validate_value(cls, f.name, raw[f.name], hint, spec_of(f))
        msg = cls(**values)
        msg.check()
        return msg

    @classmethod
    def schema(cls) -> dict[str, Any]:
        """A plain description of the wire format (for docs and MCAP schema records)."""
        fields_out = {"v": {"type": "int", "doc": f"schema version, {cls.VERSION}"}}
        for f, hint in _fields(cls):
            s = spec_of(f)
            entry: dict[str, Any] = {"type": _type_name(hint, s)}
            for attr in ("lo", "hi", "choices", "compress"):
                if getattr(s, attr) is not None:
                    entry[attr] = list(getattr(s, attr)) if attr == "choices" else getattr(s, attr)
            if f.name not in _ENVELOPE and not _has_no_default(f):
                entry["optional"] = True
            if s.doc:
                entry["doc"] = s.doc
            fields_out[f.name] = entry
        return {"name": cls.__name__, "version": cls.VERSION, "doc": (cls.__doc__ or "").strip(), "fields": fields_out}


_FIELDS_CACHE: dict[type, list[tuple[dataclasses.Field, Any]]] = {}


def _fields(cls: type) -> list[tuple[dataclasses.Field, Any]]:
    if cls not in _FIELDS_CACHE:
        hints = typing.get_type_hints(cls)
        _FIELDS_CACHE[cls] = [(f, hints[f.name]) for f in dataclasses.fields(cls)]
    return _FIELDS_CACHE[cls]


def _has_no_default(f: dataclasses.Field) -> bool:
    return f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING


def spec_of(f: dataclasses.Field) -> Spec:
    return f.metadata.get("spec", Spec())


def _type_name(hint: Any, s: Spec) -> str:
    if hint is np.ndarray:
        shape = ",".join("N" if d is None else str(d) for d in (s.shape or ()))
        return f"array[{s.dtype}]({shape})"
    return getattr(hint, "__name__", None) or str(hint).replace("typing.", "")


def _encode_value(value: Any, s: Spec, compress: bool) -> Any:
    if isinstance(value, np.ndarray):
        if compress and s.compress:
            from common import image_codec  # cv2 only where compression is used

            return {"enc": s.compress, "data": image_codec.compress(value, s.compress)}
        arr = np.ascontiguousarray(value)
        # A memoryview is packed as bin without the extra copy tobytes() would make.
        data = memoryview(arr).cast("B") if arr.size else b""
        return {"dtype": arr.dtype.name, "shape": list(arr.shape), "data": data}
    if isinstance(value, (list, tuple)):
        return list(value)
    return value


def validate_value(cls: type, name: str, value: Any, hint: Any, s: Spec) -> Any:
    if hint is np.ndarray:
        return _decode_array(cls, name, value, s)
    if hint is bool:
        if type(value) is not bool:
            raise _fail(cls, name, f"expected bool, got {type(value).__name__}")
        return value
    if hint is int:
        if type(value) is not int:
            raise _fail(cls, name, f"expected int, got {type(value).__name__}")
        _check_range(cls, name, value, s)
        return value
    if hint is float:
        if type(value) not in (int, float):
            raise _fail(cls, name, f"expected float, got {type(value).__name__}")
        value = float(value)
        if not math.isfinite(value):
            raise _fail(cls, name, "not finite")
        _check_range(cls, name, value, s)
        return value
    if hint is str:
        return _decode_str(cls, name, value, s)
    if typing.get_origin(hint) is list and typing.get_args(hint) == (str,):
        if not isinstance(value, list) or len(value) > MAX_LIST:
            raise _fail(cls, name, f"expected a list of at most {MAX_LIST} strings")
        return [_decode_str(cls, name, v, s) for v in value]
    if typing.get_origin(hint) is dict and typing.get_args(hint)[0] is str:
        if not isinstance(value, dict) or len(value) > 64:
            raise _fail(cls, name, "expected a map of at most 64 entries")
        return {_decode_str(cls, name, k, Spec(max_len=64)): _decode_scalar(cls, name, v, typing.get_args(hint)[1])
                for k, v in value.items()}
    raise _fail(cls, name, f"unsupported field type {hint!r}")  # a schema bug, caught by the round-trip tests


def _decode_scalar(cls: type, name: str, value: Any, hint: Any) -> Any:
    """A map value: float, or (for Scalar maps) also bool or a short str."""
    allowed = typing.get_args(hint) or (hint,)
    if bool in allowed and type(value) is bool:
        return value
    if str in allowed and type(value) is str:
        return _decode_str(cls, name, value, Spec(max_len=256))
    if float in allowed and type(value) is not bool:
        return validate_value(cls, name, value, float, Spec())
    raise _fail(cls, name, f"map value of type {type(value).__name__} not allowed")


def _decode_str(cls: type, name: str, value: Any, s: Spec) -> str:
    if type(value) is not str:
        raise _fail(cls, name, f"expected str, got {type(value).__name__}")
    if len(value) > s.max_len:
        raise _fail(cls, name, f"string longer than {s.max_len}")
    if s.choices is not None and value not in s.choices:
        raise _fail(cls, name, f"{value!r} is not one of {', '.join(s.choices)}")
    return value


def _check_range(cls: type, name: str, value: float, s: Spec) -> None:
    if s.lo is not None and value < s.lo:
        raise _fail(cls, name, f"{value} is below the minimum {s.lo}")
    if s.hi is not None and value > s.hi:
        raise _fail(cls, name, f"{value} is above the maximum {s.hi}")


def _decode_array(cls: type, name: str, value: Any, s: Spec) -> np.ndarray:
    if not isinstance(value, dict):
        raise _fail(cls, name, f"expected an array map, got {type(value).__name__}")
    if "enc" in value:
        if value["enc"] != s.compress or not isinstance(value.get("data"), bytes):
            raise _fail(cls, name, f"encoding {value.get('enc')!r} not allowed here")
        from common import image_codec

        try:
            arr = image_codec.decompress(value["data"], value["enc"])
        except ValueError as exc:
            raise _fail(cls, name, str(exc)) from None
    else:
        dtype, shape, data = value.get("dtype"), value.get("shape"), value.get("data")
        if dtype != s.dtype:
            raise _fail(cls, name, f"dtype {dtype!r}, expected {s.dtype}")
        if not isinstance(shape, list) or not all(type(d) is int and 0 <= d <= s.max_elems for d in shape):
            raise _fail(cls, name, f"bad shape {shape!r}")
        if not isinstance(data, bytes):
            raise _fail(cls, name, "data must be bytes")
        count = math.prod(shape)
        if count > s.max_elems:
            raise _fail(cls, name, f"{count} elements exceed the limit {s.max_elems}")
        if len(data) != count * np.dtype(dtype).itemsize:
            raise _fail(cls, name, f"{len(data)} bytes do not hold shape {shape} of {dtype}")
        arr = np.frombuffer(data, dtype=dtype).reshape(shape)
    if arr.dtype.name != s.dtype:
        raise _fail(cls, name, f"dtype {arr.dtype.name}, expected {s.dtype}")
    if s.shape is not None and (arr.ndim != len(s.shape) or any(
            want is not None and got != want for got, want in zip(arr.shape, s.shape))):
        raise _fail(cls, name, f"shape {arr.shape}, expected {tuple('N' if d is None else d for d in s.shape)}")
    if arr.dtype.kind == "f" and not np.isfinite(arr).all():
        raise _fail(cls, name, "contains NaN or infinity")
    if (s.lo is not None or s.hi is not None) and arr.size:
        if (s.lo is not None and arr.min() < s.lo) or (s.hi is not None and arr.max() > s.hi):
            raise _fail(cls, name, f"values outside [{s.lo}, {s.hi}]")
    return arr
