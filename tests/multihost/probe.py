"""A fleet observer on one host of the bed: JSON lines of what a FleetClient sees, every period.

    python -m tests.multihost.probe --network ops/network.yaml --out probe.jsonl [--period-s 0.02]

Each line: {"wall_s", "alive": [devices], "last_wall_s": {device: wall_s of its latest sample}};
the bed's hosts share one clock, so these compare with the wall times of partitions and restarts.
"""

from __future__ import annotations

import argparse
import json
import signal
import threading
import time
from pathlib import Path


def main() -> int:
    from spirob_fleet.fleet.client import FleetClient
    from spirob_fleet.fleet.network import FleetNetwork
    from spirob_fleet.yamlio import load_yaml_model

    p = argparse.ArgumentParser()
    p.add_argument("--network", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--period-s", type=float, default=0.02)
    p.add_argument("--credentials", help="the operator's user file of a secured fleet")
    args = p.parse_args()
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    network = load_yaml_model(args.network, FleetNetwork, what="network file")
    if args.credentials:
        network = network.model_copy(update={"credentials": args.credentials})
    with FleetClient.connect(network) as client, open(args.out, "a") as out:
        print("probe ready", flush=True)
        while not stop.wait(args.period_s):
            latest = dict(client.latest)
            line = {"wall_s": time.time(), "alive": sorted(client.alive),
                    "last_wall_s": {d: s.wall_s for d, s in latest.items()}}
            out.write(json.dumps(line) + "\n")
            out.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
