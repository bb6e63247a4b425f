"""spirob_fleet.recording"""
