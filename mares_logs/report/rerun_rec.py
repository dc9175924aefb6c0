"""A rerun recording (.rrd) of one dive: frame, EKF trace, γ, δ, events, simulated signals.

Everything goes on one timeline, ``dive_time`` (duration since log start, the frame's
t_s); when the log has an absolute start time a second timeline, ``utc``, carries the
same instants as timestamps. (Rerun adds its own ``log_time``, the time of writing, so
that name is avoided.) Signals are sent column-wise (``send_columns``): one call per
series, full resolution, no decimation.

Entity paths, named by meaning (units in the last part):

* ``/nav/<column>``: navigation columns of the frame (``/nav/depth_m``, ``/nav/pitch_rad``, ...)
* ``/guidance/<column>``: references (``/guidance/depth_ref_m``, ...)
* ``/thrusters/<name>_n``: commanded forces, ``/thrusters/raw/<name>`` raw outputs
* ``/guidance/mode``: controller mode changes (text log)
* ``/ekf/gamma/<thruster>``: γ (``stern``, ``bow``; or every monitored thruster of the N-thruster
  stage, ``m1`` … ``m8``); ``/ekf/gamma_sd/<thruster>``: its σ
* ``/ekf/state/<name>``: the other filter states; ``/ekf/innovation/<meas>`` (ν/√S)
* ``/ekf/nis``: normalized innovation squared
* ``/fdi/delta``, ``/fdi/threshold``: the fault measure and its threshold (N-thruster stage:
  δ = max_i δ_i, and ``/fdi/delta_i/<thruster>`` each thruster's δ_i)
* ``/fdi/verdict``: the estimation stage's verdict at the log's start (text log: its text, then
  the report's sentences; level ERROR for a fault, WARN for a model mismatch or undecidable, else
  INFO), the same one the HTML report, ``fdi`` and ``--json`` show
* ``/fdi/events``: fault events (text log, level WARN), ``/fdi/undecidable``: stretches; under
  a model mismatch each event text starts "NOT TRUSTED (model mismatch)"
* ``/events``: the log's own events (mode changes, operator messages)
* ``/sim/...``: simulated signals of the comparison (same paths below ``/sim``; a second
  run, e.g. the what-if, below ``/sim_2``)
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import uuid
from pathlib import Path

import numpy as np

from ..frame import COLUMN_BY_NAME, Frame
from .adapt import comparison_view, detection_view, detection_view_n, gamma_view, gamma_view_n, innovation_view
from .inputs import ReportInputs
from .summary import fmt_t, verdict_lines

_VERDICT_LEVEL = {"fault": "ERROR", "model_mismatch": "WARN", "undecidable": "WARN"}
TIMELINE = "dive_time"
UTC_TIMELINE = "utc"
APPLICATION_ID = "mares_logs"


def entity_for(column: str) -> str | None:
    """Entity path of a frame column, by its declared group; None for text columns."""
    col = COLUMN_BY_NAME.get(column)
    if col is None:
        return f"/extra/{column}" if column.startswith("x_") else None
    if col.dtype != "float64" or column == "t_s":
        return None
    if col.group == "actuation":
        name = column.removeprefix("thrust_")
        if name.endswith("_raw"):
            return f"/thrusters/raw/{name.removesuffix('_raw')}"
        return f"/thrusters/{name}"
    if col.group == "guidance":
        return f"/guidance/{column}"
    return f"/nav/{column}"


class _Writer:
    def __init__(self, rec, start_unix_s: float | None):
        import rerun as rr

        self.rr = rr
        self.rec = rec
        self.start = start_unix_s
        self.counts: dict[str, int] = {}

    def _indexes(self, t: np.ndarray) -> list:
        idx = [self.rr.TimeColumn(TIMELINE, duration=t)]
        if self.start is not None:
            idx.append(self.rr.TimeColumn(UTC_TIMELINE, timestamp=self.start + t))
        return idx

    def scalars(self, path: str, t: np.ndarray, y: np.ndarray, name: str | None = None) -> None:
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
        ok = np.isfinite(t) & np.isfinite(y)
        if not ok.any():
            return
        self.rec.send_columns(path, indexes=self._indexes(t[ok]),
                              columns=self.rr.Scalars.columns(scalars=y[ok]))
        if name:
            self.rec.log(path, self.rr.SeriesLines(names=[name]), static=True)
        self.counts[path] = int(ok.sum())

    def texts(self, path: str, t: np.ndarray, texts: list[str], level: str = "INFO") -> None:
        if len(texts) == 0:
            return
        t = np.asarray(t, dtype=float)
        self.rec.send_columns(path, indexes=self._indexes(t),
                              columns=self.rr.TextLog.columns(text=list(texts), level=[level] * len(texts)))
        self.counts[path] = len(texts)


def _frame(w: _Writer, frame: Frame, prefix: str = "") -> None:
    for column in frame.data.columns:
        path = entity_for(column)
        if path is None or not frame.has(column):
            continue
        t, y = frame.series(column)
        unit = frame.unit(column)
        w.scalars(prefix + path, t, y, name=f"{column} [{unit}]" if unit else column)
    if frame.has("mode") and not prefix:
        t, m = frame.series("mode")
        keep = np.ones(t.size, dtype=bool)
        keep[1:] = m[1:] != m[:-1]
        w.texts("/guidance/mode", t[keep], [f"mode: {v}" for v in m[keep]])


def write_recording(inputs: ReportInputs, path: str | Path, *, protect=()) -> dict[str, int]:
    """Write the .rrd; returns the number of samples written per entity path. Atomic
    (temporary file + rename), never onto the log (or a ``protect`` path)."""
    from ..outputs import atomic_path

    with atomic_path(path, protect=[inputs.provenance.log_path, inputs.frame.meta.source_path, *protect],
                     what="recording") as tmp:
        return _write_recording(inputs, tmp)


def _write_recording(inputs: ReportInputs, path: Path) -> dict[str, int]:
    import rerun as rr

    rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(uuid.uuid4()))
    rec.save(str(path))
    frame = inputs.frame
    w = _Writer(rec, frame.meta.start_time_unix_s)
    _frame(w, frame)
    ev = frame.events
    if ev is not None and len(ev):
        w.texts("/events", ev["t_s"].to_numpy(float), [f"[{k}] {x}" for k, x in zip(ev["kind"], ev["text"])])
    fdi = inputs.fdi
    if fdi is not None:
        tr = fdi.trace
        pair = inputs.pair is not None
        g = gamma_view(tr) if pair else gamma_view_n(tr)
        for th, y in g.gamma.items():  # the pair's stern/bow, or every monitored thruster (m1..m8)
            w.scalars(f"/ekf/gamma/{th}", g.t, y, name=f"γ {th}")
            w.scalars(f"/ekf/gamma_sd/{th}", g.t, g.sd[th], name=f"σ(γ {th})")
        for i, name in enumerate(tr.state_names):
            if not name.startswith("gamma_"):
                w.scalars(f"/ekf/state/{name}", g.t, np.asarray(tr.x)[:, i], name=name)
        iv = innovation_view(tr)
        for name, val in iv.normalized.items():
            w.scalars(f"/ekf/innovation/{name}", iv.t, val, name=f"{name} ν/√S")
        ok = iv.nis_dof > 0
        w.scalars("/ekf/nis", iv.t[ok], iv.nis[ok], name="NIS")
    v = inputs.verdict
    lines = verdict_lines(v, inputs.warnings)
    t_start = float(frame.t[0]) if len(frame.t) else 0.0
    w.texts("/fdi/verdict", np.full(1 + len(lines), t_start), [v.text, *lines],
            level=_VERDICT_LEVEL.get(v.kind, "INFO"))
    if fdi is not None:
        det = detection_view(inputs.pair.detection) if inputs.pair is not None else detection_view_n(fdi)
        w.scalars("/fdi/delta", det.t, det.delta, name="δ")
        if det.t.size:
            w.scalars("/fdi/threshold", det.t[[0, -1]], np.array([det.threshold] * 2), name="δ threshold")
        if inputs.any_layout is not None:  # δ_i of each thruster against the mean of the others
            dn = inputs.any_layout.detection
            for j, th in enumerate(dn.thrusters):
                w.scalars(f"/fdi/delta_i/{th}", det.t, dn.delta_i[:, j], name=f"δ {th}")
        events = v.events + v.untrusted_events
        if events:
            untrusted = "NOT TRUSTED (model mismatch): " if v.model_mismatch else ""
            w.texts("/fdi/events", np.array([e.detected_s for e in events]),
                    [f"{untrusted}{' or '.join(e.candidates)} thruster fault: onset {fmt_t(e.onset_s)}, "
                     f"γ = {e.gamma:.2f} [{e.gamma_ci95[0]:.2f}, {e.gamma_ci95[1]:.2f}], peak δ {e.peak_delta:.1f}"
                     for e in events],
                    level="WARN")
        if v.undecidable:
            w.texts("/fdi/undecidable", np.array([u.start_s for u in v.undecidable]),
                    [f"undecidable until {fmt_t(u.end_s)}: {u.reason}" for u in v.undecidable])
    if inputs.comparison is not None:
        for i, run in enumerate(comparison_view(inputs.comparison).runs):
            _frame(w, run.simulated, prefix="/sim" if i == 0 else f"/sim_{i + 1}")
    rec.flush()
    rec.disconnect()
    return w.counts


def display_available() -> bool:
    """True where a viewer window can open (X11/Wayland, or a desktop OS)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def rerun_executable() -> str | None:
    """The ``rerun`` command installed by rerun-sdk next to this interpreter, or on PATH."""
    here = Path(sys.executable).with_name("rerun")
    if here.exists():
        return str(here)
    return shutil.which("rerun")


def spawn_viewer(path: str | Path) -> subprocess.Popen:
    """Open the recording in the rerun viewer (detached)."""
    exe = rerun_executable()
    if exe is None:
        from ..errors import InputError

        raise InputError("rerun viewer not found: install rerun-sdk (it provides the 'rerun' command)")
    return subprocess.Popen([exe, str(path)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
