"""Parameters of the recorder node (every cell topic into rosbag2 MCAP bags)."""
from aliquot_msgs_py import names
from aliquot_planner.paramschema import Param, Schema

SCHEMA = Schema("recorder", (
    Param("bag_path", "", "bag directory ('' = build/bags/<UTC YYYYmmdd-HHMMSS>); split pieces go beside it"),
    Param("namespace", names.NAMESPACE, "every topic under this namespace is recorded (discovered periodically)"),
    Param("extra_topics", [names.DIAGNOSTICS], "further topics recorded by their absolute names"),
    Param("discovery_period_s", 0.5, "how often the graph is scanned for new topics", "s", 0.05, 60.0),
    Param("flush_period_s", 0.5, "chunk and metadata flush period: a SIGKILL loses at most this", "s", 0.01, 1.0),
    Param("fsync", True, "fsync after each flush (survives a machine crash, not only a kill)"),
    Param("diagnostics_period_s", 1.0, "period of the recorder's own /diagnostics status", "s", 0.05, 60.0),
    Param("max_bag_size_bytes", 0, "start a new bag when the MCAP file reaches this size (0 = never; "
          "at least 64 KiB)", "B", 0, 2**62),
    Param("max_bag_duration_s", 0.0, "start a new bag after this much recording time (0 = never; at least 1 s)",
          "s", 0.0, 1e7),
), summary="Records every topic under the namespace and /diagnostics as received (CDR), with the offered QoS.")
