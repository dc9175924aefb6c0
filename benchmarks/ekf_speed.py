"""EKF speed: mares-logs' augmented EKF against filterpy's ExtendedKalmanFilter (issue 5, item 5).

Both filters run the SAME model (the compiled propagation and transition functions of
``mares_logs.estimation._kernels_n``: RK4 of eq. 5 and F = I + A dt + A² dt²/2) on the SAME
simulated log with the same Q, R, P0 and multi-rate partial updates, in the same process.
What differs is the filter machinery: filterpy's numpy ``predict``/``update`` (Joseph form,
``inv(S)``) against our compiled per-step arithmetic. Printed:

* steps per second of filterpy, of our incremental API (``AugmentedEKF.predict``/``update``
  called from Python, one call each per step, as a closed-loop simulator would) and of the
  offline replay (``run_ekf``: one compiled loop), with the ratios;
* the largest difference between the filterpy and our state / covariance (must be < 1e-9);
* the wall time of ``run_ekf`` on a 1-hour 50 Hz log (180,000 AHRS samples).

    python benchmarks/ekf_speed.py            # 20,000 compared steps + the 1-hour replay
    python benchmarks/ekf_speed.py --quick    # 5,000 compared steps, a 10-minute replay
"""

from __future__ import annotations

import argparse
import time

import numpy as np

try:
    from filterpy.kalman import ExtendedKalmanFilter
except ModuleNotFoundError:  # the peer is in the bench extra
    raise SystemExit("benchmarks/ekf_speed.py compares with filterpy: pip install '.[bench]' first") from None

from mares_logs.estimation import EkfConfig, run_ekf
from mares_logs.estimation import _kernels_n as KN
from mares_logs.estimation.ekf import MEASUREMENTS, AugmentedEKF
from mares_logs.estimation.replay import _held
from mares_logs.sim import mission_from_dict, simulate
from mares_logs.vehicle import load_vehicle


def make_log(duration_s: float):
    """A simulated dive: depth steps every 20 s, surge 0.6 m/s (both thrusters busy)."""
    n = int(duration_s // 20) + 2
    t = [20.0 * i for i in range(n)]
    z = [2.0 + 1.5 * ((i // 2) % 2) for i in range(n)]
    m = mission_from_dict({"name": "speed", "duration_s": duration_s, "seed": 7, "initial_depth_m": 2.0,
                           "initial_surge_mps": 0.6,
                           "reference": {"t_s": t, "depth_m": z, "surge_mps": [0.6] * n}})
    return simulate(m).frame


def inputs(frame):
    df = frame.data
    Y = np.column_stack([df[c].to_numpy(float) if c in df else np.full(len(df), np.nan)
                         for c in MEASUREMENTS])
    return (df["t_s"].to_numpy(float), _held(df, "thrust_stern_n"), _held(df, "thrust_bow_n"),
            _held(df, "surge_mps"), Y)


def initial(ekf: AugmentedEKF, t, cs, cb, u, Y):
    k0 = int(max(np.flatnonzero(~np.isnan(a))[0] for a in (cs, cb, Y[:, 0], Y[:, 1], u)))
    last = [Y[: k0 + 1, i][~np.isnan(Y[: k0 + 1, i])] for i in range(3)]
    th = last[1][-1]
    ekf.reset(z=last[0][-1] + ekf.x_s * np.sin(th), theta=th, q=last[2][-1], f_vert=(cs[k0], cb[k0]), t=t[k0])
    return k0


def run_filterpy(ekf0: AugmentedEKF, t, cs, cb, u, Y, k0, N):
    """filterpy's EKF with the same model functions; returns (x history, P last, seconds)."""
    n = ekf0.n
    f = ExtendedKalmanFilter(dim_x=n, dim_z=len(MEASUREMENTS))
    f.x = ekf0.x.reshape(n, 1).copy()
    f.P = ekf0.P.copy()
    c, qc, tau, Rd = ekf0.c, ekf0.qc, ekf0.tau, ekf0.R
    lag = ekf0.lag.copy()
    cmd = np.zeros(ekf0.n_thr)
    inp = np.zeros(12)
    work = np.empty(KN.WORK + ekf0.n_thr)
    F = np.empty((n, n))
    xn = np.empty(n)
    Hrow = np.empty(n)
    ctx = {}

    def predict_x(_u=0):
        KN.propagate(f.x.ravel(), cmd, lag, tau, inp, ctx["dt"], c, work, xn)
        f.x = xn.reshape(n, 1).copy()

    f.predict_x = predict_x

    def hjac(x, idx):
        H = np.empty((len(idx), n))
        for r, i in enumerate(idx):
            KN.meas_row(x.ravel(), inp, i, c, Hrow)
            H[r] = Hrow
        return H

    def hx(x, idx):
        return np.array([[KN.meas_row(x.ravel(), inp, i, c, Hrow)] for i in idx])

    X = np.empty((N, n))
    X[0] = f.x.ravel()
    t0 = time.perf_counter()
    for k in range(k0 + 1, k0 + N):
        span = t[k] - t[k - 1]
        m = max(int(np.ceil(span / ekf0.max_step - 1e-9)), 1)
        dt = span / m
        ctx.update(dt=dt)
        cmd[ekf0.i_stern], cmd[ekf0.i_bow], inp[6] = cs[k - 1], cb[k - 1], u[k - 1]
        for _ in range(m):
            KN.transition(f.x.ravel(), cmd, lag, tau, inp, dt, c, F)
            f.F = F
            f.Q = np.diag(qc * dt)
            f.predict()
            KN.lagged(cmd, lag, tau, dt, lag)
        idx = [i for i in range(len(MEASUREMENTS)) if not np.isnan(Y[k, i])]
        if idx:
            f.update(Y[k, idx].reshape(-1, 1), hjac, hx, R=np.diag(Rd[idx]), args=(idx,), hx_args=(idx,))
        X[k - k0] = f.x.ravel()
    return X, f.P, time.perf_counter() - t0


def run_ours(ekf: AugmentedEKF, t, cs, cb, u, Y, k0, N):
    X = np.empty((N, ekf.n))
    X[0] = ekf.x
    t0 = time.perf_counter()
    for k in range(k0 + 1, k0 + N):
        ekf.predict(t[k] - t[k - 1], (cs[k - 1], cb[k - 1]), u[k - 1])
        ekf.update(t[k], Y[k])
        X[k - k0] = ekf.x
    return X, ekf.P.copy(), time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=20000, help="steps compared with filterpy")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    steps = 5000 if args.quick else args.steps
    hour = 600.0 if args.quick else 3600.0
    vp = load_vehicle()
    cfg = EkfConfig()
    frame = make_log(max(steps / 50 + 10, 60))
    t, cs, cb, u, Y = inputs(frame)
    ours = AugmentedEKF(vp, cfg)
    k0 = initial(ours, t, cs, cb, u, Y)
    N = min(steps, t.size - k0)
    ref = AugmentedEKF(vp, cfg)
    initial(ref, t, cs, cb, u, Y)
    # warm up the JIT (compilation is cached on disk; not part of the timing)
    warm = AugmentedEKF(vp, cfg)
    initial(warm, t, cs, cb, u, Y)
    run_ours(warm, t, cs, cb, u, Y, k0, 50)
    run_filterpy(warm, t, cs, cb, u, Y, k0, 50)
    Xf, Pf, sf = run_filterpy(ref, t, cs, cb, u, Y, k0, N)
    Xo, Po, so = run_ours(ours, t, cs, cb, u, Y, k0, N)
    sub = frame.data.iloc[: k0 + N].reset_index(drop=True)
    from mares_logs.frame import Frame

    run_ekf(Frame(sub.iloc[:200], frame.events, frame.meta), vp, cfg)  # JIT warm-up
    t1 = time.perf_counter()
    tr = run_ekf(Frame(sub, frame.events, frame.meta), vp, cfg)
    sr = time.perf_counter() - t1
    dx = float(np.max(np.abs(Xf - Xo)))
    dxr = float(np.max(np.abs(tr.x - Xo)))
    dp = float(np.max(np.abs(Pf - Po)))
    print(f"EKF speed, {N} steps of a simulated 50 Hz log, {ours.n}-state filter (bias states "
          f"{'on' if cfg.use_bias_states else 'off'}), same model and data:")
    print(f"  filterpy ExtendedKalmanFilter : {N / sf:10.0f} steps/s ({1e6 * sf / N:7.1f} µs/step)")
    print(f"  AugmentedEKF (incremental API): {N / so:10.0f} steps/s ({1e6 * so / N:7.1f} µs/step)  "
          f"{sf / so:5.1f}x filterpy")
    print(f"  run_ekf (offline replay)      : {N / sr:10.0f} steps/s ({1e6 * sr / N:7.1f} µs/step)  "
          f"{sf / sr:5.1f}x filterpy")
    print(f"  max |x_filterpy - x_ours| = {dx:.2e}, max |P_filterpy - P_ours| (last step) = {dp:.2e}, "
          f"max |x_run_ekf - x_incremental| = {dxr:.2e}  ({'OK' if max(dx, dp, dxr) < 1e-9 else 'MISMATCH'} "
          "at 1e-9)")
    long = make_log(hour)
    t1 = time.perf_counter()
    tr = run_ekf(long, vp, cfg)
    sl = time.perf_counter() - t1
    n_ahrs = int(long.data["pitch_rad"].notna().sum())
    print(f"  run_ekf on a {hour / 60:.0f}-minute log ({n_ahrs} AHRS samples, {len(tr)} steps): {sl:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
