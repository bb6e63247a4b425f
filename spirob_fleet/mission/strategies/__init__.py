"""The paper's grasping strategies as mission behaviours.

Each module here registers its step types with `spirob_fleet.mission.build.register_leaf` when
imported; importing this package imports all of them.
"""

import importlib
import pkgutil

for _module in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_module.name}")
