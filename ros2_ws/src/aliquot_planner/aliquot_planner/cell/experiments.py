"""The paper's experiments (Table 2; Sections 6 and 7) as discrete-event simulations of the cycle.

For each strategy and delta delay t0, the same tubes run through cell.des; the cycle time is the mean over
the tubes of photograph → delta at the small-tube zone. Pure numpy, no ROS.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

from aliquot_planner.cell import cycle as cy
from aliquot_planner.cell import des
from aliquot_planner.cell.params import CycleParams, Layout, aubo_base_from_zones, load_node_params
from aliquot_planner.config import CellConfig, load_cell_config
from aliquot_planner.interaction.line import reachable_length
from aliquot_planner.interaction.timing import Timing
from aliquot_planner.vision.tubes import load_tubes, seeded_tubes

#: Table 2 of the paper (real robots, stopwatch, 10 runs each): strategy → {delay [s]: cycle [s]}, and the
#: "average time for a series of experiments" column.
PAPER_TABLE2 = {
    "photo": ({2.0: 9.1, 4.0: 11.1}, 9.3),
    "stop": ({2.0: 7.5, 4.0: 7.1}, 7.6),
    "photo_motion": ({2.0: 7.8, 4.0: 9.8}, 7.7),
    "motion": ({2.0: 6.2, 4.0: 6.7}, 6.3),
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

    def model(self, strategy: str, delay_s: float, cycles: int) -> cy.CycleModel:
        """The cycle model of one run; delay_s is in cell time (divided by the time scale here)."""
        return cy.CycleModel(self.params, self.timing, self.layout, strategy, delay_s / self.time_scale, cycles,
                             segment_m=self.segment_m)


def load_setup(cell_path: str | Path | None = None, sequencer_yaml: str | Path | None = None,
               zones_dir: str | Path | None = "build/zones", time_scale: float = 1.0,
               cell: CellConfig | None = None) -> Setup:
    """Read cell.yaml (layout, timing) and config/sequencer.yaml, the AUBO base from the zones artifact."""
    cell = cell or load_cell_config(cell_path)
    params = CycleParams.from_mapping(load_node_params(sequencer_yaml))
    if zones_dir is not None:
        base = aubo_base_from_zones(zones_dir, params.aubo_base_m)
        params = CycleParams.from_mapping({**params.to_dict(), "aubo_base_m": list(base)})
    params = params.with_payload(cell.aubo.payload)   # the gripper and tube: cell.yaml aubo.payload
    timing = Timing.from_config(cell)
    layout = Layout.from_cell(cell)
    from aliquot_planner.interaction.line import line_from_config

    seg = min(reachable_length(line_from_config(cell), cell), layout.segment_length)
    if time_scale != 1.0:
        params = params.scaled(time_scale)
        timing = cy.scaled_timing(timing, time_scale)
    return Setup(params, timing, layout, seg, time_scale)


def scaled_cell_raw(raw: dict, k: float) -> dict:
    """cell.yaml's mapping with its `timing:` section k times faster (what the coordinator reads), the rest kept;
    the zones hash does not cover `timing:`, so the artifact still matches."""
    out = {key: (dict(v) if isinstance(v, dict) else v) for key, v in raw.items()}
    tm = dict(out.get("timing") or {})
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
            out[s][float(d)] = {"cycle_s": des.mean(cyc), "cycles_s": cyc,
                                "plan_y_m": [float(p.point[1]) for _, p in sorted(r.plans.items())],
                                "modes": [p.mode for _, p in sorted(r.plans.items())], "sim": r}
    return out


def format_table(table: dict[str, dict[float, dict]]) -> str:
    """Ours beside the paper's (Table 2 at 2 and 4 s; Section 6's model at 6 and 9 s where it has one)."""
    delays = sorted({d for row in table.values() for d in row})
    head = ["strategy"] + [f"t0={d:g}s ours" for d in delays] + ["T2 2s", "T2 4s", "T2 avg", "Sec.6"]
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
        rows.append([cy.STRATEGY_TITLES[s] if len(cy.STRATEGY_TITLES[s]) < 70 else s] + cells
                    + [f"{paper.get(2.0, float('nan')):g}", f"{paper.get(4.0, float('nan')):g}", f"{avg:g}", sec6])
    widths = [max(len(r[i]) for r in rows + [head]) for i in range(len(head))]
    lines = [" | ".join(h.ljust(w) for h, w in zip(head, widths, strict=True))]
    lines.append("-+-".join("-" * w for w in widths))
    lines += [" | ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(lines)
