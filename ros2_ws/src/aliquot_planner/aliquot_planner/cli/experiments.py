"""`aliquot experiments`: Table 2 and Sections 6-7 as a discrete-event simulation of the cycle (no ROS)."""
from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from pathlib import Path


def register(sub) -> None:
    """Add the `experiments` subcommand."""
    p = sub.add_parser("experiments", help="the paper's experiments (Table 2) as a discrete-event simulation")
    p.add_argument("--config", default=None, help="cell.yaml (default: the checkout's config/cell.yaml)")
    p.add_argument("--params", default=None, help="sequencer params file (default config/sequencer.yaml)")
    p.add_argument("--zones", default="build/zones", help="zones artifact dir (AUBO base O); missing = default O")
    p.add_argument("--profile", default=None,
                   help="speed profile of cell.yaml timing: section6 (the paper's model) or lab (the real robots); "
                        "default: timing.profile")
    p.add_argument("--delays", type=float, nargs="+", default=[2.0, 4.0, 6.0, 9.0], help="delta delays t0 [s]")
    p.add_argument("--strategies", nargs="+", default=None, help="subset of the strategies (default all)")
    p.add_argument("--tubes", type=int, default=5, help="tubes (cycles) per strategy and delay")
    p.add_argument("--seed", type=int, default=0, help="seed of the simulated vision's tube distribution")
    p.add_argument("--tubes-file", default=None, help="YAML/CSV tube file instead of the seeded tubes")
    p.add_argument("--time-scale", type=float, default=1.0,
                   help="run the cycle this many times faster (results reported in cell time)")
    p.add_argument("--dosing-scenario", action="store_true",
                   help="run with the dosing scenario in force (use_dosing_scenario: true), which the overlapping "
                        "strategy needs to fetch the next tube while the delta doses")
    p.add_argument("--throughput", action="store_true",
                   help="also print tubes per hour of every strategy under both profiles (section6, lab) in one table")
    p.add_argument("--segment-m", type=float, default=None,
                   help="what-if: the red line's usable length [m] instead of the layout's (and its reach)")
    p.add_argument("--spent-rack", type=float, nargs=2, default=None, metavar=("X", "Y"),
                   help="what-if: the spent rack's x y [m] in `cell` instead of the layout's (its height kept)")
    p.add_argument("--fit", action="store_true",
                   help="fit the tube speed v1 on Table 2's baseline row (photo, 2 s and 4 s) and print the "
                        "prediction error of the other six cells")
    p.add_argument("--json", nargs="?", const="-", default=None,
                   help="the table as JSON: to stdout (no value, no text table) or to this file")
    p.set_defaults(func=run)


def _finite(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return obj


def _what_if(setup, args):
    """The setup with the what-if layout changes of the command line (none: unchanged)."""
    import numpy as np

    if args.segment_m is not None:
        if not (math.isfinite(args.segment_m) and args.segment_m > 0):
            raise SystemExit(f"--segment-m must be > 0, got {args.segment_m}")
        setup = dataclasses.replace(setup, segment_m=float(args.segment_m))
    if args.spent_rack is not None:
        x, y = (float(v) for v in args.spent_rack)
        if not (math.isfinite(x) and math.isfinite(y)):
            raise SystemExit("--spent-rack must be finite")
        lay = setup.layout
        setup = dataclasses.replace(setup, layout=dataclasses.replace(
            lay, spent_rack=np.array([x, y, float(lay.spent_rack[2])])))
    return setup


def run(args) -> int:
    """Simulate every strategy at every delay and print ours beside the paper's."""
    from aliquot_planner.cell import cycle as cy
    from aliquot_planner.cell import experiments as ex

    t_start = time.perf_counter()
    zones = args.zones if args.zones and Path(args.zones).is_dir() else None
    try:
        setup = ex.load_setup(args.config, args.params, zones, args.time_scale, profile=args.profile)
    except ValueError as exc:
        raise SystemExit(f"aliquot experiments: {exc}") from None
    if args.dosing_scenario:
        setup = dataclasses.replace(setup, params=dataclasses.replace(setup.params, use_dosing_scenario=True))
    setup = _what_if(setup, args)
    tubes = ex.tube_list(args.tubes, args.seed, args.tubes_file)
    strategies = tuple(args.strategies) if args.strategies else tuple(cy.STRATEGIES)
    for s in strategies:
        if s not in cy.STRATEGIES:
            raise SystemExit(f"unknown strategy {s!r}; choose from {list(cy.STRATEGIES)}")
    fit = None
    if args.fit:
        try:
            v1, fitted = ex.fit_baseline(setup, tubes)
            fit = {"tube_speed_mps": v1, "prediction_error_s": ex.prediction_errors(fitted)}
            # the table below is then the fitted one
            setup = dataclasses.replace(setup, timing=dataclasses.replace(setup.timing, tube_speed=v1))
        except ValueError as exc:      # e.g. section6: the intake alone outlasts Table 2's baseline
            fit = {"error": str(exc)}
    table = ex.run_table(setup, tubes, tuple(args.delays), strategies)
    tp = None
    if args.throughput:
        setups = {}
        for prof in ("section6", "lab"):
            st = ex.load_setup(args.config, args.params, zones, args.time_scale, profile=prof)
            setups[prof] = _what_if(dataclasses.replace(st, params=dataclasses.replace(
                st.params, use_dosing_scenario=setup.params.use_dosing_scenario)), args)
        tp = ex.throughput(setups, tubes, tuple(args.delays), strategies)
    out = {"profile": setup.profile, "throughput_by_profile": tp,
           "use_dosing_scenario": setup.params.use_dosing_scenario, "cycle": "photograph -> the AUBO's release of the tube in the spent rack",
           "throughput": "3600 / mean photo-to-photo period", "tubes": len(tubes),
           "strategies": ex.summary(table), "paper_inconsistencies": ex.paper_inconsistencies(), "fit": fit}
    if args.json == "-":
        json.dump(_finite(out), sys.stdout, indent=1)
        print()
        return 0
    print(f"Profile {setup.profile}. Cycle [s] = photograph -> the AUBO's release of the tube in the spent rack "
          f"(Table 2's measure), mean of {len(tubes)} tubes (seed {args.seed if not args.tubes_file else args.tubes_file}); "
          f"saving = against the photographing point at the same delay; tubes/h = 3600 / mean photo-to-photo "
          f"period. AUBO base O = {[round(x, 3) for x in setup.params.aubo_base_m]} m; red line "
          f"{setup.segment_m:.3f} m" + (f"; time scale x{args.time_scale:g}" if args.time_scale != 1 else "")
          + ("; WHAT-IF layout (--segment-m / --spent-rack)" if args.segment_m or args.spent_rack else ""))
    print(ex.format_table(table))
    print("Meeting points (y [m] of the first tube): " + "; ".join(
        f"{s}@{d:g}s {row[d]['modes'][0]} y={row[d]['plan_y_m'][0]:.3f}" for s, row in table.items() for d in row))
    print("The paper's own figures, recomputed:")
    for line in out["paper_inconsistencies"]:
        print(f"  - {line}")
    if fit is not None and "error" in fit:
        print(f"Fit on the baseline row: not possible with this profile: {fit['error']}")
    elif fit is not None:
        errs = fit["prediction_error_s"]
        print(f"Fit on the baseline row: tube speed v1 = {fit['tube_speed_mps']:.4f} m/s; prediction error of the "
              "other cells (ours - paper) [s]: " + ", ".join(f"{k} {v:+.2f}" for k, v in errs.items())
              + (f"; mean |error| {sum(abs(v) for v in errs.values()) / len(errs):.2f} s" if errs else ""))
    if tp is not None:
        print(f"Throughput (use_dosing_scenario: {str(setup.params.use_dosing_scenario).lower()}):")
        print(ex.format_throughput(tp))
    print(f"({time.perf_counter() - t_start:.2f} s)")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(_finite(out), indent=1))
    return 0
