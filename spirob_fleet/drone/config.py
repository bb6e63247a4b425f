"""The drone's own options in its device file (`backends.sim` / `backends.mavlink`), as typed models.

    backend: sim                       # or mavlink (ArduPilot SITL, a real autopilot)
    backends:
      sim:     {listen: "udpin:127.0.0.1:14560", prearm_delay_s: 2.0, link: &link {...}}
      mavlink: {url: "udp:127.0.0.1:14550", link: *link}

Secrets never sit in the file: `signing` names a key and where to read it (a file or an env var).
"""

from __future__ import annotations

import hashlib
import os
from enum import StrEnum
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from spirob_fleet.device_config import DeviceConfig, DeviceKind
from spirob_fleet.errors import ConfigError

URL_HELP = "udp:HOST:PORT (listen), udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, or a serial device"


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class LinkLossAction(StrEnum):
    """What the link does when the vehicle's heartbeat stops for `link_loss.timeout_s`."""

    AUTOPILOT = "autopilot"  # nothing: leave it to the autopilot's own failsafe
    HOLD = "hold"
    LAND = "land"
    RTL = "rtl"


class LinkLoss(_Frozen):
    """Heartbeat-loss detection and the action applied when it fires."""

    timeout_s: float = Field(3.0, gt=0.2, le=60)
    action: LinkLossAction = LinkLossAction.AUTOPILOT


class SigningKey(_Frozen):
    """A MAVLink 2 signing key: its name and where it is read from (never the key itself)."""

    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", description="the key's name (for logs, never the key)")
    key_file: Path | None = Field(None, description="file holding 64 hex digits or a passphrase")
    key_env: str | None = Field(None, pattern=r"^[A-Z_][A-Z0-9_]*$", description="env var holding the same")

    @model_validator(mode="after")
    def _one_source(self) -> SigningKey:
        if (self.key_file is None) == (self.key_env is None):
            raise ValueError("give exactly one of key_file or key_env (never the key itself)")
        return self

    def secret(self, base_dir: Path | None = None) -> bytes:
        """The 32-byte key: 64 hex digits as they are, else the SHA-256 of a passphrase (as MAVProxy)."""
        if self.key_env is not None:
            text = os.environ.get(self.key_env)
            if text is None:
                raise ConfigError(
                    f"signing key {self.name!r}: environment variable {self.key_env} is not set",
                    hint=f"export {self.key_env}=<64 hex digits or a passphrase>",
                )
        else:
            path = (
                self.key_file if self.key_file.is_absolute() or base_dir is None else base_dir / self.key_file
            )
            try:
                text = path.read_text(encoding="utf-8")
            except OSError as exc:
                raise ConfigError(
                    f"signing key {self.name!r}: cannot read {path}: {exc.strerror}",
                    hint="create it: python -c 'import secrets;print(secrets.token_hex(32))' > "
                    f"{path}; chmod 600 {path}",
                ) from None
        return key_from_text(text, self.name)


def key_from_text(text: str, name: str = "key") -> bytes:
    """32 key bytes from 64 hex digits, or the SHA-256 of a passphrase."""
    text = text.strip()
    if not text:
        raise ConfigError(f"signing key {name!r} is empty", hint="put 64 hex digits or a passphrase in it")
    if len(text) == 64:
        try:
            return bytes.fromhex(text)
        except ValueError:
            pass
    return hashlib.sha256(text.encode("utf-8")).digest()


class LinkOptions(_Frozen):
    """How the GCS side (DroneLink) talks to the vehicle, whatever the backend."""

    source_system: int = Field(255, ge=1, le=255, description="our MAVLink system id (GCS = 255)")
    source_component: int = Field(190, ge=0, le=255, description="MAV_COMP_ID_MISSIONPLANNER")
    target_system: int | None = Field(None, ge=1, le=255, description="None: the first vehicle heard")
    connect_timeout_s: float = Field(10.0, gt=0, le=300)
    command_timeout_s: float = Field(1.5, gt=0, le=30, description="per attempt; commands are retried")
    command_retries: int = Field(3, ge=1, le=10)
    gcs_heartbeat_hz: float = Field(
        1.0, ge=0, le=10, description="0: only until the vehicle is heard (a watcher, not the controller)"
    )
    telemetry_hz: float = Field(20.0, gt=0, le=100, description="asked with MAV_CMD_SET_MESSAGE_INTERVAL")
    setpoint_hz: float = Field(5.0, ge=0, le=50, description="re-send the position target (PX4 needs > 2)")
    link_loss: LinkLoss = LinkLoss()
    signing: SigningKey | None = None
    forward: str | None = Field(None, description=f"a second endpoint for MAVProxy/QGC: {URL_HELP}")


class SimOptions(_Frozen):
    """The built-in vehicle simulator (`spirob-fleet drone sim`)."""

    autopilot: Literal["ardupilot", "px4"] = Field("ardupilot", description="which flight stack it imitates")
    listen: str = Field("udpin:127.0.0.1:14560", pattern=r"^((udp|udpin|udpout|tcpin):[^:]+:\d+|pty)$")
    prearm_delay_s: float = Field(
        2.0, ge=0, le=120, description="pre-arm checks fail for this long after boot"
    )
    time_scale: float = Field(1.0, gt=0, le=10, description="simulated seconds per wall second")
    rate_hz: float = Field(400.0, ge=200, le=2000)
    seed: int = 0
    gust_m_s: float = Field(1.0, ge=0, le=15, description="wind gust standard deviation")
    mean_wind_ne_m_s: tuple[float, float] = (0.0, 0.0)
    position_noise_m: float = Field(0.02, ge=0, le=2)
    gcs_failsafe_s: float = Field(5.0, ge=0, le=120, description="0 disables (ArduPilot FS_GCS_TIMEOUT)")
    gcs_failsafe_action: Literal["rtl", "land"] = "rtl"
    auto_disarm_s: float = Field(10.0, gt=0, le=120, description="ArduPilot DISARM_DELAY")
    mass_kg: float = Field(2.5, gt=0.1, le=50)
    home_lat_deg: float = Field(47.397742, ge=-90, le=90)
    home_lon_deg: float = Field(8.545594, ge=-180, le=180)
    home_alt_m: float = 488.0
    link: LinkOptions = LinkOptions()

    def link_url(self) -> str:
        """The URL the link uses to reach this simulator (the other side of `listen`)."""
        if self.listen == "pty":
            raise ConfigError(
                "a pty sim's device path is only known once it runs",
                hint="read it from the sim's start line ('serial device /dev/pts/N')",
            )
        kind, host, port = self.listen.split(":")
        if kind == "udpout":
            return f"udpin:{host}:{port}"
        if kind == "tcpin":
            return f"tcp:{host}:{port}"
        return f"udpout:{host}:{port}"


class MavlinkOptions(_Frozen):
    """A real autopilot or ArduPilot SITL over MAVLink."""

    url: str = Field("udp:127.0.0.1:14550", min_length=3, description=URL_HELP)
    baud: int = Field(57600, gt=0, description="serial only")
    link: LinkOptions = LinkOptions()


class DroneSettings(_Frozen):
    """What the drone area reads from a `kind: drone` device file."""

    name: str
    backend: Literal["sim", "mavlink"]
    sim: SimOptions | None
    mavlink: MavlinkOptions | None
    base_dir: Path

    @property
    def link(self) -> LinkOptions:
        """Link options of the configured backend."""
        return (self.sim if self.backend == "sim" else self.mavlink).link  # type: ignore[union-attr]

    @property
    def url(self) -> str:
        """The URL DroneLink connects to for the configured backend."""
        return self.sim.link_url() if self.backend == "sim" else self.mavlink.url  # type: ignore[union-attr]

    def signing_key(self) -> bytes | None:
        """The signing key named in the file, read now (None when signing is off)."""
        key = self.link.signing
        return None if key is None else key.secret(self.base_dir)


def drone_settings(config: DeviceConfig, base_dir: Path | str = ".") -> DroneSettings:
    """Validate the drone options of a device; ConfigError naming the field on bad input."""
    if config.kind is not DeviceKind.DRONE:
        raise ConfigError(f"device {config.name!r} is a {config.kind.value}, not a drone")
    if config.backend not in ("sim", "mavlink"):
        raise ConfigError(
            f"drone {config.name!r}: unknown backend {config.backend!r}",
            hint="use 'sim' (built-in vehicle simulator) or 'mavlink' (SITL or a real autopilot)",
        )
    parsed: dict[str, BaseModel | None] = {}
    for key, model in (("sim", SimOptions), ("mavlink", MavlinkOptions)):
        raw = config.backends.get(key)
        if raw is None:
            parsed[key] = None
            continue
        try:
            parsed[key] = model.model_validate(raw)
        except ValidationError as exc:
            lines = [f"backends.{key}.{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors()]
            raise ConfigError(f"drone {config.name!r}: " + "; ".join(lines)) from None
    if parsed[config.backend] is None:
        raise ConfigError(
            f"drone {config.name!r}: backend {config.backend!r} has no entry under 'backends'",
            hint=f"add backends: {{{config.backend}: {{...}}}}",
        )
    return DroneSettings(
        name=config.name,
        backend=config.backend,
        sim=parsed["sim"],
        mavlink=parsed["mavlink"],
        base_dir=Path(base_dir),
    )
