"""Per-fleet Zenoh credentials (usrpwd), made on first use by `spirob-fleet up` / `router`.

The fleet's folder `<config dir>/<fleet>/` (mode 0700) holds, each with mode 0600:

    users.txt            the router's dictionary: one `user:password` line per user
    operator.json        {"user": "operator", "password": …}: status, cmd, missions, teleop
    agent_<device>.json  {"user": "agent_<device>", "password": …}: that device's agent (or drone processes)

Passwords are 32 random hex characters from `secrets`. A device added later gets its user on the next
`up`; existing passwords are kept. The config dir is `--config-dir`, else $SPIROB_FLEET_CONFIG_DIR,
else ~/.config/spirob-fleet. Copy a user's file to another host to let a process there join.
"""

from __future__ import annotations

import json
import os
import secrets
import stat
from collections.abc import Iterable
from pathlib import Path

from spirob_fleet.errors import ConfigError

OPERATOR_USER = "operator"
USERS_FILE = "users.txt"
CONFIG_DIR_ENV = "SPIROB_FLEET_CONFIG_DIR"


def agent_user(device: str) -> str:
    """The Zenoh user name of a device's agent."""
    return f"agent_{device}"


def config_dir(explicit: str | Path | None = None) -> Path:
    """The folder of every fleet's credentials."""
    if explicit:
        return Path(explicit)
    env = os.environ.get(CONFIG_DIR_ENV)
    return Path(env) if env else Path.home() / ".config" / "spirob-fleet"


def fleet_dir(fleet: str, base: str | Path | None = None) -> Path:
    """The folder of one fleet's credentials."""
    return config_dir(base) / fleet


def user_file(fleet: str, user: str, base: str | Path | None = None) -> Path:
    """Where a user's credentials file lives."""
    return fleet_dir(fleet, base) / f"{user}.json"


def _write_private(path: Path, text: str) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(path, 0o600)


def ensure_credentials(fleet: str, devices: Iterable[str], base: str | Path | None = None) -> Path:
    """Make (or complete) the fleet's users: the operator and one agent per device. Returns the router's
    dictionary file. Existing passwords are kept."""
    folder = fleet_dir(fleet, base)
    folder.mkdir(parents=True, exist_ok=True)
    os.chmod(folder, 0o700)
    users: dict[str, str] = {}
    for user in [OPERATOR_USER, *(agent_user(d) for d in devices)]:
        path = folder / f"{user}.json"
        if path.exists():
            users[user] = read_credentials(path)[1]
            continue
        password = secrets.token_hex(16)
        _write_private(path, json.dumps({"user": user, "password": password}) + "\n")
        users[user] = password
    dictionary = folder / USERS_FILE
    known = _read_dictionary(dictionary) if dictionary.exists() else {}
    known.update(users)
    _write_private(dictionary, "".join(f"{u}:{p}\n" for u, p in sorted(known.items())))
    return dictionary


def _read_dictionary(path: Path) -> dict[str, str]:
    out = {}
    for line in path.read_text().splitlines():
        user, sep, password = line.partition(":")
        if sep:
            out[user] = password
    return out


def read_credentials(path: str | Path) -> tuple[str, str]:
    """(user, password) from a credentials file; ConfigError if it is missing, malformed or readable by
    others (like ssh, a secret that group or others can read is refused)."""
    path = Path(path)
    try:
        mode = path.stat().st_mode
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(
            f"cannot read credentials {path}: {exc.strerror}",
            hint="`spirob-fleet up` or `router` makes them; or pass --insecure on a lab bench",
        ) from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise ConfigError(f"credentials {path} are readable by others (mode {stat.S_IMODE(mode):o})",
                          hint=f"chmod 600 {path}")
    try:
        data = json.loads(text)
        user, password = data["user"], data["password"]
        if not (isinstance(user, str) and isinstance(password, str) and user and password):
            raise ValueError("user and password must be non-empty strings")
    except (ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"credentials {path} are not {{\"user\": …, \"password\": …}}: {exc}") from None
    return user, password
