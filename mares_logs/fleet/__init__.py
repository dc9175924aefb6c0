"""A fleet of dives: the Dask engine behind ``report DIR`` (:mod:`.engine`), the Parquet results
dataset (:mod:`.results`), γ trends per thruster across dives (:mod:`.trends`) and detector
thresholds calibrated to a false-alarm rate from the healthy dives (:mod:`.thresholds`).
docs/fleet.md describes each."""
