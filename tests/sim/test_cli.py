"""The `spirob-fleet sim` subcommands run and print what they promise."""

from __future__ import annotations

from pathlib import Path

import pytest

from spirob_fleet.cli import main

DEVICES = Path(__file__).resolve().parents[2] / "devices"


def test_sim_curl_prints_the_spiral_fit(capsys):
    assert main(["sim", "curl", "fig2d_taper15", "--seconds", "1.5"]) == 0
    out = capsys.readouterr().out
    assert "fitted spiral" in out and "design 0.22" in out


def test_sim_curl_refuses_a_3_cable_design(capsys):
    assert main(["sim", "curl", "drone_arm"]) == 2
    assert "2-cable" in capsys.readouterr().err


def test_sim_check_runs_a_device_file(capsys):
    path = DEVICES / "planar_arm.yaml"
    if not path.exists():
        pytest.skip(f"{path} is not in this checkout")
    assert main(["sim", "check", str(path), "--seconds", "0.2"]) == 0
    out = capsys.readouterr().out
    assert "real time" in out and "left" in out


def test_sim_options_lists_defaults(capsys):
    assert main(["sim", "options"]) == 0
    out = capsys.readouterr().out
    assert "stiffness_scale" in out and "damping_ratio" in out
