"""`aliquot zones build|table|check`: build the zones artifact (Section 4), print Table 1 beside the paper's, and
ask the guard the drivers call whether it would take given joint paths."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    """Add `zones` with its `build` and `table` subcommands."""
    p = sub.add_parser("zones", help="workspaces, work safety zones, placement and Table 1")
    zs = p.add_subparsers(dest="zones_command", required=True)
    b = zs.add_parser("build", help="build DIR/zones.npz, DIR/zones.json and DIR/figures/*.png")
    b.add_argument("--config", default=None, help="cell.yaml (default: the checkout's config/cell.yaml)")
    b.add_argument("--out", default="build/zones", help="artifact directory (default build/zones)")
    b.add_argument("--delta-m", type=float, default=None, help="voxel size δ [m] (default: zones.delta_m)")
    b.add_argument("--if-stale", action="store_true",
                   help="do nothing when DIR already holds an artifact of this config hash (and δ)")
    b.add_argument("--no-figures", action="store_true", help="skip the figures")
    b.add_argument("--quiet", action="store_true", help="no progress bars")
    b.set_defaults(func=_build)
    t = zs.add_parser("table", help="print Table 1 (ours beside the paper's) from an artifact")
    t.add_argument("dir", nargs="?", default="build/zones")
    t.add_argument("--json", action="store_true", help="print the figures as JSON instead")
    t.set_defaults(func=_table)
    c = zs.add_parser("check", help="would the driver take these motions? ZoneGuard on JSON-lines paths")
    c.add_argument("--zones", default="build/zones", help="artifact directory (default build/zones)")
    c.add_argument("--config", default=None, help="cell.yaml (default: the checkout's config/cell.yaml)")
    c.add_argument("--robot", required=True, choices=("delta", "aubo"))
    c.add_argument("--scenario", required=True, choices=("home", "dosing", "interaction"))
    c.add_argument("--carrying", default="none", choices=("none", "tube", "rack"),
                   help="what the AUBO holds (default none: the gripper alone)")
    c.add_argument("--paths", required=True, help="JSON lines, one path a line: a list of joint vectors [rad]; "
                                                  "- = stdin")
    c.add_argument("--json", action="store_true", help="one JSON object a line (the default output too)")
    c.set_defaults(func=_check)


def _build(args: argparse.Namespace) -> int:
    from aliquot_planner.config import load_cell_config
    from aliquot_planner.zones import artifact
    from aliquot_planner.zones.build import build, zone_params

    cell = load_cell_config(args.config)
    delta_m = zone_params(cell, args.delta_m)["delta_m"]
    out = Path(args.out)
    if args.if_stale and artifact.is_current(out, cell.sha256, delta_m):
        print(f"zones artifact {out} is current (config {cell.sha256[:12]}, δ = {delta_m} m)")
        return 0
    grid, arrays, meta = build(cell, out, delta_m=delta_m, progress=not args.quiet)
    if not args.no_figures:
        from aliquot_planner.zones import figures

        paths = figures.draw_all(out, grid, arrays, meta)
        meta["figures"] = [str(p.relative_to(out)) for p in paths]
        (out / artifact.JSON).write_text(json.dumps(meta, indent=2) + "\n")
    print(format_table(meta))
    print(f"wrote {out / artifact.NPZ} and {out / artifact.JSON} in {meta['timings_s']['total_s']:.1f} s")
    return 0


def format_table(meta: dict) -> str:
    """Table 1 with ours beside the paper's, the reductions, O and P_h, as text."""
    from aliquot_planner.zones.scenarios import (
        PAPER_HOME_M,
        PAPER_PLACEMENT_O_M,
        PAPER_REDUCTION_PCT,
        PAPER_TABLE1,
    )

    vol = meta["volumes_m3"]["aubo"]
    rows = [("none", "No restriction on orientation"), ("rack", "Rack, restriction (16)"),
            ("tube", "Tube, restriction (17)")]
    cols = [("alone", "original"), ("home", "table + delta home"), ("dosing", "table + delta dosing")]
    lines = [f"Table 1 - AUBO workspace volume [m^3], ours / paper (diff %), delta = {meta['delta_m'] * 1000:.0f} mm",
             f"{'':32}" + "".join(f"{c[1]:>28}" for c in cols)]
    for m, label in rows:
        cells = []
        for c, _ in cols:
            ours, paper = vol[m][c], PAPER_TABLE1[m][c]
            cells.append(f"{ours:8.3f} / {paper:<7.4g} ({100 * (ours / paper - 1):+5.1f}%)")
        lines.append(f"{label:32}" + "".join(f"{x:>28}" for x in cells))
    red = meta["reduction_pct"]
    lines.append("Reduction of the free workspace: "
                 + ", ".join(f"{s} {red[s]:.1f} % (paper {PAPER_REDUCTION_PCT[s]} %)" for s in ("home", "dosing")))
    O, H = meta["placement_O_m"], meta["home_m"]
    lines.append("AUBO base O [mm]: ours (" + ", ".join(f"{1000 * v:.0f}" for v in O) + "), paper ("
                 + ", ".join(f"{1000 * v:.0f}" for v in PAPER_PLACEMENT_O_M) + ")")
    lines.append("Delta home P_h [mm]: ours (" + ", ".join(f"{1000 * v:.0f}" for v in H) + "), paper ("
                 + ", ".join(f"{1000 * v:.0f}" for v in PAPER_HOME_M) + ")")
    d = meta["volumes_m3"]["delta"]
    lines.append(f"Delta volumes [m^3]: workspace {d['workspace']:.3f}, zone {d['zone']:.3f}, dosing workspace "
                 f"{d['dosing_workspace']:.3f}, dosing zone {d['dosing_zone']:.3f}, home zone {d['home_zone']:.3f}")
    return "\n".join(lines)


def _table(args: argparse.Namespace) -> int:
    from aliquot_planner.zones import artifact

    try:
        meta = artifact.read_meta(args.dir)
    except artifact.ZoneArtifactError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps({k: meta[k] for k in ("volumes_m3", "reduction_pct", "placement_O_m", "home_m",
                                                 "paper", "delta_m", "config_sha256")}, indent=2))
    else:
        print(format_table(meta))
    return 0


def check_lines(guard, lines, robot: str, scenario: str, carrying: str) -> list[dict]:
    """One result per non-empty line: {line, ok, reason[, sample, path_param, link, cell, margin_m]}."""
    out = []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            path = json.loads(line)
        except ValueError as exc:
            out.append({"line": n, "ok": False, "reason": f"malformed JSON: {exc}"})
            continue
        r = guard.check_path(robot, path, scenario, carrying=None if carrying == "none" else carrying)
        row = {"line": n, "ok": bool(r.ok), "reason": r.reason}
        if not r.ok:
            row.update(sample=r.sample_index, path_param=r.path_param, link=r.link,
                       cell=list(r.cell) if r.cell is not None else None, margin_m=r.margin_m)
        out.append(row)
    return out


def _check(args: argparse.Namespace) -> int:
    from aliquot_planner.config import ConfigError, load_cell_config
    from aliquot_planner.zones.guard import ZoneArtifactError, ZoneGuard

    try:
        cell = load_cell_config(args.config)
        guard = ZoneGuard.load(args.zones, cell)
    except (ConfigError, ZoneArtifactError) as exc:
        print(json.dumps({"ok": False, "reason": f"cannot load the zones: {exc}"}))
        return 2
    try:
        lines = sys.stdin.readlines() if args.paths == "-" else Path(args.paths).read_text().splitlines()
    except OSError as exc:
        print(json.dumps({"ok": False, "reason": f"cannot read {args.paths}: {exc}"}))
        return 2
    rows = check_lines(guard, lines, args.robot, args.scenario, args.carrying)
    for row in rows:
        print(json.dumps(row, allow_nan=False))
    return 0 if all(r["ok"] for r in rows) else 1
