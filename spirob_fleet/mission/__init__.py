"""spirob_fleet.mission"""
