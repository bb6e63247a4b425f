"""The per-process recorders other parts plug in (one import for all of them).

DeviceRecorder (agents), MissionRecorder (mission engine), DroneRecorder (drone link): each opens
rr.RecordingStream(application_id, recording_id=<the run's id>) with a file sink to
runs/<run_id>/<process>.rrd and no viewer.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from spirob_fleet.cable.models import GroupInfo
from spirob_fleet.recording.device import FLUSH_INTERVAL_S, DeviceRecorder
from spirob_fleet.recording.drone_recorder import DroneRecorder
from spirob_fleet.recording.mission_recorder import SHAPES, MissionRecorder
from spirob_fleet.recording.mount_recorder import MountRecorder
from spirob_fleet.recording.stream import ProcessRecorder

__all__ = ["FLUSH_INTERVAL_S", "SHAPES", "DeviceRecorder", "DroneRecorder", "MissionRecorder",
           "MountRecorder", "ProcessRecorder", "agent_recorder"]


def agent_recorder(run_dir: str | Path, recording_id: str, info: Any) -> DeviceRecorder | MountRecorder:
    """The DeviceAgent's recorder_factory: DeviceRecorder for a cable group, MountRecorder for a mount.

    Lifecycle/mode/fault changes are not detected here (log_changes=False): the agent reports them
    through `event()` itself.
    """
    if isinstance(info, GroupInfo):
        return DeviceRecorder(Path(run_dir), recording_id, info, log_changes=False)
    return MountRecorder(Path(run_dir), recording_id, info, log_changes=False)
