"""Simulated vision node: publishes events/tube_photographed when the AUBO holds a tube at the photo point.

Thin shell over aliquot_planner.vision: the trigger watches aubo/status (IDLE, the held tube's mouth,
from pose_m and the joints, within tolerance_m of layout.photo_point_m, once per arrival); the tube's
levels and aliquots come from a seeded numpy Generator or a YAML/CSV file, so a run repeats exactly.
"""
from __future__ import annotations

import sys

from rclpy.node import Node
from std_msgs.msg import String

from aliquot_msgs_py import names, payloads
from aliquot_msgs_py.qos import EVENTS_QOS, qos_for
from aliquot_planner.nodes.params.sim_vision import SCHEMA
from aliquot_planner.nodes.runtime import spin_until_signal
from aliquot_planner.vision.toolpoint import tube_mouth
from aliquot_planner.vision.trigger import PhotoTrigger
from aliquot_planner.vision.tubes import SeededModel, file_tubes, load_tubes, seeded_tubes


class SimVision(Node):
    """Turns AUBO arrivals at the photography point into TubePhotographed events."""

    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", names.NAMESPACE)
        super().__init__("sim_vision", **kwargs)
        SCHEMA.declare(self)
        v = lambda k: self.get_parameter(k).value  # noqa: E731
        from aliquot_planner.config import load_cell_config
        cell = load_cell_config(v("cell_config") or None)
        point = list(v("photo_point_m"))
        if len(point) != 3:
            point = [float(x) for x in cell.raw["layout"]["photo_point_m"]]
        self.trigger = PhotoTrigger(tuple(point), float(v("tolerance_m")), float(v("rearm_m")), float(v("settle_s")))
        if v("tool_point") not in ("tube_mouth", "pose"):
            raise ValueError(f"tool_point must be 'tube_mouth' or 'pose', got {v('tool_point')!r}")
        self.tool_point = v("tool_point")
        # the gripper's geometry: cell.yaml aubo.payload, as the sequencer and the zones use it
        self.grip = (cell.aubo.payload.gripper_length_m, cell.aubo.payload.grip_below_mouth_m)
        self.geometry = cell.aubo if self.tool_point == "tube_mouth" else None
        if v("source") == "file":
            if not v("tubes_file"):
                raise ValueError("source=file needs the parameter tubes_file")
            self.tubes = file_tubes(load_tubes(v("tubes_file")), bool(v("repeat")))
        elif v("source") == "seeded":
            model = SeededModel(
                surface_min_m=v("surface_min_m"), surface_max_m=v("surface_max_m"),
                top_fraction_min_m=v("top_fraction_min_m"), top_fraction_max_m=v("top_fraction_max_m"),
                bore_radius_m=v("bore_radius_m"), boundary_margin_m=v("boundary_margin_m"),
                aliquot_volumes_m3=tuple(v("aliquot_volumes_m3")), max_aliquots=int(v("max_aliquots")))
            self.tubes = seeded_tubes(int(v("seed")), model, v("tube_id_prefix"))
        else:
            raise ValueError(f"source must be 'seeded' or 'file', got {v('source')!r}")
        self.published = 0
        self._last: tuple[str, list[float] | None] | None = None
        self.pub = self.create_publisher(String, names.TUBE_PHOTOGRAPHED, EVENTS_QOS)
        self.rejected = self.create_publisher(String, names.REJECTED, qos_for(names.REJECTED))
        self.create_subscription(String, names.AUBO_STATUS, self._on_status, qos_for(names.AUBO_STATUS))
        self.create_timer(float(v("recheck_period_s")), self._recheck)
        self.get_logger().info(f"photo point {point} (tol {self.trigger.tolerance_m} m), source {v('source')}")

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_status(self, msg: String) -> None:
        try:
            st = payloads.RobotStatus.from_json(msg.data)
        except payloads.PayloadError as exc:
            self.get_logger().error(f"aubo/status refused: {exc}")
            rej = payloads.Rejection.about(self._now_s(), self.get_fully_qualified_name(),
                                           names.absolute(names.AUBO_STATUS), str(exc), msg.data)
            self.rejected.publish(rej.to_msg())
            return
        if self.tool_point == "pose":
            point = st.pose_m
        else:
            point = tube_mouth(st.pose_m, st.joint_positions_rad or None, *self.grip, self.geometry)
        self._last = (st.state, point)
        self._feed()

    def _recheck(self) -> None:
        if self._last is not None and self.trigger.settle_s > 0:
            self._feed()

    def _feed(self) -> None:
        state, pose = self._last
        if self.trigger.update(self._now_s(), state, pose):
            self.photograph(pose)

    def photograph(self, pose_m) -> None:
        """pose_m: the tube mouth (or the pose, with tool_point=pose) at the photograph [m, cell]."""
        # Publish the next tube's TubePhotographed (or warn when the file has no tubes left).
        tube = next(self.tubes, None)
        if tube is None:
            self.get_logger().warning("tube file exhausted: no more tubes to photograph")
            return
        ev = payloads.TubePhotographed(tube_id=tube.tube_id, stamp_s=self._now_s(), levels_m=list(tube.levels_m),
                                       aliquot_count=tube.aliquot_count, aliquot_volume_m3=tube.aliquot_volume_m3,
                                       photo_point_m=list(pose_m) if pose_m is not None else None)
        self.pub.publish(ev.to_msg())
        self.published += 1
        self.get_logger().info(f"photographed {tube.tube_id}: levels {list(tube.levels_m)} m, "
                               f"{tube.aliquot_count} x {tube.aliquot_volume_m3 * 1e9:.0f} ul")


def main(argv: list[str] | None = None) -> int:
    """Spin until SIGINT/SIGTERM."""
    return spin_until_signal(SimVision, argv)


if __name__ == "__main__":
    sys.exit(main())
