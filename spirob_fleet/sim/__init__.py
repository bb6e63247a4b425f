"""spirob_fleet.sim"""
