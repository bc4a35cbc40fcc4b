"""A secure cell: a CA, a certificate per role, and a Zenoh config per role with mutual TLS
and access control (`gesturearm secure init DIR`).

Roles and what they may put (everything else is denied; the rules sit on the receiving
node, so every node's config carries the whole cell's table):

| role | may put | may declare a liveliness token |
| --- | --- | --- |
| `perception` | `gesturearm/<cell>/perception/**` | `alive/perception` |
| `controller` | `gesturearm/<cell>/robot/state`, `robot/cell` | `alive/controller` |
| `operator` | `gesturearm/<cell>/robot/command` | `alive/operator` |
| `observer` | nothing (it may subscribe to everything) | no |
| `router` | forwards what the others put (a node trusts what its router forwards) | no |

Every role may declare subscribers and liveliness subscribers on the cell's keys. A node
is identified by its certificate's common name, `gesturearm-<cell>-<role>`, signed by the
cell's CA; TLS is mutual (client certificates required), and the listener's name is
checked on connect (its certificate names the `--host`s).
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import json
import os
from pathlib import Path

from bridge.errors import GesturearmError
from bridge.keys import Keys

ROLES = ("perception", "controller", "operator", "observer", "router")
# key (relative to gesturearm/<cell>/) each role may put
PUTS = {"perception": ["perception/**"], "controller": ["robot/state", "robot/cell"],
        "operator": ["robot/command"]}
DECLARATIONS = ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"]


def common_name(cell: str, role: str) -> str:
    """The certificate common name of `role` in `cell`."""
    return f"gesturearm-{cell}-{role}"


def _key():
    from cryptography.hazmat.primitives.asymmetric import ec

    return ec.generate_private_key(ec.SECP256R1())


def _write_key(path: Path, key) -> None:
    from cryptography.hazmat.primitives import serialization

    path.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                       serialization.NoEncryption()))
    os.chmod(path, 0o600)


def _cert(subject_cn: str, key, issuer_cn: str, issuer_key, ca: bool, hosts: list[str], days: int):
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    now = dt.datetime.now(dt.timezone.utc)
    b = (x509.CertificateBuilder()
         .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, subject_cn)]))
         .issuer_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, issuer_cn)]))
         .public_key(key.public_key()).serial_number(x509.random_serial_number())
         .not_valid_before(now - dt.timedelta(minutes=5)).not_valid_after(now + dt.timedelta(days=days))
         .add_extension(x509.BasicConstraints(ca=ca, path_length=0 if ca else None), critical=True))
    if ca:
        b = b.add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True,
                                          content_commitment=False, key_encipherment=False,
                                          data_encipherment=False, key_agreement=False,
                                          encipher_only=False, decipher_only=False), critical=True)
    else:
        names = []
        for h in hosts:
            try:
                names.append(x509.IPAddress(ipaddress.ip_address(h)))
            except ValueError:
                names.append(x509.DNSName(h))
        b = (b.add_extension(x509.SubjectAlternativeName(names), critical=False)
             .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH,
                                                   ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False))
    return b.sign(issuer_key, hashes.SHA256())


def _acl(cell: str) -> dict:
    keys = Keys(cell)
    base = keys.all[: -len("/**")]
    cn = {r: common_name(cell, r) for r in ROLES}
    rules = [
        {"id": "declare", "permission": "allow", "flows": ["ingress", "egress"], "messages": DECLARATIONS,
         "key_exprs": [keys.all]},
        # a node sends what it likes; the receiver's ingress rules decide what it takes
        {"id": "send", "permission": "allow", "flows": ["egress"],
         "messages": ["put", "delete", "liveliness_token"], "key_exprs": [keys.all]},
        {"id": "forwarded", "permission": "allow", "flows": ["ingress"],
         "messages": ["put", "liveliness_token"], "key_exprs": [keys.all]},
    ]
    policies = [{"rules": ["declare", "send"], "subjects": list(ROLES)},
                {"rules": ["forwarded"], "subjects": ["router"]}]
    for role, puts in PUTS.items():
        rules.append({"id": f"{role}_puts", "permission": "allow", "flows": ["ingress"], "messages": ["put"],
                      "key_exprs": [f"{base}/{k}" for k in puts]})
        rules.append({"id": f"{role}_alive", "permission": "allow", "flows": ["ingress"],
                      "messages": ["liveliness_token"], "key_exprs": [keys.alive(role)]})
        policies.append({"rules": [f"{role}_puts", f"{role}_alive"], "subjects": [role]})
    return {"enabled": True, "default_permission": "deny", "rules": rules,
            "subjects": [{"id": r, "cert_common_names": [cn[r]]} for r in ROLES], "policies": policies}


def role_config(directory: Path, cell: str, role: str) -> dict:
    """The Zenoh config of `role` (mutual TLS with its certificate, the cell's ACL)."""
    d = Path(directory).resolve()
    tls = {"root_ca_certificate": str(d / "ca.pem"),
           "listen_private_key": str(d / f"{role}.key"), "listen_certificate": str(d / f"{role}.pem"),
           "connect_private_key": str(d / f"{role}.key"), "connect_certificate": str(d / f"{role}.pem"),
           "enable_mtls": True, "verify_name_on_connect": True}
    return {"mode": "router" if role == "router" else "peer",
            "scouting": {"multicast": {"enabled": False}},
            "transport": {"link": {"tls": tls}},
            "access_control": _acl(cell)}


def init_secure(directory: Path, cell: str = "default", hosts: list[str] | None = None,
                days: int = 365) -> list[Path]:
    """Write ca.pem/ca.key, <role>.pem/.key and <role>.json5 for every role; returns the files.

    Refuses a folder that already holds a CA (a new CA would lock every deployed node out).
    """
    Keys(cell)  # a valid cell name
    d = Path(directory)
    if (d / "ca.pem").exists():
        raise GesturearmError(f"{d} already holds a CA (ca.pem); use another folder or remove it")
    hosts = hosts or ["localhost", "127.0.0.1"]
    d.mkdir(parents=True, exist_ok=True)
    from cryptography.hazmat.primitives import serialization

    ca_key = _key()
    ca_cn = f"gesturearm-{cell}-ca"
    ca = _cert(ca_cn, ca_key, ca_cn, ca_key, True, [], days * 5)
    written = [d / "ca.pem", d / "ca.key"]
    (d / "ca.pem").write_bytes(ca.public_bytes(serialization.Encoding.PEM))
    _write_key(d / "ca.key", ca_key)
    for role in ROLES:
        key = _key()
        cert = _cert(common_name(cell, role), key, ca_cn, ca_key, False, hosts, days)
        (d / f"{role}.pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))
        _write_key(d / f"{role}.key", key)
        (d / f"{role}.json5").write_text(json.dumps(role_config(d, cell, role), indent=2) + "\n")
        written += [d / f"{role}.pem", d / f"{role}.key", d / f"{role}.json5"]
    return written
