"""Parameters of the robot_markers node (both robots' links and the payload as RViz/Foxglove markers)."""
from aliquot_msgs_py import names
from aliquot_planner.paramschema import Param, Schema

SCHEMA = Schema("robot_markers", (
    Param("cell_config", "", "cell.yaml path ('' = the checkout's config/cell.yaml)"),
    Param("zones_dir", "build/zones", "zones artifact: the AUBO base O from zones.json (placement)"),
    Param("aubo_base_m", [-0.25, 0.0, -1.13], "AUBO base O in `cell`, used only when zones.json is absent", "m",
          -10.0, 10.0, length=(3,)),
    Param("frame_id", names.FRAME_CELL, "header.frame_id of every marker"),
    Param("rate_hz", 10.0, "at most this often, while joint states come in", "Hz", 0.1, 100.0),
    Param("lifetime_s", 1.0, "markers vanish this long after the last one (robots not heard)", "s", 0.0, 60.0),
    Param("delta_rgba", [0.12, 0.53, 0.9, 0.9], "RGBA of the delta's links", "", 0.0, 1.0, length=(4,)),
    Param("aubo_rgba", [0.98, 0.55, 0.0, 0.9], "RGBA of the AUBO's links", "", 0.0, 1.0, length=(4,)),
    Param("payload_rgba", [0.26, 0.63, 0.28, 0.9], "RGBA of what the AUBO carries", "", 0.0, 1.0, length=(4,)),
), summary="Publishes both robots' links and the AUBO's payload as visualization_msgs/MarkerArray in frame `cell`.")
