"""Signatures on the messages that move the arm: each receiver's own check of who sent them.

The router's access control drops a put on `arm/trajectory` by anyone but the trajectory service
(common/access_control.py). The receivers do not rely on the router alone (a router run without
its rules, a misconfigured one, a bus joined peer to peer): on a bus with certificates, a topic
marked `signed` in common/topics.py is signed by its publisher with its role's key, and every
subscriber drops a message that is not signed by one of the topic's publishers (`Verifier`).
Those are the preview (`arm/trajectory`, by the trajectory service), the decision (`arm/decision`,
by the bridge or the terminal client) and the user's settings (`ui/settings`, by the bridge).

What is signed (`signed_bytes`): every field but `seq` and the signature itself, arrays by their
SHA-256, as canonical JSON; the stamp is in it, so a signed message cannot be made younger.
ECDSA P-256 with SHA-256. On this 2-core machine (25 Dec, a timeit loop of 300): a decision 0.06 ms
to sign and 0.12 ms to verify, a preview of 2,000 samples 0.34 ms each (hashing its arrays).
"""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import json
from pathlib import Path

import numpy as np
from cryptography import x509
from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import hashes
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.hazmat.primitives.serialization import load_pem_private_key
from cryptography.x509.oid import NameOID

from common.errors import ConfigError, MessageError
from common.wire import Message

UNSIGNED = ("seq", "signature")


def signed_bytes(message: Message) -> bytes:
    """The canonical bytes a signature covers."""
    fields = {}
    for f in dataclasses.fields(message):
        if f.name in UNSIGNED:
            continue
        value = getattr(message, f.name)
        if isinstance(value, np.ndarray):
            data = np.ascontiguousarray(value)
            value = [str(data.dtype), list(data.shape), hashlib.sha256(data.tobytes()).hexdigest()]
        fields[f.name] = value
    return json.dumps([type(message).__name__, fields], sort_keys=True, separators=(",", ":")).encode()


def _folder(certs_dir: str) -> Path:
    return Path(certs_dir).expanduser()


class Signer:
    """Signs with one role's key (certs_dir/ROLE-key.pem)."""

    def __init__(self, certs_dir: str, role: str):
        path = _folder(certs_dir) / f"{role}-key.pem"
        try:
            self._key = load_pem_private_key(path.read_bytes(), password=None)
        except (OSError, ValueError) as exc:
            raise ConfigError(f"[bus] certs_dir: cannot read {path} to sign as {role!r} ({exc}); make the certificates "
                              f"with `hairbot certs`") from None
        self.role = role

    def sign(self, message: Message) -> str:
        return self._key.sign(signed_bytes(message), ec.ECDSA(hashes.SHA256())).hex()


class Verifier:
    """Checks a message's signature against the certificates of the roles allowed to send it. A
    role's certificate (certs_dir/ROLE.pem: the public half only) must be issued by the robot's
    authority (certs_dir/ca.pem), for that role, and be valid now."""

    def __init__(self, certs_dir: str):
        self._folder = _folder(certs_dir)
        try:
            self._ca = x509.load_pem_x509_certificate((self._folder / "ca.pem").read_bytes())
        except (OSError, ValueError) as exc:
            raise ConfigError(f"[bus] certs_dir: cannot read the authority {self._folder / 'ca.pem'} ({exc})") from None
        self._keys: dict[str, object] = {}

    def _public_key(self, role: str):
        if role not in self._keys:
            path = self._folder / f"{role}.pem"
            try:
                cert = x509.load_pem_x509_certificate(path.read_bytes())
                cert.verify_directly_issued_by(self._ca)
            except OSError:
                raise ConfigError(f"[bus] certs_dir has no {path.name}: this process checks who sends what {role!r} "
                                  f"sends; copy that certificate (not its key) from the `hairbot certs` folder") from None
            except Exception as exc:  # a certificate of another authority, or not one at all
                raise ConfigError(f"[bus] certs_dir: {path} is not a certificate of this robot's authority ({exc})") from None
            names = [a.value for a in cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)]
            now = datetime.datetime.now(datetime.timezone.utc)
            if names != [role] or not cert.not_valid_before_utc <= now <= cert.not_valid_after_utc:
                raise ConfigError(f"[bus] certs_dir: {path} is not {role!r}'s valid certificate (common name {names}, "
                                  f"valid {cert.not_valid_before_utc:%Y-%m-%d} to {cert.not_valid_after_utc:%Y-%m-%d})")
            self._keys[role] = cert.public_key()
        return self._keys[role]

    def preload(self, roles: tuple[str, ...]) -> None:
        """Load these roles' certificates now (a missing one is a ConfigError at start, not later)."""
        for role in roles:
            self._public_key(role)

    def signer_of(self, message: Message, roles: tuple[str, ...]) -> str:
        """The role among `roles` whose signature the message carries; MessageError if none."""
        signature = getattr(message, "signature", "")
        if not signature:
            raise MessageError(f"{type(message).__name__}: not signed (only {', '.join(roles)} may send it)")
        try:
            raw = bytes.fromhex(signature)
        except ValueError:
            raise MessageError(f"{type(message).__name__}: the signature is not hex") from None
        data = signed_bytes(message)
        for role in roles:
            try:
                self._public_key(role).verify(raw, data, ec.ECDSA(hashes.SHA256()))
                return role
            except InvalidSignature:
                continue
        raise MessageError(f"{type(message).__name__}: not signed by {' or '.join(roles)}: dropped")
