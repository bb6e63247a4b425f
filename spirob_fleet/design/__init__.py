"""spirob_fleet.design"""
