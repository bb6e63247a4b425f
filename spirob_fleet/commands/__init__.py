"""Subcommands of `spirob-fleet`, one module each, each with `register(subparsers)`."""
