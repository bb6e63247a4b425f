"""spirob_fleet.drone"""
