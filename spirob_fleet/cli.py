"""`spirob-fleet …`: the one composition root.

Each subcommand lives in `spirob_fleet/commands/<name>.py` with a `register(subparsers)` that adds
its parser and sets `func`. Heavy imports (MuJoCo, Zenoh, rerun) happen inside the commands, so
`spirob-fleet --help` stays fast. A `SpirobError` is printed as a message with its hint, never as a
traceback.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
from collections.abc import Sequence
from types import FrameType

from spirob_fleet import __version__
from spirob_fleet.errors import SpirobError

COMMAND_MODULES: tuple[str, ...] = (
    "design", "sim", "fleet", "status", "check", "mission", "teleop", "drone", "logs", "demo", "security",
)
"""Modules under spirob_fleet.commands, in the order `--help` lists them."""


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="spirob-fleet",
        description="Design, simulate, drive and log fleets of SpiRobs (logarithmic-spiral soft arms).",
    )
    parser.add_argument("--version", action="version", version=f"spirob-fleet {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(f"spirob_fleet.commands.{name}").register(sub)
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM (a service manager's stop, `timeout`, `kill`), raised as Ctrl-C is: the command's `finally`
    blocks run — the fleet it started is stopped, its devices made safe. Python's default for SIGTERM
    ends the process at once, and a demo so ended left its fleet's agents running."""


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the process exit code. A command with its own SIGTERM handling (an agent,
    a simulator) installs it over the one set here."""
    parser = build_parser()
    args = parser.parse_args(argv)
    in_main_thread = threading.current_thread() is threading.main_thread()  # where signals can be set
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if in_main_thread else None
    try:
        return int(args.func(args) or 0)
    except SpirobError as exc:
        print(f"spirob-fleet: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except Terminated:
        print("spirob-fleet: terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("spirob-fleet: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        return 0
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
