"""zones_publisher: serves the zones artifact as visualization_msgs/MarkerArray for RViz (CUBE_LIST, latched).

Interfaces (names relative to the node's namespace, /aliquot in the cell):
  ~ zones/markers [visualization_msgs/MarkerArray]: out, reliable + transient local; one CUBE_LIST marker per
    zone (ns = zones.npz array name, id = its index), cube size δ, points = cell centres [m] in frame `cell`
  ~ /diagnostics [diagnostic_msgs/DiagnosticArray]: out, the artifact, its config hash and the cell counts
A thin shell: the cell centres come from aliquot_planner.zones (pure numpy); this module only wraps them.
"""
from __future__ import annotations

import sys

import numpy as np
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point
from rclpy.node import Node
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from aliquot_msgs_py import diagnostics, names, qos
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.nodes.params.zones_publisher import SCHEMA
from aliquot_planner.nodes.runtime import spin_until_signal
from aliquot_planner.zones import artifact, serial
from aliquot_planner.zones.scenarios import AUBO_CONTEXTS


def zone_mask(arrays: dict[str, np.ndarray], name: str) -> np.ndarray:
    """A boolean zone by name: a zones.npz array, or aubo_{W|B}_{mode}_{context} from the bit grids."""
    if name in arrays and arrays[name].dtype == bool:
        return arrays[name]
    parts = name.split("_")
    if len(parts) == 4 and parts[0] == "aubo" and parts[1] in ("W", "B"):
        b = serial.bit(parts[2], AUBO_CONTEXTS.index(parts[3]), len(AUBO_CONTEXTS))
        return ((arrays[f"aubo_{parts[1]}_bits"] >> b) & 1).astype(bool)
    raise KeyError(f"no zone {name!r} in the artifact")


def build_markers(grid, arrays, zones: list[str], colors: list[float], frame_id: str, stamp) -> MarkerArray:
    """One CUBE_LIST Marker per zone (cells as cubes of side δ, centres in `frame_id`)."""
    out = MarkerArray()
    for i, name in enumerate(zones):
        m = Marker()
        m.header.frame_id = frame_id
        m.header.stamp = stamp
        m.ns = name
        m.id = i
        m.type = Marker.CUBE_LIST
        m.action = Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = float(grid.delta)
        rgba = colors[4 * i:4 * i + 4] if len(colors) >= 4 * (i + 1) else [0.5, 0.5, 0.5, 0.5]
        m.color = ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))
        m.lifetime = Duration(sec=0, nanosec=0)
        m.frame_locked = False
        m.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in grid.centres(zone_mask(arrays, name))]
        out.markers.append(m)
    return out


class ZonesPublisher(Node):
    """Loads the artifact once and publishes its zones latched."""

    def __init__(self, **kwargs):
        super().__init__("zones_publisher", **kwargs)
        SCHEMA.declare(self)
        gp = self.get_parameter
        art_dir = gp("artifact_dir").value or str(repo_root() / "build" / "zones")
        cell = load_cell_config(gp("cell_config").value or None)
        a = artifact.load(art_dir, expect_sha256=cell.sha256)   # refuses a stale artifact
        zones = list(gp("zones").value)
        colors = [float(c) for c in gp("colors").value]
        self._msg = build_markers(a.grid, a.arrays, zones, colors, gp("frame_id").value,
                                  self.get_clock().now().to_msg())
        self._pub = self.create_publisher(MarkerArray, names.ZONES_MARKERS, qos.LATCHED_QOS)
        self._diag = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS, qos.DIAGNOSTICS_QOS)
        counts = {m.ns: len(m.points) for m in self._msg.markers}
        self._status = diagnostics.node_status(
            self, diagnostics.OK, f"{len(zones)} zones from {art_dir}",
            {"artifact": art_dir, "config_sha256": a.meta["config_sha256"], "delta_m": a.grid.delta, **counts})
        self._publish()
        period = float(gp("republish_period_s").value)
        if period > 0:
            self.create_timer(period, self._publish)
        self.get_logger().info(f"published {len(zones)} zones ({sum(counts.values())} cells) on "
                               f"{names.ZONES_MARKERS}")

    def _publish(self) -> None:
        self._pub.publish(self._msg)
        self._diag.publish(diagnostics.array(self.get_clock().now().to_msg(), self._status))


def main(argv: list[str] | None = None) -> int:
    """Run until SIGINT/SIGTERM; exit 1 when the artifact is missing or stale."""
    return spin_until_signal(ZonesPublisher, argv, startup_errors=(artifact.ZoneArtifactError, KeyError))


if __name__ == "__main__":
    sys.exit(main())
