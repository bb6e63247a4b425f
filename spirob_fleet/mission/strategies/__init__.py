"""The paper's grasping strategies as mission behaviours (one module per step type family).

`spirob_fleet.mission.build.leaves` names each module's behaviour for its step type.
"""
