"""Scenarios of Section 4.4 and which zone each robot's guard uses in each (names of zones.npz arrays).

delta, keep-IN (every link cell must be inside):  home → delta_home_B (cells of P_h's links, with the
servo tolerance), dosing → the zone of the x ≥ 0 workspace clear of the AUBO's pedestal (base and shoulder
swept over θ1), interaction → the zone of the whole workspace;
for the guard both are built from the positions whose links clear the table, with every link inflated by
the lattice margin (zones.json guard_link_margin_m) so that positions between lattice points are covered,
and the table's cells are removed.
AUBO, keep-OUT (no link cell may be inside):      home → delta home zone ∪ table, dosing → the guard's delta
dosing zone ∪ table, interaction → table only (safety there comes from sequencing, docs/protocols.md).
Table 1 and the figures use the paper's zones (delta_home_B, delta_dosing_B, delta_B) without the margin.
"""
from __future__ import annotations

SCENARIOS = ("home", "dosing", "interaction")
ROBOTS = ("delta", "aubo")
CARRYING = (None, "rack", "tube")

#: (robot, scenario) -> (zones.npz array, "in" | "out")
GUARD_ZONES = {
    ("delta", "home"): ("guard_delta_home", "in"),
    ("delta", "dosing"): ("guard_delta_dosing", "in"),
    ("delta", "interaction"): ("guard_delta_interaction", "in"),
    ("aubo", "home"): ("guard_aubo_home", "out"),
    ("aubo", "dosing"): ("guard_aubo_dosing", "out"),
    ("aubo", "interaction"): ("guard_aubo_interaction", "out"),
}

#: The AUBO enumeration's contexts (Table 1 columns plus the interaction one): name -> obstacle bits.
AUBO_CONTEXTS = ("alone", "home", "dosing", "interaction")

#: Table 1 of the paper [m³]: rows none/rack/tube, columns alone/home/dosing; and the reductions [%].
PAPER_TABLE1 = {
    "none": {"alone": 4.056, "home": 2.528, "dosing": 1.186},
    "rack": {"alone": 3.3195, "home": 1.825, "dosing": 0.77},
    "tube": {"alone": 3.928, "home": 2.446, "dosing": 1.162},
}
PAPER_REDUCTION_PCT = {"home": 37.6, "dosing": 70.7}
PAPER_PLACEMENT_O_M = (-0.250, 0.0, -1.130)
PAPER_HOME_M = (0.0, 0.0, -0.570)
