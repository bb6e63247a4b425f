"""`spirob-fleet sim …`: check the physics simulation from the command line (no display needed).

  sim curl <preset>        pull one cable of a 2-cable design and fit the log spiral it packs into
  sim check <device-file>  build a device's simulation, run it, print its real-time factor and cables
  sim options              the sim backend's options and their defaults
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    """Add this area's subcommands to the CLI."""
    parser = sub.add_parser("sim", help="check the MuJoCo simulation of a design or device")
    actions = parser.add_subparsers(dest="sim_command", metavar="ACTION", required=True)

    curl = actions.add_parser("curl", help="pull one cable of a 2-cable design; fit the log spiral")
    curl.add_argument("preset", help="design preset (see `spirob-fleet design --list`)")
    curl.add_argument("--tension-n", type=float, default=100.0, help="pull on the curling cable (N)")
    curl.add_argument("--seconds", type=float, default=2.0, help="simulated time to settle")
    curl.set_defaults(func=_curl)

    check = actions.add_parser("check", help="build a device's simulation and run it")
    check.add_argument("device_file", type=Path)
    check.add_argument("--seconds", type=float, default=1.0, help="simulated time to run")
    check.set_defaults(func=_check)

    options = actions.add_parser("options", help="list the sim backend's options and defaults")
    options.set_defaults(func=_options)


def _curl(args: argparse.Namespace) -> int:
    import numpy as np

    from spirob_fleet.backends.sim import create
    from spirob_fleet.cable import CableCommand, CableMode
    from spirob_fleet.design import preset
    from spirob_fleet.device_config import DeviceConfig
    from spirob_fleet.errors import ConfigError
    from spirob_fleet.sim.spiral_fit import circumradii_m, fit_log_spiral

    design = preset(args.preset)
    if design.n_cables != 2:
        raise ConfigError(f"{args.preset} has {design.n_cables} cables; `sim curl` packs a 2-cable arm",
                          hint="pick a 2-cable preset, e.g. fig3_planar or fig2d_taper15")
    limits = {"min_length_m": -2.0, "max_length_m": 1.0, "max_speed_m_s": 0.5,
              "max_tension_n": max(args.tension_n, 1.0)}
    config = DeviceConfig.model_validate({
        "name": "curl_check", "kind": "cable_group", "design": args.preset,
        "cables": [{"name": n, "motor": "GM6020", "spool_radius_m": 0.015, "limits": limits}
                   for n in ("left", "right")],
    })
    group = create(config)
    try:
        group.poll(0.0)
        group.activate()
        group.command([CableCommand(cable="left", mode=CableMode.FORCE, setpoint=args.tension_n),
                       CableCommand(cable="right", mode=CableMode.RELAXED)])
        wall0 = time.perf_counter()
        state = group.poll(args.seconds)
        wall = time.perf_counter() - wall0
        points = group.body_points()[:, :2]
    finally:
        group.close()
    fit = fit_log_spiral(points)
    theta = np.array([u.theta_start_rad for u in design.units])
    s = design.a1_m * np.exp(design.b * theta) / math.cos(design.psi_rad)
    rel = circumradii_m(points) / (design.b * s[1:-1]) - 1.0
    print(f"{args.preset}: {design.n_units} units, {design.straight_length_m * 100:.1f} cm, "
          f"pulled at {args.tension_n:g} N for {args.seconds:g} s "
          f"(sim ran {args.seconds / wall:.1f}x real time)")
    print(f"  cable pulled in {-state.cables[0].length_m * 1000:.1f} mm")
    print(f"  fitted spiral  b = {fit.b:.4f}  (design {design.b:.4f}, {(fit.b - design.b) / design.b:+.1%}),"
          f" a = {fit.a_m * 1000:.2f} mm, {fit.turns:.2f} turns, rms ln-residual {fit.rms_log_residual:.4f}")
    print(f"  radius of curvature vs r(s) = b·s: worst {np.abs(rel).max():.1%}, "
          f"mean {np.abs(rel).mean():.1%}")
    return 0


def _check(args: argparse.Namespace) -> int:
    from spirob_fleet.backends.sim import create
    from spirob_fleet.device_config import load_device_file

    config = load_device_file(args.device_file)
    group = create(config)
    try:
        world = group.world
        print(f"{config.name}: scene {group.scene}, design {config.design}, {len(world.arms)} arm(s), "
              f"{world.model.nbody} bodies, {world.model.nv} dofs, {world.substeps} substep(s) per 1 ms tick")
        group.poll(0.0)
        wall0 = time.perf_counter()
        period = 1.0 / config.telemetry_hz
        t = 0.0
        while t < args.seconds - 1e-9:
            t += period
            state = group.poll(t)
        wall = time.perf_counter() - wall0
        print(f"  ran {args.seconds:g} s in {wall:.2f} s: {args.seconds / wall:.1f}x real time "
              f"(polled at {config.telemetry_hz:g} Hz)")
        for info, c in zip(group.info.cables, state.cables, strict=True):
            print(f"  {info.name:8s} length {c.length_m * 1000:8.2f} mm  "
                  f"speed {c.speed_m_s * 1000:7.1f} mm/s  tension {c.tension_n:7.2f} N  "
                  f"current {c.motor_current_a:6.3f} A")
    finally:
        group.close()
    return 0


def _options(args: argparse.Namespace) -> int:
    from spirob_fleet.sim.options import SimOptions

    del args
    for name, field in SimOptions.model_fields.items():
        print(f"  {name:26s} default {field.default!r:12}  {field.description or ''}")
    return 0
