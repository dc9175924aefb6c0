"""Issue 18: the fleet engine on a Dask LocalCluster of 2 workers, the results dataset and its
readers, γ trends on a simulated fleet of 60 dives, thresholds for a false-alarm rate."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from mares_analyze.main import main

from mares_logs.fleet import results as fr
from mares_logs.fleet.simfleet import simulate_dive, write_dive
from mares_logs.report.fleet import write_fleet

DAY = 86400.0


@pytest.fixture(scope="module")
def cluster():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as lc, \
            Client(lc) as client:
        yield client


@pytest.fixture(scope="module")
def small_fleet(tmp_path_factory):
    d = tmp_path_factory.mktemp("fleet")
    for i in range(3):
        write_dive(d / "a" / f"dive{i}.parquet", 10 + i, 30.0, start_unix_s=1.7e9 + i * DAY)
    write_dive(d / "b" / "lost.parquet", 20, 40.0, loss=0.9, thruster="bow", onset_s=15.0, start_unix_s=1.7e9)
    (d / "broken.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x00garbage" * 50)
    return d


def _logs(d):
    from mares_logs.fleet.engine import list_logs

    return list_logs(d)


def test_engine_on_a_cluster_records_errors_writes_dataset_and_skips_unchanged(small_fleet, cluster, tmp_path):
    out = tmp_path / "out"
    res = write_fleet(_logs(small_fleet), out, root=small_fleet, client=cluster)
    assert res.engine["kind"] == "scheduler" and res.engine["workers"] == 2
    by = {e.log.rsplit("/", 1)[-1]: e for e in res.entries}
    assert len(by) == 5 and not by["broken.mcap"].ok and by["broken.mcap"].error.startswith(str(small_fleet))
    assert by["lost.parquet"].summary["status"] == "fault" and by["lost.parquet"].summary["faulty_thrusters"] == ["bow"]
    assert all(by[f"dive{i}.parquet"].summary["status"] == "no_fault" for i in range(3))
    assert all((out / e.report).is_file() for e in res.entries if e.ok)
    df = pd.read_parquet(out / "results")
    assert len(df) == 4 * 2 + 1  # two thrusters per analysed dive, one error row
    err = df[df["verdict"] == "error"]
    assert len(err) == 1 and err["log"].iloc[0].endswith("broken.mcap") and err["error"].iloc[0]
    lost = df[df["log"].str.endswith("lost.parquet")].set_index("thruster")
    assert lost.loc["bow", "thruster_events"] >= 1 and lost.loc["stern", "thruster_events"] == 0
    assert lost.loc["bow", "gamma_mean"] > lost.loc["stern", "gamma_mean"]
    assert (df.loc[df["verdict"] != "error", "start_utc"].notna()).all()
    index = (out / "index.html").read_text()
    assert "Logs that could not be read (1)" in index and "γ trends per thruster" in index

    again = write_fleet(_logs(small_fleet), out, root=small_fleet, client=cluster)
    assert sum(e.cached for e in again.entries) == 4  # the broken log is tried again; the others skipped
    assert len(pd.read_parquet(out / "results")) == 9
    write_dive(small_fleet / "a" / "dive1.parquet", 99, 30.0, start_unix_s=1.7e9 + DAY)  # new bytes
    third = write_fleet(_logs(small_fleet), out, root=small_fleet, client=cluster)
    redone = sorted(e.log.rsplit("/", 1)[-1] for e in third.entries if not e.cached)
    assert redone == ["broken.mcap", "dive1.parquet"]
    cfg = tmp_path / "analysis.toml"
    cfg.write_text("[detector]\ndelta_threshold = 2.5\n")
    fourth = write_fleet(_logs(small_fleet), out, root=small_fleet, client=cluster, analysis=str(cfg))
    assert not any(e.cached for e in fourth.entries)  # another configuration: every log again


def test_results_dataset_schema_and_readers(small_fleet, tmp_path):
    out = tmp_path / "out"
    write_fleet(_logs(small_fleet), out, root=small_fleet, jobs=1, reports=False)
    files = sorted((out / "results").rglob("*.parquet"))
    assert {f.parent.name.split("=")[0] for f in files} == {"vehicle"}
    schema = pq.read_schema(files[0])
    assert [n for n in schema.names] == [n for n in fr.NAMES if n != "vehicle"]  # vehicle lives in the path
    doc = json.loads(fr.SCHEMA_FILE.read_text())
    assert doc == fr.json_schema(), "stale schema: python -m mares_logs.fleet.results --write"
    assert list(doc["properties"]) == list(fr.NAMES)
    import dask.dataframe as dd

    ddf = dd.read_parquet(str(out / "results")).compute()
    assert len(ddf) == 9 and set(ddf["thruster"]) == {"stern", "bow", ""}
    duckdb = pytest.importorskip("duckdb")
    con = duckdb.connect()
    n, veh = con.execute(f"select count(*), count(distinct vehicle) from read_parquet('{out}/results/**/*.parquet', "
                         "hive_partitioning=true)").fetchone()
    assert n == 9 and veh == 2  # the MARES dives and the unreadable log's "unknown"


def test_fsspec_url_and_cli_scheduler(small_fleet, cluster, tmp_path, capsys):
    import fsspec

    mem = fsspec.filesystem("memory")
    for p in ["a/dive0.parquet", "broken.mcap"]:
        mem.pipe(f"/fleet18/{p}", (small_fleet / p).read_bytes())
    addr = cluster.scheduler.address
    out = tmp_path / "out"
    code = main(["report", "memory://fleet18", "-o", str(out), "--scheduler", addr, "--json"])
    res = json.loads(capsys.readouterr().out)
    assert code == 2 and res["failed"] == 1 and res["reports"] == 1 and res["engine"]["address"] == addr
    ok = [e for e in res["entries"] if not e["error"]][0]
    assert ok["log"].startswith("memory://") and ok["log"].endswith("/fleet18/a/dive0.parquet")
    assert ok["summary"]["status"] == "no_fault"
    assert main(["report", str(small_fleet), "-o", str(tmp_path / "x"), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--scheduler tcp://127.0.0.1:9: cannot connect" in err[0]


# -- γ trends: 60 dives, the stern thruster wearing 0 -> 0.3, the bow healthy -----------------

@pytest.fixture(scope="module")
def wearing_fleet(tmp_path_factory):
    d = tmp_path_factory.mktemp("wearing")
    for i in range(60):
        write_dive(d / f"dive{i:02d}.parquet", 500 + i, 40.0, loss=0.3 * i / 59, thruster="stern",
                   start_unix_s=1.7e9 + i * 2 * DAY)
    out = d / "out"
    write_fleet(_logs(d), out, root=d, jobs=1, reports=False)
    return out


def test_trends_flag_the_wearing_thruster_only(wearing_fleet, capsys):
    assert main(["trends", str(wearing_fleet), "--limit", "0.5", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    t = {x["thruster"]: x for x in res["trends"]}
    assert set(t) == {"stern", "bow"} and t["stern"]["dives"] == 60
    assert t["stern"]["warning"] and not t["bow"]["warning"]
    # the true slope is 0.3 / 59 per dive and the last dive is at 0.3: 0.2 / (0.3 / 59) ≈ 39 dives to 0.5;
    # the filter reads these losses a few per cent low (γ̂ ≈ 0.29 for 0.3), which the range (the slope's
    # statistical uncertainty only) does not cover, so the projection is checked to within 50 %
    assert t["stern"]["slope_per_dive"] == pytest.approx(0.3 / 59, rel=0.2)
    assert t["stern"]["last_fitted"] == pytest.approx(0.3, abs=0.05)
    lo, hi = t["stern"]["dives_to_limit_range"]
    assert lo <= t["stern"]["dives_to_limit"] <= hi and 39 / 1.5 < t["stern"]["dives_to_limit"] < 39 * 1.5
    assert abs(t["bow"]["z"]) < 3
    assert (wearing_fleet / "trends.html").is_file()
    page = (wearing_fleet / "trends.html").read_text()
    assert "Plotly.newPlot" in page and "stern" in page
    # the same trends are in the fleet index
    assert "1 warning)" in (wearing_fleet / "index.html").read_text()


def test_trend_of_healthy_noise_is_not_flagged():
    from mares_logs.fleet.trends import TrendConfig, trends_from_rows

    rng = np.random.default_rng(3)
    rows = [{"vehicle": "v", "thruster": "m1", "log": f"{i:03d}", "verdict": "no_fault", "decidable_fraction": 1.0,
             "gamma_mean": float(g), "gamma_ci95_low": float(g) - 0.05, "gamma_ci95_high": float(g) + 0.05,
             "start_utc": 1.7e9 + i * DAY} for i, g in enumerate(rng.normal(0.0, 0.03, 60))]
    (t,) = trends_from_rows(rows, TrendConfig())
    assert not t.warning and t.dives == 60
    rows[-1]["verdict"] = "model_mismatch"  # γ of a mismatched dive is not evidence
    assert trends_from_rows(rows, TrendConfig())[0].dives == 59


# -- thresholds for a false-alarm rate --------------------------------------------------------

def test_thresholds_meet_the_false_alarm_rate_on_held_out_healthy_dives(tmp_path, capsys):
    from mares_logs.estimation import load_analysis_config
    from mares_logs.fleet.thresholds import achieved_rate
    from mares_logs.vehicle import load_vehicle

    # 48 + 48 dives: the dives differ (random plant and mission per seed), and with 24 + 24 the
    # held-out rate of the δ_H statistic varied by about 2x between the two sets alone
    d = tmp_path / "healthy"
    for i in range(48):
        write_dive(d / f"h{i:02d}.parquet", 3000 + i, 120.0)
    out = tmp_path / "out"
    write_fleet(_logs(d), out, root=d, jobs=1, reports=False)
    target = 20.0
    cfg = tmp_path / "cal.toml"
    assert main(["thresholds", str(out), "--false-alarms-per-hour", str(target), "--fault-dives", "2",
                 "-o", str(cfg), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    cal = res["calibration"]
    assert cal["dives"] + sum(cal["skipped"].values()) == 48 and cal["dives"] >= 40 and cal["blocks"] >= 140
    acfg = load_analysis_config(cfg)
    assert acfg.detector.delta_threshold == pytest.approx(cal["threshold"])
    assert acfg.detector.delta_threshold < cal["base_threshold"]  # these dives are far quieter than the default
    base = load_analysis_config(None)
    assert acfg.ekf == base.ekf and acfg.detector.mode == base.detector.mode
    assert res["delay"]["calibrated"]["faults"] == 2
    held = [simulate_dive(4000 + i, 120.0) for i in range(48)]
    alarms, hours = achieved_rate(held, load_vehicle(None), acfg)
    rate = alarms / hours
    assert target / 2 <= rate <= target * 2, (alarms, hours)
    a0, _ = achieved_rate(held[:6], load_vehicle(None), base)
    assert a0 == 0  # the default threshold raises none on them: the calibration did change something


def test_thresholds_bad_input_is_one_line(tmp_path, capsys):
    assert main(["thresholds", str(tmp_path), "--false-alarms-per-hour", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no fleet cache" in err[0]
    assert main(["trends", str(tmp_path)]) == 2
    assert "no results dataset" in capsys.readouterr().err
    shutil.rmtree(tmp_path)
