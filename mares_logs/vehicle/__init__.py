"""Vehicle parameters (any thruster layout) and the one 6-DOF model (pure functions);
:mod:`.dynamics` is its vertical-plane view for the paper's controllers."""

from .dynamics import (
    VerticalModel,
    allocation,
    f_full,
    f_reduced,
    generalized_force,
    jacobian_reduced,
    mass_matrix,
    nu_dot,
    pitch_effectiveness,
    restoring,
    trim_forces,
)
from .model import ReducedModel, SixDofModel, state_derivative, thruster_matrix
from .params import (
    DOF_NAMES,
    ThrustCurve,
    Thruster,
    VehicleParams,
    load_vehicle,
    resolve_vehicle_path,
    vehicle_for_frame_config,
)

__all__ = [
    "DOF_NAMES", "ReducedModel", "SixDofModel", "Thruster", "ThrustCurve", "VehicleParams", "VerticalModel",
    "allocation", "f_full", "f_reduced", "generalized_force", "jacobian_reduced",
    "load_vehicle", "mass_matrix", "nu_dot", "pitch_effectiveness", "resolve_vehicle_path", "restoring",
    "state_derivative", "thruster_matrix", "trim_forces", "vehicle_for_frame_config",
]
