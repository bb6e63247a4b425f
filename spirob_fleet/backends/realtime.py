"""Real-time scheduling for the threads that stand in for a motor's clock: the CAN bus owner's 1 kHz loop
(and the emulator that plays the motors' firmware in tests).

A 1 kHz current loop on a host shared with other work misses ticks whenever the kernel runs something
else; a late tick holds the last current for the whole gap (the loop scales its gains down for such a
tick, see drivetrain.loop). ros2_control runs its controller manager under SCHED_FIFO for the same reason.
`request_realtime` asks Linux for SCHED_FIFO for the calling thread; where that is not allowed (no
CAP_SYS_NICE, another OS) it leaves the thread as it was and says why, and the loop still runs, counting
its overruns (`CanBusOwner.loop_overruns`). The thread sleeps every period, so it cannot lock a core.
"""

from __future__ import annotations

import os

DEFAULT_PRIORITY = 10
"""SCHED_FIFO priority 1–99: above every normal task, below the kernel's own threads (priority 50)."""


def request_realtime(priority: int = DEFAULT_PRIORITY) -> str | None:
    """Put the calling thread under SCHED_FIFO at `priority`; None if done, else why it was not."""
    if not 1 <= priority <= 99:
        raise ValueError(f"SCHED_FIFO priority {priority} is outside 1..99")
    setter = getattr(os, "sched_setscheduler", None)
    if setter is None:
        return "this OS has no sched_setscheduler"
    try:
        setter(0, os.SCHED_FIFO, os.sched_param(priority))  # 0: the calling thread, on Linux
    except OSError as exc:
        return f"SCHED_FIFO refused ({exc.strerror}); run with CAP_SYS_NICE for a steady 1 kHz loop"
    return None
