"""Parameters of the zones_publisher node (the zones artifact as RViz markers)."""
from aliquot_msgs_py import names
from aliquot_planner.paramschema import Param, Schema

SCHEMA = Schema("zones_publisher", (
    Param("artifact_dir", "", "zones artifact directory ('' = <checkout>/build/zones)"),
    Param("cell_config", "", "cell.yaml path ('' = the checkout's); the artifact must match its hash"),
    Param("frame_id", names.FRAME_CELL, "header.frame_id of every marker"),
    Param("zones", ["delta_home_B", "delta_dosing_B", "delta_B", "table"],
          "zones.npz arrays to publish, one CUBE_LIST marker each"),
    Param("colors", [0.6, 0.2, 0.7, 0.5], "RGBA per zone, 4 values each in [0, 1] (cycled when shorter)", "",
          0.0, 1.0),
    Param("republish_period_s", 0.0, "> 0: publish again this often (transient local makes it unnecessary)", "s",
          0.0, 3600.0),
), summary="Publishes the zones artifact latched as visualization_msgs/MarkerArray in frame `cell`.")
