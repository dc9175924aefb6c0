from __future__ import annotations

import subprocess
import sys

from mares_analyze.main import main

from mares_logs import __version__


def test_help_and_version(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "exit codes" in out and "mares-analyze" in out
    assert main(["--version"]) == 0
    assert __version__ in capsys.readouterr().out


def test_vehicle_command_json(capsys):
    assert main(["vehicle", "--json"]) == 0
    import json

    out = json.loads(capsys.readouterr().out)
    assert out["buoyancy_n"] > out["weight_n"]
    assert out["unmonitored_thrusters"] == ["port", "stbd"]


def test_vehicle_command_heavy_derives_b_from_the_thruster_list(capsys):
    import json

    assert main(["vehicle", "--vehicle", "bluerov2_heavy", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    B = out["thruster_matrix_B"]
    assert out["thrusters"] == [f"m{i}" for i in range(1, 9)]
    # m5 (front starboard vertical, + down): heave +1, roll arm +0.218 m, pitch arm -0.120 m
    assert [round(B[r][4], 3) for r in (2, 3, 4)] == [1.0, 0.218, -0.12]
    assert all(f < 0 for n, f in out["trim_thrust_n"].items() if n in ("m5", "m6", "m7", "m8"))  # 1 N heavy


def test_input_error_is_one_line_exit_2(tmp_path, capsys):
    code = main(["vehicle", "--vehicle", str(tmp_path / "missing.toml")])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing.toml" in err[0] and "Traceback" not in err[0]


def test_usage_error_exit_2():
    assert main(["no-such-command"]) == 2


def test_installed_entry_point_runs():
    r = subprocess.run([sys.executable, "-m", "mares_analyze", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and __version__ in r.stdout
