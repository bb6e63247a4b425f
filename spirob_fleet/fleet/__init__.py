"""spirob_fleet.fleet"""
