"""`spirob-fleet acl`, and how every fleet command finds its credentials (secure by default).

A router (`up`, `router`) makes the fleet's credentials on first use and applies the ACL generated
from the device list, unless `--insecure`. Every other process (agents, drone processes, status, cmd,
missions, teleop) authenticates with `--credentials FILE`, or with its user's file in the fleet's
folder when there is one (operator.json; agent_<device>.json), or, with `--insecure`, not at all.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

INSECURE_WARNING = (
    "WARNING: --insecure: no authentication, no access control. Anyone who can reach {where} can read "
    "every device, command it, e-stop the fleet and pose as a device. Use this on an isolated lab bench only."
)


def add_security_args(g: Any) -> None:
    """--credentials, --config-dir and --insecure on a parser (or argument group)."""
    g.add_argument("--credentials", metavar="FILE",
                   help="this process's Zenoh user file (default: its user's file in the fleet's folder)")
    g.add_argument("--config-dir", metavar="DIR",
                   help="folder of the fleets' credentials (default $SPIROB_FLEET_CONFIG_DIR or "
                        "~/.config/spirob-fleet)")
    g.add_argument("--insecure", action="store_true",
                   help="no authentication or access control (a lab bench only: it says so loudly)")


def warn_insecure(where: str) -> None:
    """Say loudly that this process runs without authentication."""
    print(INSECURE_WARNING.format(where=where), file=sys.stderr, flush=True)


def credentials_for(args: argparse.Namespace, fleet: str, user: str) -> str | None:
    """The credentials file this process uses: --credentials, else `user`'s file of the fleet if it
    exists, else none (and a secured router will refuse the session, saying so). None with --insecure."""
    from spirob_fleet.fleet.credentials import user_file

    if getattr(args, "insecure", False):
        warn_insecure("this process's network")
        return None
    if getattr(args, "credentials", None):
        return str(args.credentials)
    default = user_file(fleet, user, getattr(args, "config_dir", None))
    return str(default) if default.exists() else None


def secure_router(args: argparse.Namespace, fleet: str, devices: list[tuple[str, str | None]],
                  source: str) -> dict[str, str]:
    """FleetNetwork fields of a secured router: the fleet's users (made on first use) and its ACL
    (generated from `devices`, as (name, mount)), written to the fleet's folder. {} with --insecure."""
    from spirob_fleet.fleet.acl import generate_acl, write_acl
    from spirob_fleet.fleet.credentials import ensure_credentials, fleet_dir

    if args.insecure:
        warn_insecure("the router")
        return {}
    users = ensure_credentials(fleet, [name for name, _ in devices], args.config_dir)
    acl = write_acl(fleet_dir(fleet, args.config_dir) / "acl.json5", generate_acl(fleet, devices),
                    source=source)
    print(f"fleet {fleet}: credentials and ACL in {users.parent} (usrpwd, deny by default)", flush=True)
    return {"users_file": str(users), "acl_file": str(acl)}


def device_list(directory: str | Path) -> list[tuple[str, str | None]]:
    """(name, mount) of every device file in a folder."""
    from spirob_fleet.device_config import load_device_file
    from spirob_fleet.errors import ConfigError

    files = sorted(Path(directory).glob("*.yaml"))
    if not files:
        raise ConfigError(f"no device files (*.yaml) in {directory}", hint="pass --devices DIR")
    return [(c.name, c.mount) for c in map(load_device_file, files)]


def _cmd_acl(args: argparse.Namespace) -> int:
    from spirob_fleet.fleet.acl import generate_acl, write_acl

    devices = device_list(args.devices)
    source = f"{args.devices}/ (fleet {args.fleet})"
    path = write_acl(args.out, generate_acl(args.fleet, devices), source=source)
    print(f"wrote {path}: {len(devices)} devices, fleet {args.fleet}")
    return 0


def _cmd_certs(args: argparse.Namespace) -> int:
    from spirob_fleet.fleet.certs import make_ca, make_host_cert
    from spirob_fleet.fleet.credentials import fleet_dir

    folder = Path(args.dir) if args.dir else fleet_dir(args.fleet, args.config_dir) / "tls"
    if args.certs_command == "ca":
        print(f"fleet CA: {make_ca(folder, args.fleet)} (its key stays here; copy ca.pem to every host)")
    else:
        cert, key = make_host_cert(folder, args.name, args.host)
        print(f"{args.name}: {cert} and {key} (copy them, with ca.pem, to that host only)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add `acl` and `certs` to the CLI."""
    p = sub.add_parser("certs", help="make the fleet's TLS CA and per-host certificates (mutual TLS)")
    p.add_argument("--fleet", default="default")
    p.add_argument("--config-dir", metavar="DIR", help="folder of the fleets' credentials")
    p.add_argument("--dir", help="where the certificates go (default: <fleet folder>/tls)")
    csub = p.add_subparsers(dest="certs_command", metavar="ACTION", required=True)
    csub.add_parser("ca", help="make the fleet's certificate authority (once)")
    h = csub.add_parser("host", help="a certificate for one host (router or process), signed by the CA")
    h.add_argument("name", help="its name (the certificate's CN), e.g. router or planar_arm")
    h.add_argument("--host", action="append", default=[], required=True,
                   help="a DNS name or IP address it is reached at (repeatable)")
    p.set_defaults(func=_cmd_certs)

    p = sub.add_parser("acl", help="write the Zenoh ACL generated from the device files (for zenohd)")
    p.add_argument("--devices", default="devices", help="folder of device files")
    p.add_argument("--fleet", default="default")
    p.add_argument("--out", type=Path, default=Path("deploy/acl.json5"))
    p.set_defaults(func=_cmd_acl)
