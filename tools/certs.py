"""`hairbot certs DIR`: a small certificate authority for one robot's bus, and one certificate per role.

    hairbot certs DIR [--hosts NAME,...] [--days 825] [--force | --keep]

DIR receives ca.pem (the authority every process trusts) and ca-key.pem (keep it off the robot's
machines once the certificates are made), router.pem / router-key.pem (valid for localhost,
127.0.0.1, ::1 and every `--hosts` name or address: the names the router is reached by), and
ROLE.pem / ROLE-key.pem for each role of common.access_control (the six services, `client` for
hairbot's terminal commands, `replay`, `app` for other programs: they may stop the arm and listen,
nothing else). The common name of each certificate is its role: the router's access control
grants by it. Copy to each machine ca.pem and the files of the roles that run there.
Keys are written readable by their owner only. Nothing is overwritten without `--force`.
"""

from __future__ import annotations

import argparse
import datetime
import ipaddress
import os
import sys
from pathlib import Path

from common.access_control import ROLES, ROUTER

LOCAL_NAMES = ("localhost", "127.0.0.1", "::1")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("certs", help="make the bus's certificate authority and one certificate per role",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("folder", type=Path)
    p.add_argument("--hosts", default="", help="comma-separated names or addresses the router is reached by, besides this machine's loopback")
    p.add_argument("--days", type=int, default=825, help="how long the role certificates are valid (the authority: 10 years)")
    p.add_argument("--force", action="store_true", help="replace certificates already in the folder")
    p.add_argument("--keep", action="store_true", help="a folder that already holds an authority is left as it is, "
                   "and that is no error (a container's first start makes them, later starts keep them)")
    p.set_defaults(func=run)


def make_certificates(folder: Path, hosts: list[str], days: int = 825) -> list[Path]:
    """Write the authority, the router's and every role's certificate and key; the files written."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    now = datetime.datetime.now(datetime.timezone.utc)
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def save(name: str, key, cert) -> None:
        key_path, cert_path = folder / f"{name}-key.pem", folder / f"{name}.pem"
        fd = os.open(key_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "wb") as out:
            out.write(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()))
        cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
        written.extend([cert_path, key_path])

    def name_of(common_name: str) -> x509.Name:
        return x509.Name([x509.NameAttribute(NameOID.ORGANIZATION_NAME, "hairbot"), x509.NameAttribute(NameOID.COMMON_NAME, common_name)])

    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_name = name_of("hairbot bus authority")
    ca = (x509.CertificateBuilder().subject_name(ca_name).issuer_name(ca_name).public_key(ca_key.public_key())
          .serial_number(x509.random_serial_number()).not_valid_before(now - datetime.timedelta(minutes=5))
          .not_valid_after(now + datetime.timedelta(days=3650))
          .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
          .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True, content_commitment=False,
                                       key_encipherment=False, data_encipherment=False, key_agreement=False,
                                       encipher_only=False, decipher_only=False), critical=True)
          .sign(ca_key, hashes.SHA256()))
    save("ca", ca_key, ca)

    def alt_name(host: str):
        try:
            return x509.IPAddress(ipaddress.ip_address(host))
        except ValueError:
            return x509.DNSName(host)

    for role in (ROUTER, *ROLES):
        key = ec.generate_private_key(ec.SECP256R1())
        names = [alt_name(h) for h in dict.fromkeys([*LOCAL_NAMES, *hosts])] if role == ROUTER else [x509.DNSName(role)]
        cert = (x509.CertificateBuilder().subject_name(name_of(role)).issuer_name(ca_name).public_key(key.public_key())
                .serial_number(x509.random_serial_number()).not_valid_before(now - datetime.timedelta(minutes=5))
                .not_valid_after(now + datetime.timedelta(days=days))
                .add_extension(x509.SubjectAlternativeName(names), critical=False)
                .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False)
                .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
                .sign(ca_key, hashes.SHA256()))
        save(role, key, cert)
    return written


def ensure_certificates(folder: Path, hosts: list[str]) -> bool:
    """Make the folder's certificates unless it already holds an authority; whether it made them.
    `hairbot up` calls it, so one machine's bus is authenticated with nothing to set up."""
    if (folder / "ca.pem").exists():
        return False
    make_certificates(folder, hosts)
    return True


def run(args: argparse.Namespace) -> int:
    if (args.folder / "ca.pem").exists() and args.keep and not args.force:
        print(f"hairbot certs: {args.folder} already holds certificates; kept")
        return 0
    if (args.folder / "ca.pem").exists() and not args.force:
        print(f"hairbot certs: {args.folder} already holds certificates; --force replaces them all "
              "(every machine then needs the new ones)", file=sys.stderr)
        return 2
    hosts = [h.strip() for h in args.hosts.split(",") if h.strip()]
    written = make_certificates(args.folder, hosts, args.days)
    print(f"wrote {len(written)} files to {args.folder}: ca.pem, and a certificate and key for the router and for "
          f"{', '.join(ROLES)}")
    print(f'use them with: [bus] certs_dir = "{args.folder}", connect = ["tls/ROUTER_HOST:7447"]; '
          '[router] listen = ["tls/0.0.0.0:7447"] (docs/deployment.md)')
    return 0
