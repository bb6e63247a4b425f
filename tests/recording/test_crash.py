"""A recording agent killed with SIGKILL leaves a file that still reads, short of at most one flush."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
from recording_factory import DEVICE_CLOCK_OFFSET_S, tension_left_n

from spirob_fleet.recording import paths
from spirob_fleet.recording.device import FLUSH_INTERVAL_S
from spirob_fleet.recording.reader import RrdFile
from spirob_fleet.recording.summary import summarize_run

RERUN_WRITER_MARGIN_S = 0.5
"""Allowance for rerun's own writer thread between send_columns and the bytes in the file."""

CHILD = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    sys.path.insert(0, sys.argv[2])
    from recording_factory import arm_info, arm_state
    from spirob_fleet.recording.recorder import DeviceRecorder
    from spirob_fleet.recording.runs import Run

    run = Run.create(Path(sys.argv[1]), wall_s=time.time(), mission="crash", devices=("arm2",))
    rec = DeviceRecorder(run.dir, run.manifest.recording_id, arm_info())
    t0 = time.perf_counter()
    i = 0
    while True:  # 1 kHz on the wall clock; catches up if the machine is busy
        now = time.perf_counter() - t0
        while i <= now * 1000.0:
            rec.state(arm_state(i / 1000.0), t0 + i / 1000.0)
            i += 1
        if i % 10 == 0:
            print(i - 1, flush=True)
        time.sleep(0.0005)
""")


def test_sigkilled_agent_file_reads_and_loses_at_most_one_flush(tmp_path):
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    runs = tmp_path / "runs"
    proc = subprocess.Popen([sys.executable, str(script), str(runs), str(Path(__file__).parent)],
                            stdout=subprocess.PIPE, text=True)
    try:
        last = -1
        for line in proc.stdout:
            last = int(line)
            if last >= 2600:  # 2.6 s recorded: two flushes done, one in the buffer
                break
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL
    (run_dir,) = [p for p in runs.iterdir() if p.is_dir()]
    f = RrdFile(run_dir / "agent-arm2.rrd")
    assert not f.complete  # no footer: the process never closed it
    dev, _, vals = f.series(paths.telemetry("arm2", "tension_n"))
    t = dev - DEVICE_CLOCK_OFFSET_S
    n = len(t)
    assert n > 0
    np.testing.assert_allclose(t, np.arange(n) / 1000.0, atol=1e-9)  # no gaps: whole batches only
    np.testing.assert_allclose(vals[:, 0], [tension_left_n(x) for x in t], rtol=1e-12)
    lost_s = last / 1000.0 - t[-1]
    print(f"produced up to {last / 1000:.3f} s, file holds up to {t[-1]:.3f} s: lost {lost_s:.3f} s")
    assert lost_s <= FLUSH_INTERVAL_S + RERUN_WRITER_MARGIN_S
    s = summarize_run(run_dir)  # `logs show` works on it
    assert s.devices[0].samples == n
    assert not s.files["agent-arm2"]["complete"]
