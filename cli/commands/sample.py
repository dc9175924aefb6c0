"""``mares-analyze sample``: simulate a mission and write its logs (MCAP, tlog; ArduSub ROVs:
tlog, DataFlash .bin and the truth MCAP)."""

from __future__ import annotations

import argparse
import sys

from mares_logs.errors import ConfigError

from ._common import print_json, want_progress
from ._ingest_args import add_quiet

# The writers' format lists, copied so that --help does not import the simulator (numpy,
# numba); tests/test_cli_startup.py checks they equal mares_logs.sim.writers'.
FORMATS = ("mcap", "tlog")  # mares_logs.sim.writers.FORMATS
ALL_FORMATS = ("mcap", "tlog", "bin", "bag", "csv")  # mares_logs.sim.writers.ALL_FORMATS
ROV_FORMATS = ("tlog", "bin", "truth")  # mares_logs.sim.writers.ardusub_logs.ROV_FORMATS
KNOWN_FORMATS = tuple(dict.fromkeys(ALL_FORMATS + ROV_FORMATS))

ORDER = 80


def register(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "sample", help="simulate a mission and write sample logs (MCAP, tlog)",
        description="Simulate a mission (a mission TOML file or the name of a built-in mission) in closed "
                    "loop with the normal two-thruster controller, inject its faults and disturbances, and "
                    "write the log in MCAP (JSON, truth in metadata), MAVLink .tlog, ArduPilot "
                    "DataFlash .bin, ROS 1 .bag and/or a CSV export (a folder of CSV files). "
                    "Missions for ArduSub ROVs (vehicle = bluerov2 / bluerov2_heavy) run the "
                    "ArduSub-like controller and mixer and write tlog, DataFlash .bin and <name>.truth.mcap. "
                    "The same mission "
                    "and seed always give byte-identical files. Prints the depth-tracking RMS error.",
        epilog="examples:\n  mares-analyze sample --list\n  mares-analyze sample healthy_dive -o /tmp/x\n"
               "  mares-analyze sample my_mission.toml -o out/ --formats mcap --seed 7 --json\n"
               "  mares-analyze sample healthy_dive -o /tmp/x --formats mcap,bag,csv   # + ROS 1 bag, CSV folder\n"
               "  mares-analyze sample heavy_dead_m7 -o /tmp/rov   # BlueROV2 Heavy: .tlog .bin .truth.mcap\n"
               "  mares-analyze sample --all -o sample_logs/     # regenerate the shipped samples",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("mission", nargs="?", metavar="MISSION_OR_NAME",
                   help="mission TOML file or built-in mission name (see --list)")
    p.add_argument("-o", "--output", metavar="DIR", help="output folder (created if needed)")
    p.add_argument("--formats", default=None,
                   help=f"comma-separated formats to write, from {','.join(KNOWN_FORMATS)} "
                        f"(bin = ArduPilot DataFlash, bag = ROS 1 bag, csv = a folder NAME_csv/ of CSV files, "
                        f"truth = the ROV truth MCAP; default: "
                        f"{','.join(FORMATS)}, for ArduSub ROVs {','.join(ROV_FORMATS)})")
    p.add_argument("--seed", type=int, help="override the mission's random seed")
    p.add_argument("--list", action="store_true", help="list the built-in missions and exit")
    p.add_argument("--all", action="store_true",
                   help="regenerate every shipped sample (+ README.md) into DIR")
    p.add_argument("--summary", action="store_true", help="print the full summary (events, faults)")
    add_quiet(p)
    p.add_argument("--json", action="store_true", help="machine-readable summary on stdout")
    p.set_defaults(func=run)
    return p


def _formats(text: str) -> tuple[str, ...]:
    fm = tuple(f.strip() for f in text.split(",") if f.strip())
    bad = [f for f in fm if f not in KNOWN_FORMATS]
    if bad or not fm:
        raise ConfigError(f"--formats: unknown format(s) {bad or [text]}; known: {', '.join(KNOWN_FORMATS)}")
    return fm


def _rov_mission(name_or_path: str):
    """The ROV mission named or given, or None when it is a MARES mission."""
    from pathlib import Path

    from mares_logs.sim.ardusub.mission import builtin_rov_missions, is_rov_mission_file, load_rov_mission

    shipped = builtin_rov_missions()
    if name_or_path in shipped:
        return load_rov_mission(shipped[name_or_path])
    p = Path(name_or_path)
    if p.suffix == ".toml" and p.is_file() and is_rov_mission_file(p):
        return load_rov_mission(p)
    return None


def _print_human(s: dict, full: bool) -> None:
    from mares_logs.sim.samples import SETTLE_S

    print(f"{s['mission']}: {s['description']}")
    for v in s["files"].values():
        print(f"  wrote {v['path']} ({v['bytes']} bytes)")
    print(f"  depth RMS error (true depth - reference): {s['depth_rms_error_m']:.4f} m over the mission, "
          f"{s[f'depth_rms_error_after_{SETTLE_S:g}s_m']:.4f} m after {SETTLE_S:g} s; "
          f"max {s['max_abs_depth_error_m']:.3f} m; max |pitch| {s['max_abs_pitch_deg']:.1f} deg")
    if full:
        for f in s["faults"]:
            print(f"  fault: {f['kind']} {f['thruster']} at t = {f['onset_step_s']} s (gamma {f['gamma']})")
        for e in s["events"]:
            print(f"  event t = {e['t_s']:.2f} s [{e['kind']}] {e['text']}")


def run(args) -> int:
    from mares_logs.sim.ardusub.mission import builtin_rov_missions, load_rov_mission
    from mares_logs.sim.mission import builtin_missions, load_mission, resolve_mission
    from mares_logs.sim.samples import generate_sample, regenerate_samples

    if args.list:
        rows = []
        for name, path in builtin_missions().items():
            m = load_mission(path)
            rows.append({"name": name, "duration_s": m.duration_s, "description": m.description})
        for name, path in builtin_rov_missions().items():
            m = load_rov_mission(path)
            rows.append({"name": name, "duration_s": m.duration_s, "description": m.description})
        if args.json:
            print_json(rows, "sample.list")
        else:
            for r in rows:
                print(f"{r['name']:<26} {r['duration_s']:>6.0f} s  {r['description']}")
        return 0
    if not args.output:
        raise ConfigError("sample: give an output folder with -o DIR")
    formats = _formats(args.formats) if args.formats else None
    if args.all:
        if args.mission:
            raise ConfigError("sample: give either MISSION_OR_NAME or --all, not both")
        show = want_progress(args)
        outs = regenerate_samples(args.output, formats or FORMATS,
                                  progress=(lambda n: print(f"simulating {n} ...", file=sys.stderr))
                                  if show else None)
        summaries = [o.summary for o in outs]
        if args.json:
            print_json(summaries, "sample.all")
        else:
            for s in summaries:
                _print_human(s, args.summary)
        return 0
    if not args.mission:
        raise ConfigError("sample: give a mission file or built-in name (see --list), or --all")
    rov = _rov_mission(args.mission)
    mission = rov if rov is not None else resolve_mission(args.mission)
    bar = None
    if want_progress(args):
        from tqdm import tqdm

        bar = tqdm(total=mission.n_steps, unit="step", file=sys.stderr, desc=mission.name, leave=False)

    def progress(done, total):
        if bar is not None:
            bar.n = done
            bar.refresh()

    if rov is not None:
        from mares_logs.sim.ardusub.samples import generate_rov_sample

        out = generate_rov_sample(mission, args.output, formats or ROV_FORMATS, seed=args.seed,
                                  progress=progress)
    else:
        out = generate_sample(mission, args.output, formats or FORMATS, seed=args.seed, progress=progress)
    if bar is not None:
        bar.close()
    if args.json:
        print_json(out.summary, "sample")
    else:
        _print_human(out.summary, args.summary)
    return 0
