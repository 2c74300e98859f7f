"""`hairbot record` and `hairbot replay`: bus messages to and from MCAP files.

A recording holds the exact payload bytes of every message on the chosen topics, one MCAP channel
per topic (named by topic, without the bus prefix) with message encoding "msgpack" and the topic's
schema registered (encoding "hairbot-fields+json", see `Message.schema`). Chunks are ZSTD-compressed
and written straight to the OS, each followed by a provisional end (DataEnd, a Footer without
summary, the magic) that the next chunk overwrites: a `kill -9` loses at most the chunk being
filled, and what is left is a valid MCAP file that stock readers (mcap's `make_reader`, the `mcap`
CLI) read to its last whole chunk. Closed normally, it ends with the full summary and indexes.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Iterator, NamedTuple

import zenoh
from mcap.data_stream import RecordBuilder
from mcap.exceptions import McapError
from mcap.records import Channel, DataEnd, Footer
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader
from mcap.writer import MCAP0_MAGIC, CompressionType, Writer

from common.bus import BusSettings, open_bus
from common.config import add_config_arguments, config_from_args
from common.errors import HairbotError
from common.topics import TOPICS, topic

SCHEMA_ENCODING = "hairbot-fields+json"
CHUNK_BYTES = 4 * 1024 * 1024
QUEUE_LIMIT = 512  # messages waiting for the writer; beyond this the recorder counts drops
LINGER_S = 0.5  # replay's wait after its last put, before its session closes


class Recorded(NamedTuple):
    topic: str
    log_time_ns: int
    data: bytes


def register(subparsers: argparse._SubParsersAction) -> None:
    rec = subparsers.add_parser("record", help="record bus messages to an MCAP file")
    rec.add_argument("out", metavar="OUT.mcap")
    rec.add_argument("--keys", nargs="+", default=list(TOPICS), metavar="TOPIC", help="topics to record (default: all)")
    rec.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds (0: until Ctrl-C)")
    add_config_arguments(rec)
    rec.set_defaults(func=cmd_record)
    rep = subparsers.add_parser("replay", help="republish an MCAP recording with its original timing")
    rep.add_argument("inp", metavar="IN.mcap")
    rep.add_argument("--rate", type=float, default=1.0, help="speed factor (2: twice as fast)")
    rep.add_argument("--loop", action="store_true", help="start over at the end, until Ctrl-C")
    rep.add_argument("--keys", nargs="+", default=None, metavar="TOPIC", help="only these topics")
    add_config_arguments(rep)
    rep.set_defaults(func=cmd_replay)


class _SealedFile:
    """The recording's file as the MCAP writer sees it. What the writer writes is held until
    `commit`, which writes it in one system call over the previous provisional end, followed by a
    new one, so the file on disk is a complete MCAP file after every commit (the writer writes only
    whole chunks, and the header, schemas and channels before them)."""

    def __init__(self, path: str | Path):
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._data_end = 0  # where the writer's data ends on disk; the provisional end follows it
        self._pending = bytearray()
        builder = RecordBuilder()
        DataEnd(data_section_crc=0).write(builder)  # 0: no CRC (allowed by the spec)
        Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(builder)
        self._provisional_end = builder.end() + MCAP0_MAGIC

    def write(self, data: bytes) -> int:
        self._pending += data
        return len(data)

    def tell(self) -> int:
        return self._data_end + len(self._pending)

    def commit(self, final: bool = False) -> None:
        if not self._pending and not final:
            return
        data = bytes(self._pending) + (b"" if final else self._provisional_end)
        view, at = memoryview(data), self._data_end
        while view:
            written = os.pwrite(self._fd, view, at)
            view, at = view[written:], at + written
        self._data_end += len(self._pending)
        self._pending.clear()
        if final:
            os.ftruncate(self._fd, self._data_end)

    def close(self) -> None:
        self.commit(final=True)
        os.close(self._fd)


class McapRecorder:
    """Writes payloads to MCAP from one thread; `put` may be called from any thread."""

    def __init__(self, path: str | Path, topics: list[str], prefix: str = ""):
        # Not a raw file: mcap's Writer wraps one in a BufferedWriter of its own that it never
        # flushes, so the last few KB (the footer, short messages at the end) were lost at close.
        self._file = _SealedFile(path)
        self._writer = Writer(self._file, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        self._writer.start(profile="hairbot", library="hairbot")
        self._channels: dict[str, int] = {}
        for name in topics:
            t = topic(name)
            schema_id = self._writer.register_schema(
                name=t.message.__name__, encoding=SCHEMA_ENCODING, data=json.dumps(t.message.schema()).encode())
            self._channels[name] = self._writer.register_channel(
                topic=name, message_encoding="msgpack", schema_id=schema_id, metadata={"bus_prefix": prefix})
        self._file.commit()  # a valid, empty recording from the start
        self._queue: queue.Queue[Recorded | None] = queue.Queue(QUEUE_LIMIT)
        self.written = 0
        self.dropped = 0
        self._thread = threading.Thread(target=self._drain, name="mcap-writer", daemon=True)
        self._thread.start()

    def put(self, name: str, data: bytes) -> None:
        try:
            self._queue.put_nowait(Recorded(name, time.time_ns(), data))
        except queue.Full:
            self.dropped += 1

    def _drain(self) -> None:
        seqs = {name: 0 for name in self._channels}
        while (item := self._queue.get()) is not None:
            self._writer.add_message(self._channels[item.topic], log_time=item.log_time_ns, data=item.data,
                                     publish_time=item.log_time_ns, sequence=seqs[item.topic])
            seqs[item.topic] += 1
            self.written += 1
            self._file.commit()  # a chunk the writer has just completed reaches the OS at once (kill -9)

    def close(self) -> None:
        self._queue.put(None)
        self._thread.join()
        self._writer.finish()
        self._file.close()


def read_recording(path: str | Path, topics: set[str] | None = None) -> Iterator[Recorded]:
    """Every message in file order; a file cut short (kill -9) yields what its whole chunks hold."""
    channels: dict[int, Channel] = {}
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if isinstance(record, Footer):
                    return
                if isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, McapMessage):
                    name = channels[record.channel_id].topic
                    if topics is None or name in topics:
                        yield Recorded(name, record.log_time, record.data)
        except (McapError, EOFError, ValueError) as exc:
            print(f"hairbot: {path} ends early ({exc.__class__.__name__}); read up to its last whole chunk", file=sys.stderr)


def _until_signal() -> threading.Event:
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    return stop


def cmd_record(args: argparse.Namespace) -> int:
    try:
        unknown = [k for k in args.keys if k not in TOPICS]
        if unknown:
            raise HairbotError(f"--keys: unknown topic(s) {', '.join(unknown)}; topics: {', '.join(TOPICS)}")
        settings = config_from_args(args).section("bus", BusSettings)
        stop = _until_signal()
        with open_bus(settings, "recorder", alive=False) as bus:
            recorder = McapRecorder(args.out, args.keys, settings.prefix)
            for name in args.keys:
                bus.subscribe_raw(bus.key(name), lambda s, n=name: recorder.put(n, s.payload.to_bytes()))
            print(f"recording {', '.join(args.keys)} to {args.out}; Ctrl-C stops", file=sys.stderr)
            stop.wait(args.duration or None)
            bus.close()  # no callback may run after the writer is closed
            recorder.close()
    except HairbotError as exc:
        print(f"hairbot record: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {recorder.written} messages to {args.out} ({recorder.dropped} dropped: writer too slow)", file=sys.stderr)
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    if not Path(args.inp).is_file():
        print(f"hairbot replay: {args.inp} does not exist", file=sys.stderr)
        return 1
    if args.rate <= 0:
        print("hairbot replay: --rate must be > 0", file=sys.stderr)
        return 2
    try:
        settings = config_from_args(args).section("bus", BusSettings)
        stop = _until_signal()
        with open_bus(settings, "replay", alive=False) as bus:
            count = replay(bus, args.inp, args.rate, args.loop, set(args.keys) if args.keys else None, stop)
            time.sleep(LINGER_S)  # Zenoh has no flush: let the last puts leave before the session closes
    except HairbotError as exc:
        print(f"hairbot replay: {exc}", file=sys.stderr)
        return 1
    print(f"replayed {count} messages", file=sys.stderr)
    return 0


def replay(bus, path: str | Path, rate: float, loop: bool, topics: set[str] | None, stop: threading.Event) -> int:
    """Republish the exact recorded bytes with the recorded gaps divided by `rate`."""
    publishers: dict[str, zenoh.Publisher] = {}
    count = 0
    while not stop.is_set():
        first_log, start = None, time.monotonic()
        for item in read_recording(path, topics):
            if item.topic not in TOPICS:
                continue  # a topic this version does not know
            first_log = item.log_time_ns if first_log is None else first_log
            due = start + (item.log_time_ns - first_log) / 1e9 / rate
            if stop.wait(max(0.0, due - time.monotonic())):
                return count
            if item.topic not in publishers:
                publishers[item.topic] = bus.raw_publisher(item.topic, lossless=True)
            publishers[item.topic].put(item.data)
            count += 1
        if not loop:
            break
    return count
