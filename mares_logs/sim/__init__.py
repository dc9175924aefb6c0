"""Mission simulator: closed loop, faults, sensors, disturbances; writers for MCAP and tlog."""

from ..control.supervision import StepInput, Supervisor, SupervisorDecision
from .closed_loop import SimResult, simulate
from .faults import FAULT_KINDS, Fault
from .mission import Mission, builtin_missions, load_mission, mission_from_dict, resolve_mission

__all__ = ["FAULT_KINDS", "Fault", "Mission", "SimResult", "StepInput", "Supervisor", "SupervisorDecision",
           "builtin_missions", "load_mission", "mission_from_dict", "resolve_mission", "simulate"]
