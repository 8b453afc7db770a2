"""The paper's experiments (Table 2; Sections 6 and 7) as discrete-event simulations of the cycle.

For each strategy and delta delay t0, the same tubes run through cell.des; the cycle time is the mean over
the tubes of photograph → the AUBO's release of the tube in the spent rack (Table 2's measure), the throughput
3600 / the mean photo-to-photo period. Pure numpy, no ROS.
"""
from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from pathlib import Path

from aliquot_planner.cell import cycle as cy
from aliquot_planner.cell import des
from aliquot_planner.cell.params import CycleParams, Layout, aubo_base_from_zones, load_node_params
from aliquot_planner.config import CellConfig, load_cell_config
from aliquot_planner.interaction.line import reachable_length
from aliquot_planner.interaction.timing import Timing, active_timing
from aliquot_planner.vision.tubes import load_tubes, seeded_tubes

#: Table 2 of the paper (real robots, stopwatch, 10 runs each): strategy → {delay [s]: cycle [s]}, and the
#: "average time for a series of experiments" column.
PAPER_TABLE2 = {
    "photo": ({2.0: 9.1, 4.0: 11.1}, 9.3),
    "stop": ({2.0: 7.5, 4.0: 7.1}, 7.6),
    "photo_motion": ({2.0: 7.8, 4.0: 9.8}, 7.7),
    "motion": ({2.0: 6.2, 4.0: 6.7}, 6.3),
}
#: What the paper's text says of its own figures (Section 7): experiment → (its cycle [s], the delay, the
#: reduction it states [%]); the baseline is Experiment 1, 11.1 s at 4 s.
PAPER_TEXT = {
    "Experiment 2 (calculated point)": (7.9, 4.0, 28.1),
    "Experiment 3 (photo point, in motion)": (9.8, 4.0, 11.5),
    "Experiment 4 (calculated point, in motion)": (6.7, 4.0, 39.5),
    "Experiment 5 (calculated point, in motion)": (6.2, 2.0, 43.5),
}
#: Section 6 (MATLAB model of the delta): strategy → {delay [s]: trajectory duration [s]}.
PAPER_SECTION6 = {
    "photo": {0.0: 21.94, 6.0: 27.94, 9.0: 30.94},
    "stop": {9.0: 30.46},
    "photo_motion": {0.0: 20.04, 6.0: 26.04},
    "motion": {9.0: 28.94, 6.0: 25.66},
}


@dataclass(frozen=True)
class Setup:
    """What an experiment run needs: params, timing, layout, red-line length, time scale."""

    params: CycleParams
    timing: Timing
    layout: Layout
    segment_m: float
    time_scale: float = 1.0
    profile: str = "section6"

    def model(self, strategy: str, delay_s: float, cycles: int) -> cy.CycleModel:
        """The cycle model of one run; delay_s is in cell time (divided by the time scale here)."""
        return cy.CycleModel(self.params, self.timing, self.layout, strategy, delay_s / self.time_scale, cycles,
                             segment_m=self.segment_m)


def load_setup(cell_path: str | Path | None = None, sequencer_yaml: str | Path | None = None,
               zones_dir: str | Path | None = "build/zones", time_scale: float = 1.0,
               cell: CellConfig | None = None, profile: str | None = None, link_speed_cap: bool = False) -> Setup:
    """Read cell.yaml (layout, timing) and config/sequencer.yaml, the AUBO base from the zones artifact;
    profile = a speed profile of `timing:` (None: cell.yaml's timing.profile), its cycle keys over the file's.
    link_speed_cap: plan the delta's tip speeds so its links keep the drivers' interaction link-speed cap
    (cell/speedcap.py) when the whole cycle runs in `interaction` (use_dosing_scenario false), as the cell
    must; the paper's timing model (Table 2, `aliquot experiments`) does not cap them."""
    cell = cell or load_cell_config(cell_path)
    name = profile_name(cell, profile)
    seq = {**load_node_params(sequencer_yaml), **cycle_overrides(cell, name)}
    params = CycleParams.from_mapping(seq)
    if zones_dir is not None:
        base = aubo_base_from_zones(zones_dir, params.aubo_base_m)
        params = CycleParams.from_mapping({**params.to_dict(), "aubo_base_m": list(base)})
    params = params.with_payload(cell.aubo.payload)   # the gripper and tube: cell.yaml aubo.payload
    timing = Timing.from_config(cell, name)
    layout = Layout.from_cell(cell)
    from aliquot_planner.interaction.line import line_from_config

    seg = min(reachable_length(line_from_config(cell), cell), layout.segment_length)
    if time_scale != 1.0:
        params = params.scaled(time_scale)
        timing = cy.scaled_timing(timing, time_scale)
    if link_speed_cap and not params.use_dosing_scenario:
        from aliquot_planner.cell.speedcap import capped_timing

        timing = capped_timing(timing, cell, layout)
    return Setup(params, timing, layout, seg, time_scale, name)


def profile_name(cell: CellConfig, profile: str | None) -> str:
    """The speed profile to run: profile, else cell.yaml's timing.profile, else section6."""
    return profile or cell.section("timing").get("profile") or "section6"


def cycle_overrides(cell: CellConfig, profile: str) -> dict:
    """The cycle parameters (CycleParams fields, e.g. the AUBO's free speed) a speed profile sets; a key that
    is neither a cycle parameter nor a `timing:` key is an error."""
    sec = cell.section("timing")
    if profile == "section6":
        return {}
    prof = (sec.get("profiles") or {}).get(profile)
    if not isinstance(prof, dict):
        raise ValueError(f"timing: no speed profile {profile!r}")
    fields = {f.name for f in dataclasses.fields(CycleParams)}
    known = set(sec) | fields
    bad = sorted(set(prof) - known)
    if bad:
        raise ValueError(f"timing.profiles.{profile}: unknown keys {bad}")
    return {k: v for k, v in prof.items() if k in fields}


def scaled_cell_raw(raw: dict, k: float, profile: str | None = None) -> dict:
    """cell.yaml's mapping with its `timing:` section flattened to the speed profile (None: its own) and k times
    faster (what the coordinator reads), the rest kept; the zones hash does not cover `timing:`, so the
    artifact still matches."""
    out = {key: (dict(v) if isinstance(v, dict) else v) for key, v in raw.items()}
    fields = {f.name for f in dataclasses.fields(CycleParams)}
    tm = {key: v for key, v in active_timing(dict(out.get("timing") or {}), profile).items() if key not in fields}
    for key, v in list(tm.items()):
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            continue
        if key.endswith("_mps2"):
            tm[key] = v * k * k
        elif key.endswith(("_mps", "_m3ps")):
            tm[key] = v * k
        elif key.endswith("_s"):
            tm[key] = v / k
    out["timing"] = tm
    return out


def tube_list(n: int, seed: int = 0, tubes_file: str | Path | None = None) -> list[cy.TubeInfo]:
    """n tubes from a file (cycled) or the seeded distribution of the simulated vision."""
    if tubes_file:
        src = list(itertools.islice(itertools.cycle(load_tubes(tubes_file)), n))
    else:
        src = list(itertools.islice(seeded_tubes(seed), n))
    return des.tubes_from_vision(src)


def run_table(setup: Setup, tubes: list[cy.TubeInfo], delays=(2.0, 4.0, 6.0, 9.0),
              strategies=tuple(cy.STRATEGIES)) -> dict[str, dict[float, dict]]:
    """strategy → delay → {'cycle_s': mean cycle [cell s], 'cycles_s': per tube, 'plan_y_m', 'sim': SimResult}."""
    out: dict[str, dict[float, dict]] = {}
    for s in strategies:
        out[s] = {}
        for d in delays:
            r = des.simulate(setup.model(s, d, len(tubes)), tubes)
            cyc = [c * setup.time_scale for c in r.cycle_times()]
            per = [c * setup.time_scale for c in r.periods()]
            out[s][float(d)] = {"cycle_s": des.mean(cyc), "cycles_s": cyc, "periods_s": per,
                                "tubes_per_hour": 3600.0 / des.mean(per) if per else float("nan"),
                                "plan_y_m": [float(p.point[1]) for _, p in sorted(r.plans.items())],
                                "modes": [p.mode for _, p in sorted(r.plans.items())], "sim": r}
    return out


def format_table(table: dict[str, dict[float, dict]]) -> str:
    """Ours beside the paper's (Table 2 at 2 and 4 s; Section 6's model at 6 and 9 s where it has one)."""
    delays = sorted({d for row in table.values() for d in row})
    head = (["strategy"] + [f"t0={d:g}s ours (saving)" for d in delays] + [f"t0={d:g}s tubes/h" for d in delays]
            + ["T2 2s (saving)", "T2 4s (saving)", "T2 avg", "Sec.6"])
    rows = []
    for s, row in table.items():
        paper, avg = PAPER_TABLE2.get(s, ({}, float("nan")))
        sec6 = ", ".join(f"{v:g}s@{k:g}" for k, v in sorted(PAPER_SECTION6.get(s, {}).items()))
        base = table.get("photo", {})
        cells = []
        for d in delays:
            c = row[d]["cycle_s"]
            txt = f"{c:.2f}"
            if s != "photo" and d in base:
                txt += f" ({100.0 * (base[d]['cycle_s'] - c) / base[d]['cycle_s']:+.1f}%)"
            cells.append(txt)
        cells += [f"{row[d]['tubes_per_hour']:.1f}" for d in delays]
        pcells = []
        for d in (2.0, 4.0):
            v, b = paper.get(d), PAPER_TABLE2["photo"][0][d]
            pcells.append("-" if v is None else f"{v:g}" + ("" if s == "photo" else f" ({saving_pct(b, v):+.1f}%)"))
        rows.append([s] + cells + pcells + [f"{avg:g}", sec6])
    widths = [max(len(r[i]) for r in rows + [head]) for i in range(len(head))]
    lines = [" | ".join(h.ljust(w) for h, w in zip(head, widths, strict=True))]
    lines.append("-+-".join("-" * w for w in widths))
    lines += [" | ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    lines += [f"  {s}: {cy.STRATEGY_TITLES[s]}" for s in table]
    return "\n".join(lines)


def saving_pct(base: float, other: float) -> float:
    """The reduction of other against base [%]."""
    return 100.0 * (base - other) / base


def paper_value(strategy: str, delay: float) -> float | None:
    """Table 2's cycle [s] for a strategy and delay (None where the paper has none)."""
    return PAPER_TABLE2.get(strategy, ({}, None))[0].get(float(delay))


def paper_inconsistencies() -> list[str]:
    """The paper's own figures that disagree with each other (Section 7 and Table 2), recomputed."""
    t2 = {s: v[0] for s, v in PAPER_TABLE2.items()}
    base4, base2 = t2["photo"][4.0], t2["photo"][2.0]
    out = []
    for name, (c, d, stated) in PAPER_TEXT.items():
        vs = saving_pct(base4, c)
        line = f"{name}: {c:g} s at {d:g} s, stated -{stated:g} % vs 11.1 s (recomputed -{vs:.1f} %)"
        if d != 4.0:
            line += (f"; that compares {d:g} s with the 4 s baseline: at the same delay it is "
                     f"-{saving_pct(base2 if d == 2.0 else base4, c):.1f} % vs {base2:g} s")
        out.append(line)
    out.append(f"Experiment 2 is {PAPER_TEXT['Experiment 2 (calculated point)'][0]:g} s in the text, "
               f"{t2['stop'][4.0]:g} s in Table 2 (4 s column)")
    for s, (row, avg) in PAPER_TABLE2.items():
        m = 0.5 * (row[2.0] + row[4.0])
        if abs(m - avg) > 0.25:
            out.append(f"Table 2 '{s}': the 'average' column is {avg:g} s, the mean of its 2 s and 4 s cells "
                       f"{m:.2f} s")
    return out


def summary(table: dict[str, dict[float, dict]]) -> dict[str, dict[str, dict]]:
    """strategy → delay → cycle_s, tubes_per_hour, paper_cycle_s, saving_pct and paper_saving_pct (against
    the photographing point at the same delay), error_pct of ours against the paper."""
    out: dict[str, dict[str, dict]] = {}
    base = table.get("photo", {})
    for s, row in table.items():
        out[s] = {}
        for d, cell in row.items():
            p = paper_value(s, d)
            pb = paper_value("photo", d)
            rec = {"cycle_s": cell["cycle_s"], "tubes_per_hour": cell["tubes_per_hour"], "paper_cycle_s": p,
                   "saving_pct": saving_pct(base[d]["cycle_s"], cell["cycle_s"]) if d in base else None,
                   "paper_saving_pct": saving_pct(pb, p) if p is not None and pb is not None else None,
                   "error_pct": 100.0 * (cell["cycle_s"] - p) / p if p is not None else None}
            out[s][f"{d:g}"] = rec
    return out


def fit_baseline(setup: Setup, tubes: list[cy.TubeInfo], lo: float = 0.02, hi: float | None = None,
                 delays=(2.0, 4.0)) -> tuple[float, dict]:
    """The tube speed v1 [m/s] at which the photographing point's row (Table 2's baseline, 2 s and 4 s) has
    the paper's mean cycle (bisection: the cycle falls as v1 grows), and the table at that v1."""
    target = sum(PAPER_TABLE2["photo"][0][d] for d in delays) / len(delays)
    hi = 0.99 * setup.timing.v_free if hi is None else hi      # the solver needs the delta faster than the tube

    def mean_cycle(v1: float) -> float:
        st = dataclasses.replace(setup, timing=dataclasses.replace(setup.timing, tube_speed=v1))
        t = run_table(st, tubes, delays, ("photo",))
        return sum(t["photo"][d]["cycle_s"] for d in delays) / len(delays)

    if not (mean_cycle(hi) <= target <= mean_cycle(lo)):
        raise ValueError(f"no tube speed in [{lo}, {hi}] m/s gives the baseline's {target:.2f} s")
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if mean_cycle(mid) > target:
            lo = mid
        else:
            hi = mid
    v1 = 0.5 * (lo + hi)
    st = dataclasses.replace(setup, timing=dataclasses.replace(setup.timing, tube_speed=v1))
    return v1, run_table(st, tubes, delays)


def prediction_errors(table: dict[str, dict[float, dict]]) -> dict[str, float]:
    """'strategy@delay' → ours minus the paper's [s], for Table 2's six cells off the baseline row."""
    return {f"{s}@{d:g}s": table[s][d]["cycle_s"] - paper_value(s, d)
            for s in table if s != "photo" for d in table[s] if paper_value(s, d) is not None}


def throughput(setups: dict[str, Setup], tubes: list[cy.TubeInfo], delays=(2.0, 4.0),
               strategies=tuple(cy.STRATEGIES)) -> dict[str, dict[str, dict[str, dict]]]:
    """profile → strategy → delay → tubes_per_hour, cycle_s and the bound: each robot's own busy time per tube
    [s] (mean) and 3600 / the larger (the most tubes per hour any overlap could reach); plus, per profile,
    the paper's best strategy and the gain of each strategy over it [%]."""
    out: dict[str, dict] = {}
    for prof, setup in setups.items():
        table = run_table(setup, tubes, delays, strategies)
        rows: dict[str, dict] = {}
        for s, row in table.items():
            rows[s] = {}
            for d, cell in row.items():
                sim = cell["sim"]
                busy = {r: des.mean(sim.busy_s(r)) * setup.time_scale for r in ("aubo", "delta")}
                rows[s][f"{d:g}"] = {"tubes_per_hour": cell["tubes_per_hour"], "cycle_s": cell["cycle_s"],
                                     "busy_s": busy, "bound_tubes_per_hour": 3600.0 / max(busy.values()),
                                     "bottleneck": max(busy, key=busy.get)}
        paper = [s for s in rows if s in cy.PAPER_STRATEGIES]
        best = {d: max(paper, key=lambda s, d=d: rows[s][d]["tubes_per_hour"]) for d in rows[paper[0]]}
        for s in rows:
            for d, rec in rows[s].items():
                ref = rows[best[d]][d]["tubes_per_hour"]
                rec["gain_vs_paper_best_pct"] = 100.0 * (rec["tubes_per_hour"] - ref) / ref
        out[prof] = {"strategies": rows, "paper_best": best}
    return out


def format_throughput(tp: dict) -> str:
    """One table: tubes per hour per strategy and delay under each profile, the gain over the paper's best
    strategy under the same profile, and the bound (busy time of the busier robot)."""
    lines = []
    for prof, data in tp.items():
        rows = data["strategies"]
        delays = list(next(iter(rows.values())))
        lines.append(f"profile {prof}: tubes/h (gain vs the paper's best at that delay) | bound tubes/h "
                     f"(bottleneck robot's own busy time per tube)")
        for s, row in rows.items():
            cells = [f"t0={d}s {row[d]['tubes_per_hour']:6.1f} ({row[d]['gain_vs_paper_best_pct']:+5.1f}%) | bound "
                     f"{row[d]['bound_tubes_per_hour']:6.1f} ({row[d]['bottleneck']} {row[d]['busy_s'][row[d]['bottleneck']]:.1f} s)"
                     for d in delays]
            lines.append(f"  {s:12s} " + "; ".join(cells))
        lines.append("  paper's best: " + ", ".join(f"t0={d}s {s}" for d, s in data["paper_best"].items()))
    return "\n".join(lines)
