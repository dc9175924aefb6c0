"""Vehicle parameters (any thruster layout) and the one 6-DOF model (pure functions);
:mod:`.dynamics` is its vertical-plane view for the paper's controllers.

The names below are loaded on first use: reading a vehicle file (:mod:`.params`, e.g. while
ingesting an ArduSub log that names its frame) must not compile the model's numba kernels,
0.3 s of every ``ingest`` and ``info`` of such a log.
"""

from __future__ import annotations

import importlib
from typing import Any

_FROM = {
    ".dynamics": ("VerticalModel", "allocation", "f_full", "f_reduced", "generalized_force", "jacobian_reduced",
                  "mass_matrix", "nu_dot", "pitch_effectiveness", "restoring", "trim_forces"),
    ".model": ("ReducedModel", "SixDofModel", "state_derivative", "thruster_matrix"),
    ".params": ("DOF_NAMES", "ThrustCurve", "Thruster", "VehicleParams", "load_vehicle", "resolve_vehicle_path",
                "vehicle_for_frame_config"),
}
_MODULE_OF = {name: mod for mod, names in _FROM.items() for name in names}

__all__ = sorted(_MODULE_OF)


def __getattr__(name: str) -> Any:
    mod = _MODULE_OF.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(mod, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
