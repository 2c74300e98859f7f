"""How another program joins hairbot's bus, with only zenoh: the router's endpoint and, on the
default TLS bus, a certificate of the machine's own authority. `hairbot up` makes that authority on
its first start in ~/.local/state/hairbot/certs; `app.pem` is the role for other programs (they
may listen to everything and stop the arm; the router drops anything else they send).

HAIRBOT_ROUTER (default tls/127.0.0.1:7447) and HAIRBOT_CERTS (the certificates' folder) change them;
a plain router (`[bus] certs_dir = ""`) takes a tcp/ endpoint and no certificate.
"""

import json
import os

import zenoh

ROUTER = os.environ.get("HAIRBOT_ROUTER", "tls/127.0.0.1:7447")
CERTS = os.path.expanduser(os.environ.get("HAIRBOT_CERTS", "~/.local/state/hairbot/certs"))


def bus_config(role: str = "app") -> zenoh.Config:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([ROUTER]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    if ROUTER.startswith("tls/"):  # mutual TLS: the router proves it is this robot's, and so does this program
        conf.insert_json5("transport/link/tls", json.dumps({
            "root_ca_certificate": f"{CERTS}/ca.pem", "connect_certificate": f"{CERTS}/{role}.pem",
            "connect_private_key": f"{CERTS}/{role}-key.pem", "enable_mtls": True}))
    return conf
