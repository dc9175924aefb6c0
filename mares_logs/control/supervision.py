"""The supervisor interface of the closed loop: what a supervisor sees every control step and
what it may hand back.

These types live in ``control`` (not in the simulator) so that supervisors
(:mod:`mares_logs.control.reconfigure`) and the simulator that calls them
(:mod:`mares_logs.sim.closed_loop`) both depend on ``control`` and never on each other: the
dependency runs sim → control only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .base import Controller, Reference


@dataclass(frozen=True)
class StepInput:
    """What a supervisor sees at control step t_s."""

    t_s: float
    depth: tuple[float, float] | None  # (t_s, reading [m]) if a depth sample arrived now
    ahrs: tuple[float, float] | None  # (θ [rad], q [rad/s]) if an AHRS sample arrived now
    surge_mps: float  # latest surge speed the vehicle knows
    previous_command_n: np.ndarray  # [port, stbd, stern, bow] that acted over [t − dt, t]
    mode: str  # mode of the active controller
    reference: Reference


@dataclass(frozen=True)
class SupervisorDecision:
    controller: Controller | None = None  # switch to this controller (not reset by simulate)
    surge_ref_mps: float | None = None  # hold this surge reference from now on
    message: str | None = None  # logged as an event (kind "message")


class Supervisor(Protocol):
    def step(self, inp: StepInput) -> SupervisorDecision | None: ...
