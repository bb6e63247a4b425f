"""spirob-fleet: design, simulate, drive and log fleets of SpiRobs."""

__version__ = "0.1.0"
