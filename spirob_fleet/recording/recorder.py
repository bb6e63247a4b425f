"""The per-process recorders other parts plug in (one import for all of them).

DeviceRecorder (agents), MissionRecorder (mission engine), DroneRecorder (drone link): each opens
rr.RecordingStream(application_id, recording_id=<the run's id>) with a file sink to
runs/<run_id>/<process>.rrd and no viewer.
"""

from __future__ import annotations

from spirob_fleet.recording.device import FLUSH_INTERVAL_S, DeviceRecorder
from spirob_fleet.recording.drone_recorder import DroneRecorder
from spirob_fleet.recording.mission_recorder import SHAPES, MissionRecorder
from spirob_fleet.recording.stream import ProcessRecorder

__all__ = ["FLUSH_INTERVAL_S", "SHAPES", "DeviceRecorder", "DroneRecorder", "MissionRecorder",
           "ProcessRecorder"]
