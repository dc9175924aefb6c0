"""Vertical-thruster faults injected in the plant.

Convention (docs/method.md): γ is the fractional loss of effectiveness, effective force
f_eff = (1 − γ) · f, f the force the (healthy) thruster would produce. Every kind is an
affine map of that force, f_eff = a(t) · f + b(t), held over each control step:

| kind       | parameters                  | a(t)              | b(t)          | γ reported in truth |
|------------|-----------------------------|-------------------|---------------|---------------------|
| `loss`     | `gamma` in (0, 1)           | 1 − γ             | 0             | γ                   |
| `dead`     | —                           | 0                 | 0             | 1                   |
| `reversed` | `gamma` > 1 (default 2)     | 1 − γ (< 0)       | 0             | γ                   |
| `stuck`    | `stuck_force_n`             | 0                 | stuck force   | NaN (undefined)     |
| `gradual`  | `final_gamma`, `ramp_s`     | 1 − γ(t)          | 0             | γ(t)                |

before ``onset_s`` a = 1, b = 0 (γ = 0). ``gradual``: γ(t) = final_gamma · min(1, (t −
onset)/ramp_s), a linear ramp from 0. ``stuck``: the thruster gives a fixed force whatever
it is commanded, so no γ describes it; the truth table reports γ = NaN and, for every kind,
``gamma_equiv_*`` = 1 − f_eff/f where |f| is large enough to divide by (what an ideal
estimator of the multiplicative model would see).

The fault is applied to the thruster's output (after its first-order lag) from the first
control step whose time is ≥ ``onset_s``; the ground truth records that step's time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

VERTICAL_THRUSTERS = ("stern", "bow")


@dataclass(frozen=True)
class Fault:
    thruster: str  # "stern" or "bow"
    kind: str  # one of FAULT_KINDS
    onset_s: float
    gamma: float | None = None  # loss: (0, 1); reversed: > 1
    final_gamma: float | None = None  # gradual: γ at the end of the ramp
    ramp_s: float | None = None  # gradual: ramp duration
    stuck_force_n: float | None = None  # stuck: the force it keeps producing [N, + down]

    def __post_init__(self):
        if self.thruster not in VERTICAL_THRUSTERS:
            raise ValueError(f"fault thruster must be one of {VERTICAL_THRUSTERS}, got '{self.thruster}'")
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"fault kind must be one of {sorted(FAULT_KINDS)}, got '{self.kind}'")
        if not self.onset_s >= 0:
            raise ValueError("fault onset_s must be >= 0")
        FAULT_KINDS[self.kind].check(self)

    def profile(self) -> FaultProfile:
        return FAULT_KINDS[self.kind](self)

    def to_truth(self, onset_step_s: float) -> dict:
        return {"thruster": self.thruster, "kind": self.kind, "onset_s": self.onset_s,
                "onset_step_s": onset_step_s, "gamma": self.profile().final_gamma(),
                "final_gamma": self.final_gamma, "ramp_s": self.ramp_s,
                "stuck_force_n": self.stuck_force_n}


class FaultProfile:
    """a(t), b(t) of f_eff = a f + b, and the γ reported in the truth."""

    def __init__(self, fault: Fault):
        self.fault = fault

    @staticmethod
    def check(f: Fault) -> None:  # parameter validation, per kind
        pass

    def active(self, t: float) -> bool:
        return t >= self.fault.onset_s

    def gamma_at(self, t: float) -> float:
        return 0.0

    def final_gamma(self) -> float:
        return self.gamma_at(math.inf)

    def affine_at(self, t: float) -> tuple[float, float]:
        return (1.0 - self.gamma_at(t), 0.0)


class PartialLoss(FaultProfile):
    @staticmethod
    def check(f: Fault) -> None:
        if f.gamma is None or not 0 < f.gamma < 1:
            raise ValueError(f"loss fault needs gamma in (0, 1), got {f.gamma}")

    def gamma_at(self, t: float) -> float:
        return self.fault.gamma if self.active(t) else 0.0  # type: ignore[return-value]


class Dead(FaultProfile):
    @staticmethod
    def check(f: Fault) -> None:
        if f.gamma not in (None, 1.0):
            raise ValueError("dead fault has gamma = 1 by definition; leave gamma out")

    def gamma_at(self, t: float) -> float:
        return 1.0 if self.active(t) else 0.0


class Reversed(FaultProfile):
    """Counteracted/reversed thruster (the paper's field test on the bow thruster)."""

    @staticmethod
    def check(f: Fault) -> None:
        if f.gamma is not None and not f.gamma > 1:
            raise ValueError(f"reversed fault needs gamma > 1, got {f.gamma}")

    def gamma_at(self, t: float) -> float:
        g = self.fault.gamma if self.fault.gamma is not None else 2.0
        return g if self.active(t) else 0.0


class Stuck(FaultProfile):
    @staticmethod
    def check(f: Fault) -> None:
        if f.stuck_force_n is None:
            raise ValueError("stuck fault needs stuck_force_n [N]")

    def gamma_at(self, t: float) -> float:
        return math.nan if self.active(t) else 0.0

    def affine_at(self, t: float) -> tuple[float, float]:
        return (0.0, float(self.fault.stuck_force_n)) if self.active(t) else (1.0, 0.0)  # type: ignore[arg-type]


class Gradual(FaultProfile):
    @staticmethod
    def check(f: Fault) -> None:
        if f.final_gamma is None or not f.final_gamma > 0:
            raise ValueError(f"gradual fault needs final_gamma > 0, got {f.final_gamma}")
        if f.ramp_s is None or not f.ramp_s > 0:
            raise ValueError(f"gradual fault needs ramp_s > 0, got {f.ramp_s}")

    def gamma_at(self, t: float) -> float:
        f = self.fault
        if not self.active(t):
            return 0.0
        if math.isinf(t):
            return f.final_gamma  # type: ignore[return-value]
        return f.final_gamma * min(1.0, (t - f.onset_s) / f.ramp_s)  # type: ignore[operator]


FAULT_KINDS: dict[str, type[FaultProfile]] = {
    "loss": PartialLoss, "dead": Dead, "reversed": Reversed, "stuck": Stuck, "gradual": Gradual,
}


class Healthy(FaultProfile):
    def __init__(self):
        pass

    def gamma_at(self, t: float) -> float:
        return 0.0

    def affine_at(self, t: float) -> tuple[float, float]:
        return (1.0, 0.0)
