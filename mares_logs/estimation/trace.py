"""The :class:`Trace`: everything the EKF replay computed, step by step.

One row per filter step (each distinct sample time of the frame from the filter's start):
state, P's diagonal, the 2×2 γ block of P, the joint innovations y − h(s⁻) and the diagonal
of S per measurement (NaN where that measurement was absent), NIS and its degrees of freedom,
the inputs as held (commands, surge), plus the effective configuration. Saved as Parquet
with the configuration and warnings in the file metadata.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from ..parquet_meta import read_with_meta, write_table

META_KEY = b"mares_logs.trace"


@dataclass
class Trace:
    t: np.ndarray  # (N,) [s], frame time
    state_names: tuple[str, ...]
    x: np.ndarray  # (N, n) posterior state
    p_diag: np.ndarray  # (N, n) diagonal of P (variances)
    p_gamma: np.ndarray  # (N, 2, 2) γ block of P
    meas_names: tuple[str, ...]
    innovation: np.ndarray  # (N, m) y − h(s⁻), NaN where absent
    innovation_var: np.ndarray  # (N, m) diag(S), NaN where absent
    nis: np.ndarray  # (N,) νᵀ S⁻¹ ν
    nis_dof: np.ndarray  # (N,) number of measurements used (0: prediction only)
    f_stern_cmd_n: np.ndarray  # (N,) commands as held (zero-order hold)
    f_bow_cmd_n: np.ndarray
    surge_mps: np.ndarray  # (N,) surge speed used as input
    config: dict[str, Any] = field(default_factory=dict)  # effective configuration (ekf + vehicle)
    config_hash: str = ""
    source: str = ""  # the log or frame the trace was computed from
    surge_source: str = ""  # "surge_mps", "surge_ref_mps" or "zero"
    warnings: list[str] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)  # rows used/skipped, updates per slot

    def __len__(self) -> int:
        return int(self.t.size)

    def col(self, name: str) -> np.ndarray:
        """One state's posterior series by name."""
        return self.x[:, self.state_names.index(name)]

    def sigma(self, name: str) -> np.ndarray:
        return np.sqrt(self.p_diag[:, self.state_names.index(name)])

    @property
    def gamma(self) -> np.ndarray:
        """(N, 2) [γ_s, γ_b]."""
        return self.x[:, 4:6]

    def to_frame(self) -> pd.DataFrame:
        """Flat table: t_s, states, var_<state>, P_gamma_sb, innov_<meas>, innov_var_<meas>,
        nis, nis_dof, f_stern_cmd_n, f_bow_cmd_n, surge_mps."""
        cols: dict[str, np.ndarray] = {"t_s": self.t}
        for i, n in enumerate(self.state_names):
            cols[n] = self.x[:, i]
        for i, n in enumerate(self.state_names):
            cols[f"var_{n}"] = self.p_diag[:, i]
        cols["P_gamma_sb"] = self.p_gamma[:, 0, 1]
        for i, n in enumerate(self.meas_names):
            cols[f"innov_{n}"] = self.innovation[:, i]
            cols[f"innov_var_{n}"] = self.innovation_var[:, i]
        cols["nis"] = self.nis
        cols["nis_dof"] = self.nis_dof.astype("int16")
        cols["f_stern_cmd_n"] = self.f_stern_cmd_n
        cols["f_bow_cmd_n"] = self.f_bow_cmd_n
        cols["surge_mps"] = self.surge_mps
        return pd.DataFrame(cols)

    def metadata(self) -> dict[str, Any]:
        return {"state_names": list(self.state_names), "meas_names": list(self.meas_names),
                "config": self.config, "config_hash": self.config_hash, "source": self.source,
                "surge_source": self.surge_source, "warnings": self.warnings, "counts": self.counts}

    def save(self, path: str | Path, *, protect=()) -> Path:
        """Write the trace as Parquet (config, warnings, names in the metadata); atomic, and
        never onto the log it was computed from (or a ``protect`` path)."""
        from ..outputs import atomic_path

        path = Path(path)
        table = pa.Table.from_pandas(self.to_frame(), preserve_index=False)
        meta = {**(table.schema.metadata or {}), META_KEY: json.dumps(self.metadata(), default=str).encode()}
        with atomic_path(path, protect=[self.source, *protect], what="trace") as tmp:
            write_table(table.replace_schema_metadata(meta), tmp)
        return path


def load_trace(path: str | Path) -> Trace:
    """Read a trace written by :meth:`Trace.save`."""
    table, info = read_with_meta(path, META_KEY, "an EKF trace")
    df = table.to_pandas()
    sn, mn = tuple(info["state_names"]), tuple(info["meas_names"])
    pg = np.empty((len(df), 2, 2))
    pg[:, 0, 0] = df["var_gamma_stern"]
    pg[:, 1, 1] = df["var_gamma_bow"]
    pg[:, 0, 1] = pg[:, 1, 0] = df["P_gamma_sb"]
    return Trace(
        t=df["t_s"].to_numpy(float), state_names=sn, x=df[list(sn)].to_numpy(float),
        p_diag=df[[f"var_{n}" for n in sn]].to_numpy(float), p_gamma=pg, meas_names=mn,
        innovation=df[[f"innov_{n}" for n in mn]].to_numpy(float),
        innovation_var=df[[f"innov_var_{n}" for n in mn]].to_numpy(float),
        nis=df["nis"].to_numpy(float), nis_dof=df["nis_dof"].to_numpy(int),
        f_stern_cmd_n=df["f_stern_cmd_n"].to_numpy(float), f_bow_cmd_n=df["f_bow_cmd_n"].to_numpy(float),
        surge_mps=df["surge_mps"].to_numpy(float), config=info.get("config", {}),
        config_hash=info.get("config_hash", ""), source=info.get("source", ""),
        surge_source=info.get("surge_source", ""), warnings=list(info.get("warnings", [])),
        counts=dict(info.get("counts", {})),
    )
