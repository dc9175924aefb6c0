"""Ground truth of a simulated ArduSub ROV log: ``<name>.truth.mcap``.

Like the MARES samples, the truth lives in MCAP metadata records, never in the measurement
logs: ``mares.mission`` (the mission, JSON and TOML) and ``mares.truth`` (faults with onset,
true and logged MOT_n_DIRECTION, model errors, seed). Because an ArduSub log has no MCAP of
its own, this file also carries the true time series at the servo rate on JSON topics:

* ``/truth/thrusters``: per motor (m1..): commanded force f_cmd = D_true·curve(PWM, V) [N],
  actual (lagged) force, effective force after the fault, injected γ, PWM [µs], out [−1, 1];
* ``/truth/state``: η = [x, y, z, φ, θ, ψ], ν = [u, v, w, p, q, r], battery voltage, mode.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, IndexType, Writer

from ...outputs import atomic_open
from ..ardusub.loop import RovResult
from .canonical import dumps

LIBRARY = "mares-logs simulator (ardusub truth, mcap json v1)"


def _schema(title: str, props: dict[str, str]) -> bytes:
    return (json.dumps({"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title,
                        "type": "object",
                        "properties": {k: {"type": "array" if k != "mode" and k != "volt_v" else "number",
                                           "description": v} for k, v in props.items()}},
                       indent=2) + "\n").encode()


THRUSTER_FIELDS = {"f_cmd_n": "commanded force per motor along its direction [N]",
                   "f_act_n": "actual force after the thruster lag [N]",
                   "f_eff_n": "effective force after the fault [N]", "gamma": "injected γ per motor",
                   "pwm_us": "PWM per motor [µs]", "out": "mixer output per motor [-1, 1]"}
STATE_FIELDS = {"eta": "[x, y, z, φ, θ, ψ] (NED m, rad)", "nu": "[u, v, w, p, q, r] (FRD m/s, rad/s)",
                "volt_v": "battery voltage [V]", "mode": "ArduSub mode number"}


def _row(arr: np.ndarray) -> list:
    return [None if not np.isfinite(v) else round(float(v), 6) for v in np.asarray(arr, dtype=float)]


def write_ardusub_truth(result: RovResult, path: str | Path) -> Path:
    path = Path(path)
    tr, m = result.truth, result.mission
    every = int(round(1.0 / (m.sensors.servo_rate_hz * m.control_dt_s)))
    start_ns = int(round(m.start_time_unix_s * 1e9))
    with atomic_open(path, "wb", what="sample log") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD,
                   index_types=IndexType.CHUNK | IndexType.METADATA | IndexType.ATTACHMENT)
        w.start(profile="", library=LIBRARY)
        s1 = w.register_schema("mares.TruthThrusters", "jsonschema",
                               _schema("mares.TruthThrusters", THRUSTER_FIELDS))
        s2 = w.register_schema("mares.TruthState", "jsonschema", _schema("mares.TruthState", STATE_FIELDS))
        c1 = w.register_channel("/truth/thrusters", "json", s1,
                                metadata={"motors": ",".join(result.motor_names)})
        c2 = w.register_channel("/truth/state", "json", s2)
        for seq, k in enumerate(range(0, tr["t_s"].size, every)):
            t_ns = start_ns + k * m.dt_ns
            th = {"f_cmd_n": _row(tr["f_cmd"][k]), "f_act_n": _row(tr["f_act"][k]),
                  "f_eff_n": _row(tr["f_eff"][k]), "gamma": _row(tr["gamma"][k]),
                  "pwm_us": [int(p) for p in tr["pwm"][k]], "out": _row(tr["out"][k])}
            sd = {"eta": _row(tr["eta"][k]), "nu": _row(tr["nu"][k]),
                  "volt_v": round(float(tr["volt_v"][k]), 4), "mode": int(tr["mode"][k])}
            for ch, payload in ((c1, th), (c2, sd)):
                w.add_message(ch, log_time=t_ns, publish_time=t_ns, sequence=seq,
                              data=json.dumps(payload, separators=(",", ":"), allow_nan=False).encode())
        md = {"name": m.name, "description": m.description, "seed": str(m.seed), "json": dumps(m.to_dict())}
        if m.source and Path(m.source).is_file():
            md["toml"] = Path(m.source).read_text(encoding="utf-8")
        w.add_metadata("mares.mission", md)
        gt = result.ground_truth
        w.add_metadata("mares.truth", {"json": dumps(gt), "faults": dumps(gt["faults"]),
                                       "model_errors": dumps(gt["model_errors"])})
        w.finish()
    return path
