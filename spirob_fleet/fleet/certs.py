"""A fleet's TLS certificate authority and per-host certificates, for mutual TLS across hosts.

`spirob-fleet certs ca` makes `<fleet folder>/tls/ca.pem` (and its key, 0600); `spirob-fleet certs
host NAME --host router.lab --host 10.0.0.5` makes NAME.pem and NAME.key.pem signed by it, valid
for those names (and for both ends of a link: serverAuth and clientAuth). EC P-256, made with the
`openssl` command (no Python crypto library needed). A process uses them with a network file:

    tls: {root_ca: …/ca.pem, certificate: …/NAME.pem, private_key: …/NAME.key.pem}

and `tls/<host>:7447` endpoints; every link then requires a certificate of the fleet's CA on both
sides. Copy ca.pem and a host's two files to that host only; the CA key stays where it was made.
"""

from __future__ import annotations

import ipaddress
import os
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

from spirob_fleet.errors import ConfigError

CA_DAYS = 3650
HOST_DAYS = 825


def _openssl(*args: str) -> None:
    exe = shutil.which("openssl")
    if exe is None:
        raise ConfigError("the `openssl` command is not installed", hint="apt-get install openssl")
    done = subprocess.run([exe, *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise ConfigError(f"openssl {args[0]} failed: {done.stderr.strip()[-300:]}")


def make_ca(folder: str | Path, fleet: str) -> Path:
    """The fleet's CA certificate (made once: an existing one is kept)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    os.chmod(folder, 0o700)
    cert, key = folder / "ca.pem", folder / "ca.key.pem"
    if cert.exists() and key.exists():
        return cert
    _openssl("req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes",
             "-keyout", str(key), "-out", str(cert), "-days", str(CA_DAYS), "-subj", f"/CN=spirob {fleet} CA",
             "-addext", "basicConstraints=critical,CA:TRUE",
             "-addext", "keyUsage=critical,keyCertSign,cRLSign")
    os.chmod(key, 0o600)
    return cert


def make_host_cert(folder: str | Path, name: str, hosts: Sequence[str]) -> tuple[Path, Path]:
    """(certificate, private key) of `name`, signed by the fleet's CA in `folder`, valid for `hosts`."""
    folder = Path(folder)
    ca, ca_key = folder / "ca.pem", folder / "ca.key.pem"
    if not (ca.exists() and ca_key.exists()):
        raise ConfigError(f"no fleet CA in {folder}", hint="run `spirob-fleet certs ca` first")
    if not hosts:
        raise ConfigError("a host certificate needs at least one --host name or address")
    sans = []
    for host in hosts:
        try:
            ipaddress.ip_address(host)
            sans.append(f"IP:{host}")
        except ValueError:
            sans.append(f"DNS:{host}")
    cert, key = folder / f"{name}.pem", folder / f"{name}.key.pem"
    with tempfile.TemporaryDirectory() as tmp:
        csr, ext = Path(tmp) / "host.csr", Path(tmp) / "host.ext"
        ext.write_text("basicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature\n"
                       "extendedKeyUsage=serverAuth,clientAuth\n" f"subjectAltName={','.join(sans)}\n")
        _openssl("req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes", "-keyout", str(key),
                 "-out", str(csr), "-subj", f"/CN={name}")
        os.chmod(key, 0o600)
        _openssl("x509", "-req", "-in", str(csr), "-CA", str(ca), "-CAkey", str(ca_key), "-CAcreateserial",
                 "-out", str(cert), "-days", str(HOST_DAYS), "-extfile", str(ext))
    return cert, key
