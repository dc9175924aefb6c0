"""Compiled simulation of the vertical-plane model over many short windows (numba).

The model is the one 6-DOF model of the vehicle file (:mod:`mares_logs.vehicle.model`),
reduced to heave + pitch (state x = [z, θ, w, q]; the paper's eq. 3 and 13), evaluated by
the compiled kernel :func:`mares_logs.vehicle._kernels6.reduced_derivative` (its work-array
form ``reduced_derivative_ws``), from the same kernels as the simulator's plant, so the
equations are not written here. Inputs of the reduced
model: the surge speed u (held, ν_in) and its rate u̇ (ν̇_in, entering through
− M_S,in ν̇_in: the m z_G entry of M puts − m z_G u̇ in the pitch row, 0.02 N·m for
0.03 m/s² on MARES, enough to bias pitch-damping estimates); no γ, no bias terms.

The stern and bow thruster forces are behind a first-order lag, as the simulator's plant has
them, two extra states: ḟ_i = (f_cmd,i − f_i) / τ (τ = 0: f_i = f_cmd,i). They are placed at
the stern/bow positions of the vehicle's thruster list; the other thrusters get 0 N (the fit
has only the vertical pair's commands).

The packed model comes from a (possibly corrected) :class:`~mares_logs.vehicle.VehicleParams`
through :func:`window_model`, so every correction of the diagnosis (a change of the vehicle
file, :mod:`.corrections`) enters exactly as the EKF and the simulator read it. Inputs f_cmd
and u are held over each step (zero-order hold, as they are logged); one classical RK4 step
per grid step. Outputs per grid point: the depth reading z − x_s sin θ, θ and q.

The integrator itself is :func:`mares_logs.vehicle._kernels6.reduced_rk4_windows`, in the same
file as the equations: numba invalidates a cached function only when its own source file
changes, so a kernel here calling them would keep running a stale copy after they change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..vehicle import VehicleParams
from ..vehicle import _kernels6 as K6
from ..vehicle.model import ReducedModel, SixDofModel

#: the modelled DOFs of the window fit (x = [z, θ, w, q])
DOFS = ("heave", "pitch")


@dataclass(frozen=True)
class WindowModel:
    """What :func:`simulate_windows` needs of a vehicle file: the packed 6-DOF model ``P`` and
    its heave/pitch reduction ``R`` (:mod:`mares_logs.vehicle._kernels6`), where the stern and
    bow forces go in the thruster vector, and the depth sensor's lever arm x_s."""

    P: tuple
    R: tuple
    i_stern: int
    i_bow: int
    n_thrusters: int
    x_s: float


def window_model(vp: VehicleParams) -> WindowModel:
    """The :class:`WindowModel` of ``vp`` (raises if it has no stern/bow vertical pair)."""
    vp.vertical_pair  # noqa: B018 -- a clear error when there is no stern/bow pair
    six = SixDofModel.from_params(vp)
    red = ReducedModel.from_model(six, DOFS)
    names = vp.thruster_names
    return WindowModel(K6.pack(six), K6.pack_reduced(red), names.index("stern"), names.index("bow"),
                       len(names), float(vp.sensors.depth_x_m))


def simulate_windows(model: WindowModel, x0, lag0, k0, nsteps, offset, fcs, fcb, u, udot, dt, tau, out) -> bool:
    """Integrate every window w from x0[w] = [z, θ, w, q] and thruster forces lag0[w] =
    [f_stern, f_bow] at grid index k0[w] over nsteps[w] steps; write [reading, θ, q] at each
    grid point to out[offset[w] + j] (j = 0 … nsteps[w]). Returns False if a state became
    non-finite (that window continues from 0)."""
    return K6.reduced_rk4_windows(model.P, model.R, model.i_stern, model.i_bow, model.n_thrusters, model.x_s,
                                  x0, lag0, k0, nsteps, offset, fcs, fcb, u, udot, float(dt), float(tau), out)


@njit(cache=True)
def lag_response(fcmd, dt, tau, f0):
    """Thruster force after the first-order lag on the grid, exact for inputs held over
    each step: f[k+1] = f_cmd[k] + (f[k] − f_cmd[k]) e^{−dt/τ}."""
    n = fcmd.shape[0]
    f = np.empty(n)
    f[0] = f0
    a = math.exp(-dt / tau) if tau > 0.0 else 0.0
    for k in range(n - 1):
        f[k + 1] = fcmd[k] + (f[k] - fcmd[k]) * a
    return f
