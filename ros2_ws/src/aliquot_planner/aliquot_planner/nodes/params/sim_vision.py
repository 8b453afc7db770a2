"""Parameters of the sim_vision node (the simulated camera at the photography point)."""
from aliquot_planner.paramschema import Param, Schema
from aliquot_planner.vision.tubes import SeededModel

_M = SeededModel()

SCHEMA = Schema("sim_vision", (
    Param("source", "seeded", "where tubes come from: seeded (numpy Generator with seed) or file (tubes_file)",
          choices=("seeded", "file")),
    Param("seed", 0, "seed of the tube model (source seeded)", "", 0, 2**31 - 1),
    Param("tubes_file", "", "YAML or CSV of tubes (source file)"),
    Param("repeat", True, "source file: start again after the last tube (ids get '#<round>')"),
    Param("tube_id_prefix", "T", "prefix of the tube ids"),
    Param("cell_config", "", "cell.yaml path ('' = the checkout's), for layout.photo_point_m"),
    Param("photo_point_m", [0.0], "[x, y, z] in `cell`; a single value = layout.photo_point_m of cell.yaml", "m",
          -10.0, 10.0, length=(1, 3)),
    Param("tolerance_m", 0.01, "the tube is at the point within this distance", "m", 1e-4, 1.0),
    Param("rearm_m", 0.03, "a new arrival needs the tube to have left this radius first", "m", 1e-4, 2.0),
    Param("settle_s", 0.0, "IDLE at the point this long before the photograph", "s", 0.0, 60.0),
    Param("tool_point", "tube_mouth", "tube_mouth: the mouth from the status pose_m and the gripper geometry; "
          "pose: pose_m as it is", choices=("tube_mouth", "pose")),
    Param("recheck_period_s", 0.1, "re-feed the last status so settle_s elapses without new messages", "s",
          0.01, 10.0),
    Param("surface_min_m", float(_M.surface_min_m), "liquid surface above the tube bottom, uniform from", "m",
          0.0, 0.25),
    Param("surface_max_m", float(_M.surface_max_m), "... to", "m", 0.0, 0.25),
    Param("top_fraction_min_m", float(_M.top_fraction_min_m), "thickness of the top fraction, uniform from", "m",
          0.0, 0.25),
    Param("top_fraction_max_m", float(_M.top_fraction_max_m), "... to", "m", 0.0, 0.25),
    Param("bore_radius_m", float(_M.bore_radius_m), "the tube's inner radius (aliquot volumes to heights)", "m",
          1e-4, 0.05),
    Param("boundary_margin_m", float(_M.boundary_margin_m), "liquid left above the fraction boundary", "m", 0.0, 0.05),
    Param("aliquot_volumes_m3", [float(v) for v in _M.aliquot_volumes_m3], "aliquot volumes, one chosen per tube",
          "m³", 1e-9, 1e-5),
    Param("max_aliquots", int(_M.max_aliquots), "most aliquots per tube", "", 0, 96),
), summary="Publishes events/tube_photographed when the AUBO holds a tube still at the photography point.")
