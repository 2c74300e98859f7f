"""Generates docs/bus.md (the public bus API) and config/hairbot.example.toml from the code.

`python -m tools.docs` rewrites both; a test fails when either is out of date.
"""

from __future__ import annotations

import json
from pathlib import Path

from common.bus import BusSettings, RouterSettings
from common.config import settings_doc
from common.runtime import LogSettings, PrioritySettings
from common.topics import TOPICS, QoS
from services import SERVICES, main_module

REPO = Path(__file__).resolve().parents[1]
QOS_TEXT = {
    QoS.STREAM: "latest-only: best effort, express, dropped under congestion, subscribers keep the newest (priority data)",
    QoS.COMMAND: "reliable, blocks under congestion, express, in order (priority interactive-high)",
    QoS.STOP: "reliable, express, highest priority (real-time)",
}

BUS_INTRO = """# The bus: keys, messages and QoS

This page is generated from `common/topics.py` and `common/messages.py` by `python -m tools.docs`;
it is the public API other assistive apps program against.

## Joining

Every process is a Zenoh client of one router (`hairbot up` starts it on `tls/127.0.0.1:7447`;
in docker-compose it is the `zenoh` container), multicast scouting off. The bus is TLS with mutual
authentication: a program joins with a certificate of the robot's own authority, which `hairbot up`
makes on its first start in `~/.local/state/hairbot/certs` (`hairbot certs` for other machines,
[deployment.md](deployment.md)). Other programs use the `app` certificate: they may subscribe to
every key and send `arm/stop`; the router drops anything else they send.
[examples/join_bus.py](../examples/join_bus.py) is the whole of it:

```python
import json, os, zenoh, msgpack
certs = os.path.expanduser("~/.local/state/hairbot/certs")
conf = zenoh.Config()
conf.insert_json5("mode", '"client"')
conf.insert_json5("connect/endpoints", '["tls/127.0.0.1:7447"]')
conf.insert_json5("transport/link/tls", json.dumps({
    "root_ca_certificate": f"{certs}/ca.pem", "connect_certificate": f"{certs}/app.pem",
    "connect_private_key": f"{certs}/app-key.pem", "enable_mtls": True}))
with zenoh.open(conf) as session:
    sub = session.declare_subscriber("hair/mask", lambda s: print(msgpack.unpackb(s.payload.to_bytes())["frame_seq"]))
    input("press Enter to stop")
```

Keys are `[PREFIX/]TOPIC`: with `[bus] prefix = "lab/jaco1"` the mask is on `lab/jaco1/hair/mask`
(one robot per prefix). Each running service holds a liveliness token `[PREFIX/]alive/SERVICE`.

## Encoding

Every payload is a MessagePack map with at least `v` (schema version), `stamp_ns` (int, ns since the
Unix epoch, when the content was produced) and `seq` (per publisher). Anything computed from a camera
frame carries that frame's `frame_stamp_ns` and `frame_seq`. An array is a map
`{"dtype": "uint8", "shape": [480, 640, 3], "data": <bytes, C order>}`; with `[bus] compress_images = true`
image fields marked *jpeg* or *png* are sent as `{"enc": "jpeg"|"png", "data": <file bytes>}` instead.
Receivers validate every field; a malformed message is counted, logged and dropped, never acted on.
Angles are radians, joint angles in the Kinova SDK's convention; lengths metres; poses 4x4 matrices
into the robot base frame (z up); pixels (x right, y down) of the colour image.
"""


def bus_markdown() -> str:
    out = [BUS_INTRO, "## Topics\n", "| key | message | QoS | published by | subscribed by |", "|---|---|---|---|---|"]
    for t in TOPICS.values():
        out.append(f"| `{t.name}` | [{t.message.__name__}](#{t.message.__name__.lower()}) | {t.qos.value} | "
                   f"{', '.join(t.publishers)} | {', '.join(t.subscribers)} |")
    out += ["", "QoS classes: " + "; ".join(f"**{q.value}**: {text}" for q, text in QOS_TEXT.items()) + ".", ""]
    for t in TOPICS.values():
        schema = t.message.schema()
        signed = (" **Signed**: on a bus with certificates its publisher signs it (`signature`) and every subscriber "
                  "drops it unless one of the publishers above did (common/signing.py).") if t.signed else ""
        out += [f"### {schema['name']}", "", f"Key `{t.name}`, version {schema['version']}. {schema['doc']} {t.doc}{signed}", "",
                "| field | type | constraints | meaning |", "|---|---|---|---|"]
        for name, f in schema["fields"].items():
            cons = []
            if "choices" in f:
                cons.append(" / ".join(f["choices"]))
            if f.get("lo") is not None or f.get("hi") is not None:
                cons.append(f"[{_num(f.get('lo'))}, {_num(f.get('hi'))}]")
            if f.get("compress"):
                cons.append(f"{f['compress']} when compressed")
            if f.get("optional"):
                cons.append("optional")
            out.append(f"| `{name}` | `{f['type']}` | {', '.join(cons)} | {f.get('doc', '')} |")
        out.append("")
    return "\n".join(out)


def _num(v) -> str:
    if v is None:
        return ""
    return f"{v:g}" if abs(v) < 1e15 else "max"


def _toml_value(v) -> str:
    return json.dumps(v) if not isinstance(v, bool) else ("true" if v else "false")


def example_config() -> str:
    from common.jaco.safety_settings import SafetySettings
    from sim_world.settings import SimSettings

    sections = [("bus", BusSettings), ("router", RouterSettings), ("log", LogSettings), ("priority", PrioritySettings),
                ("sim", SimSettings),
                ("safety", SafetySettings)]
    sections += [(name, main_module(name).Settings) for name in SERVICES]
    out = ["# The hairbot deployment config: every setting with its default. Generated by `python -m tools.docs`.",
           "# Use it with `hairbot up --config FILE`; override one value with `--set section.key=value`",
           "# or the env var HAIRBOT__SECTION__KEY=value. ([rerun] is set by `hairbot up --rerun ...`.)", ""]
    for name, cls in sections:
        out.append(f"[{name}]")
        if cls.__doc__:
            out.append(f"# {cls.__doc__.strip().splitlines()[0].removeprefix(f'[{name}]: ')}")
        for key, default, doc in settings_doc(cls):
            if doc:
                out.append(f"# {doc}")
            out.append(f"{key} = {_toml_value(default)}")
        out.append("")
    return "\n".join(out)


OUTPUTS = {"docs/bus.md": bus_markdown, "config/hairbot.example.toml": example_config}


if __name__ == "__main__":
    for rel, make in OUTPUTS.items():
        (REPO / rel).write_text(make())
        print(f"wrote {rel}")
