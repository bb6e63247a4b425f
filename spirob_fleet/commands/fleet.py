"""`spirob-fleet` subcommands of the fleet area (being built this session; registers nothing yet)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add this area's subcommands to the CLI."""
