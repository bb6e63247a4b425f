"""Mutual TLS on loopback, with certificates from `spirob-fleet certs`: a router requiring a certificate
of the fleet's CA (and usrpwd and the ACL on top) serves an agent and an operator; a session without
a certificate, or with one from another CA, cannot connect."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import zenoh

from spirob_fleet.backends import create_backend
from spirob_fleet.cli import main
from spirob_fleet.device_config import load_device_file
from spirob_fleet.errors import ConfigError
from spirob_fleet.fleet.acl import generate_acl, write_acl
from spirob_fleet.fleet.agent import DeviceAgent
from spirob_fleet.fleet.client import FleetClient
from spirob_fleet.fleet.credentials import OPERATOR_USER, agent_user, ensure_credentials, user_file
from spirob_fleet.fleet.keys import FleetKeys
from spirob_fleet.fleet.network import FleetNetwork, TlsFiles, ZenohMode, open_session
from tests.conftest import free_port

DEVICES = Path(__file__).resolve().parents[2] / "devices"
FLEET = "lab"


def _certs(tmp: Path, fleet: str, names: list[str]) -> Path:
    folder = tmp / f"tls_{fleet}"
    assert main(["certs", "--fleet", fleet, "--dir", str(folder), "ca"]) == 0
    for name in names:
        assert main(["certs", "--fleet", fleet, "--dir", str(folder), "host", name,
                     "--host", "localhost", "--host", "127.0.0.1"]) == 0
    return folder


def _tls(folder: Path, name: str) -> TlsFiles:
    return TlsFiles(root_ca=str(folder / "ca.pem"), certificate=str(folder / f"{name}.pem"),
                    private_key=str(folder / f"{name}.key.pem"))


def test_mutual_tls_with_the_fleets_certificates(tmp_path):
    tls = _certs(tmp_path, FLEET, ["router", "operator", "planar_arm"])
    rogue = _certs(tmp_path, "rogue", ["operator"])
    for key in tls.glob("*.key.pem"):
        assert key.stat().st_mode & 0o777 == 0o600
    endpoint = f"tls/localhost:{free_port()}"
    users = ensure_credentials(FLEET, ["planar_arm"], tmp_path)
    acl = write_acl(tmp_path / "acl.json5", generate_acl(FLEET, [("planar_arm", None)]), source="test")
    router = open_session(FleetNetwork(fleet=FLEET, mode=ZenohMode.ROUTER, listen=(endpoint,), connect=(),
                                       users_file=str(users), acl_file=str(acl), tls=_tls(tls, "router")))

    def net(name: str, user: str, folder: Path = tls) -> FleetNetwork:
        return FleetNetwork(fleet=FLEET, connect=(endpoint,), tls=_tls(folder, name),
                            credentials=str(user_file(FLEET, user, tmp_path)))

    config = load_device_file(DEVICES / "planar_arm.yaml").model_copy(update={"backend": "ideal"})
    agent_session = open_session(net("planar_arm", agent_user("planar_arm")))
    try:
        with (DeviceAgent(config, create_backend(config), agent_session, keys=FleetKeys(FLEET)),
              FleetClient.connect(net("operator", OPERATOR_USER)) as client):
            client.wait_for_devices(["planar_arm"], timeout_s=10)
            client.activate("planar_arm")
            client.set_cable("planar_arm", "left", "speed", -0.01)
            assert client.info("planar_arm")["holder"] == client.holder
        # a certificate of another CA: refused
        with pytest.raises(ConfigError, match="cannot open a zenoh session"):
            open_session(net("operator", OPERATOR_USER, rogue))
        # no certificate at all (the CA alone, as a server-auth-only client would): refused
        conf = zenoh.Config()
        for path, value in [("mode", "client"), ("connect/endpoints", [endpoint]),
                            ("scouting/multicast/enabled", False),
                            ("transport/link/tls", {"root_ca_certificate": str(tls / "ca.pem")})]:
            conf.insert_json5(path, json.dumps(value))
        with pytest.raises(zenoh.ZError):
            zenoh.open(conf).close()
        # and a plain TCP session reaches nothing: the router listens on TLS only
        with pytest.raises(ConfigError):
            plain = endpoint.replace("tls/localhost", "tcp/127.0.0.1")
            open_session(FleetNetwork(fleet=FLEET, connect=(plain,),
                                      credentials=str(user_file(FLEET, OPERATOR_USER, tmp_path))))
    finally:
        agent_session.close()
        router.close()


def test_certs_refuse_clearly(tmp_path, capsys):
    assert main(["certs", "--dir", str(tmp_path / "none"), "host", "x", "--host", "localhost"]) == 2
    assert "no fleet CA" in capsys.readouterr().err
