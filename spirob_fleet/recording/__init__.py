"""Recording: rerun entity paths, run folders, per-process recorders, and reading runs back.

Import the pieces you need (`spirob_fleet.recording.recorder`, `.runs`, `.paths`, `.inspect`);
nothing heavy is imported here, so `spirob-fleet --help` stays fast.
"""
