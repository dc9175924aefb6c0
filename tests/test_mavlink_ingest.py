"""End to end: MAVLink / DataFlash logs -> standard frame through the presets (open_log)."""

from __future__ import annotations

import numpy as np
import pytest
from _mavlink_helpers import write_mares_tlog

from mares_logs.errors import MaresError, MissingChannelError
from mares_logs.ingest import open_log
from mares_logs.ingest.tlog import decode_tlog

TLOGS = ["ardusub-small.tlog", "ardusub-badcrc.tlog", "blueos-bench.tlog"]
BINS = ["ardusub-bench.BIN", "ardusub-sea-guided.BIN"]


@pytest.mark.parametrize("name", TLOGS + BINS)
def test_real_mavlink_logs_ingest(real_logs, name):
    res = open_log(real_logs / name)
    assert res.preset_name == ("ardusub-tlog" if name.endswith(".tlog") else "ardusub-dataflash")
    d = res.frame.data
    for col in ("depth_m", "pitch_rad", "pitch_rate_rad_s", "thrust_m5_n", "mode"):
        assert d[col].notna().sum() > 0, col
    lim = 70.0  # N: one T200 at 20 V reaches 65.9 N; per-motor columns, no pair sums
    for col in [c for c in d.columns if c.startswith("thrust_m") and c.endswith("_n")]:
        v = d[col].dropna()
        assert (v.abs() <= lim).all(), col
    assert "thrust_bow_n" not in d and "thrust_stern_n" not in d
    assert (d["pitch_rad"].dropna().abs() < 1.0).all()  # radians, not degrees
    assert any("format: " in n for n in res.notes) and any("mapping: " in n for n in res.notes)


def test_tlog_frame_depth_agrees_with_relative_alt(real_logs):
    path = real_logs / "ardusub-badcrc.tlog"
    fr = open_log(path).frame
    t, z = fr.series("depth_m")
    raw = decode_tlog(path)
    g = raw.tables["GLOBAL_POSITION_INT"]
    tg = g.t - fr.meta.start_time_unix_s
    err = np.interp(tg, t, z) + g.fields["relative_alt"] * 1e-3
    assert np.percentile(np.abs(err), 95) < 0.03


def test_tlog_thruster_signs(real_logs):
    d = open_log(real_logs / "ardusub-small.tlog").frame.data
    both = d[["thrust_m5_n", "thrust_m5_raw"]].dropna()
    # this vehicle's MOT_5_DIRECTION = -1 (its PARAM_VALUE), so a pulse above the T200's
    # dead band pushes UP (- along motor 5's direction, + down)
    assert ((both.thrust_m5_n < 0) == (both.thrust_m5_raw > 1528)).all()
    assert ((both.thrust_m5_n > 0) == (both.thrust_m5_raw < 1472)).all()
    assert (both.thrust_m5_n > 0).any() and (both.thrust_m5_n < 0).any()


def test_sea_dataflash_depth_and_modes(real_logs):
    fr = open_log(real_logs / "ardusub-sea-guided.BIN").frame
    d = fr.data
    z = d["depth_m"].dropna()
    assert 12.0 < z.min() and z.max() < 14.0  # + down
    ref = d["depth_ref_m"].dropna()
    assert abs(ref.median() - z.median()) < 0.5
    modes = set(d["mode"].dropna())
    assert "normal" in modes and "other" in modes  # ALT_HOLD and the other ArduSub modes
    assert (fr.events["kind"] == "mode_change").sum() >= 2


def test_truncated_dataflash_error_or_intact_part(real_logs, tmp_path):
    path = real_logs / "arduplane-truncated.BIN"
    with pytest.raises(MissingChannelError) as exc:  # a plane: no preset fits, said in one line
        open_log(path)
    assert path.name in str(exc.value) and "\n" not in str(exc.value)
    m = tmp_path / "plane.toml"
    m.write_text('[mapping]\nname = "plane"\nformats = ["dataflash"]\n'
                 '[[column]]\nname = "depth_m"\nsource = "BARO"\nfield = "Alt"\nsign = -1.0\n'
                 '[[column]]\nname = "pitch_rad"\nsource = "ATT"\nfield = "Pitch"\nunit = "deg"\n')
    res = open_log(path, mapping=m)
    assert res.raw_report.stopped_early and res.raw_report.stopped_at_byte == 65512
    assert any(n.startswith("partial:") and "65512" in n for n in res.notes)
    assert res.frame.data["pitch_rad"].notna().sum() == 24


def test_mares_tlog_preset_roundtrip(tmp_path, vehicle):
    path = tmp_path / "sim.tlog"
    truth = write_mares_tlog(path, rho=vehicle.rigid_body.rho_kg_m3, g=vehicle.rigid_body.g_m_s2)
    res = open_log(path)
    assert res.preset_name == "mares-tlog"
    fr = res.frame
    t, z = fr.series("depth_m")
    np.testing.assert_allclose(z, truth["z"], atol=2e-3)  # float32 hPa resolution
    np.testing.assert_allclose(t + fr.meta.start_time_unix_s, truth["t"], atol=1e-6)
    d = fr.data
    assert set(d["mode"].dropna()) == {"normal", "stern_only"}
    assert d["depth_ref_m"].dropna().eq(5.0).all() and d["surge_ref_mps"].dropna().eq(1.0).all()
    assert set(d["surge_source"].dropna()) == {"commanded"}
    assert d["thrust_port_n"].dropna().gt(0).all()
    assert (fr.events["text"] == "bow thruster fault injected").sum() == 1
    assert res.raw_report.skipped["other_source"] == 20  # the ground station's heartbeats


def test_damaged_logs_through_open_log(tmp_path, real_logs):
    rng = np.random.default_rng(11)
    for name in ("ardusub-small.tlog", "ardusub-bench.BIN"):
        data = bytearray((real_logs / name).read_bytes()[:200_000])
        for i in range(4):
            b = bytearray(data)
            for j in rng.integers(0, len(b), 40):
                b[j] ^= 0x5A
            b = b[: int(rng.integers(1000, len(b)))]
            p = tmp_path / f"d{i}{(real_logs / name).suffix}"
            p.write_bytes(bytes(b))
            try:
                open_log(p)
            except MaresError as exc:
                assert p.name in str(exc) and "\n" not in str(exc)


def test_implausible_values_are_counted_not_fatal(tmp_path):
    """Values outside the frame's physical bounds (a broken sensor: pitch 100 rad, a thruster
    pulse far off the curve's end is clipped) are dropped and counted in the mapping report."""
    from pymavlink.dialects.v20 import ardupilotmega as mav

    veh = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    p = tmp_path / "weird.tlog"
    with p.open("wb") as fh:
        for k in range(100):
            stamp = int((1.7e9 + k * 0.1) * 1e6).to_bytes(8, "big")
            pitch = 100.0 if k % 10 == 0 else 0.01
            msgs = [veh.attitude_encode(k * 100, 0.0, pitch, 0.0, 0.0, 0.0, 0.0),
                    veh.scaled_pressure2_encode(k * 100, 1013.25 + k, 0.0, 1500, 0)]
            if k % 10 == 0:
                msgs.append(veh.heartbeat_encode(mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                 209, 19, 4))
            fh.write(b"".join(stamp + bytes(m.pack(veh)) for m in msgs))
    res = open_log(p)
    col = next(c for c in res.mapping_report.columns if c.column == "pitch_rad")
    assert col.out_of_bounds == 10 and col.samples_out == 90
    assert res.frame.data["pitch_rad"].dropna().abs().max() < 1.0


def test_blueos_bench_implausible_attitude_reported_as_is(real_logs):
    res = open_log(real_logs / "blueos-bench.tlog")
    roll = res.frame.data["roll_rad"].dropna()
    assert -1.7 < roll.median() < -1.5  # README: roll about -92 degrees, kept (within bounds)
    assert res.raw_report.skipped == {"other_source": 455}  # nothing damaged, only filtered


def test_simulator_tlog_ingests_like_its_mcap(tmp_path):
    """The simulator writes the same run as MCAP and as tlog; through their presets
    (mares-mcap, mares-tlog) both give the same frame, up to the tlog's float32/µs
    quantisation."""
    from _sim_helpers import small_mission

    from mares_logs.sim import simulate
    from mares_logs.sim.writers import write_logs

    fault = {"thruster": "bow", "kind": "reversed", "onset_s": 4.0, "gamma": 2.0}
    res = simulate(small_mission(duration_s=8.0, faults=[fault]))
    paths = write_logs(res, tmp_path)
    a, b = open_log(paths["mcap"]), open_log(paths["tlog"])
    assert (a.preset_name, b.preset_name) == ("mares-mcap", "mares-tlog")
    fa, fb = a.frame, b.frame
    assert fb.meta.start_time_unix_s == pytest.approx(fa.meta.start_time_unix_s, abs=1e-5)
    for col, tol in (("depth_m", 2e-3), ("pitch_rad", 1e-6), ("pitch_rate_rad_s", 1e-6),
                     ("depth_ref_m", 1e-5), ("thrust_stern_n", 0.1), ("thrust_bow_n", 0.1)):
        ta, va = fa.series(col)
        tb, vb = fb.series(col)
        assert va.size == vb.size > 0, col
        np.testing.assert_allclose(tb + fb.meta.start_time_unix_s, ta + fa.meta.start_time_unix_s,
                                   atol=2e-6, err_msg=col)
        np.testing.assert_allclose(vb, va, atol=tol, err_msg=col)
    ma, mb_ = fa.series("mode")[1], fb.series("mode")[1]
    assert list(ma) == list(mb_)
    assert b.raw_report.skipped == {}


def test_cli_info_and_ingest_on_mavlink_logs(tmp_path, real_logs, capsys):
    import json

    from mares_analyze.main import main

    from mares_logs.frame import load_frame

    log = real_logs / "ardusub-badcrc.tlog"
    assert main(["info", str(log), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["format"] == "tlog" and d["mapping"] == "ardusub-tlog"
    out = tmp_path / "f.parquet"
    assert main(["ingest", str(log), "-o", str(out), "-O", "system=1", "-O", "component=1"]) == 0
    capsys.readouterr()
    fr = load_frame(out)
    assert fr.meta.source_format == "tlog" and fr.meta.mapping == "ardusub-tlog"
    assert fr.data["depth_m"].notna().sum() == 627
    # the truncated plane log: exit 2, one line naming the file, saying it was cut
    plane = real_logs / "arduplane-truncated.BIN"
    assert main(["ingest", str(plane), "-o", str(tmp_path / "p.parquet")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "arduplane-truncated.BIN" in err[0] and "65512" in err[0]
