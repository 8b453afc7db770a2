"""delta_driver: the GSK delta's lifecycle node, the guarded framework's shell (aliquot_planner.guarded.node)
around core.DriverCore, plus what is the delta's own: the register map, the backend (`backend`: modbus |
sim), the streaming control loop and the `delta/cartesian_target` input. Interfaces: the package README.
"""
from __future__ import annotations

import sys

from geometry_msgs.msg import PointStamped

from aliquot_delta_driver.core import CoreParams, DriverCore
from aliquot_delta_driver.register_map import check_placeholders, load_register_map
from aliquot_delta_driver.validation import Limits
from aliquot_msgs_py import names, payloads, qos
from aliquot_planner.guarded.node import GuardedDriverNode, run, stamp_s

PARAMS = {
    # name: (default, meaning); the common ones (limits, rates, zones) are aliquot_planner.guarded.node's
    "backend": ("sim", "modbus (real controller or delta_emulator) | sim (in-process arm model)"),
    "register_map": ("", "delta_modbus.yaml path ('' = the checkout's config/delta_modbus.yaml)"),
    "transport": ("", "override the map's link.transport: rtu | tcp"),
    "serial_port": ("", "override the map's link.serial_port"),
    "baudrate": (0, "override the map's link.baudrate (0 = the map's)"),
    "tcp_host": ("", "override the map's link.host"),
    "tcp_port": (0, "override the map's link.tcp_port (0 = the map's)"),
    "unit_id": (0, "override the map's link.unit_id, the controller's station address 1..247 (0 = the map's)"),
    "accept_placeholder_register_map": (False, "backend modbus: configure even though register-map points are "
                                               "placeholders (the device emulator only; real hardware: false)"),
    "stream_rate_hz": (100.0, "setpoint streaming and control-loop rate [Hz]"),
    "read_every": (2, "read the arm's state every n-th control tick (state rate = stream_rate_hz / n)"),
    "max_joint_speed_rad_s": (3.0, "joint speed limit between trajectory points [rad/s]"),
    "max_points": (20000, "largest trajectory"),
    "goal_tolerance_rad": (0.002, "goal reached when every joint is this close [rad]"),
    "heartbeat_timeout_s": (0.5, "device heartbeat unchanged this long = FAULT [s]"),
    "settle_timeout_s": (2.0, "time to reach the goal after the last setpoint [s]"),
    "cartesian_speed_m_s": (0.25, "tool-tip speed of delta/cartesian_target motions [m/s]"),
    "reconnect_backoff_min_s": (0.1, "first reconnect delay after a lost link [s]"),
    "reconnect_backoff_max_s": (2.0, "reconnect delay bound [s]"),
    "link_timeout_s": (0.0, "override the map's link.timeout_s (0 = the map's) [s]"),
    "link_retries": (-1, "override the map's link.retries (-1 = the map's)"),
    "sim_record": ("", "sim backend: JSON-lines record of every setpoint ('' = none)"),
    "sim_initial_theta_rad": ([0.0], "sim backend: power-on joint angles (3 values; one value = the map's)"),
    "arm_model": ("kinematic", "sim backend's arm model: kinematic (ideal servos) | dynamic (aliquot_planner.dynamics)"),
    "sim_max_speed_rad_s": (0.0, "sim backend: servo profile speed limit (0 = the map's device.max_speed_rad_s) [rad/s]"),
    "sim_max_accel_rad_s2": (0.0, "sim backend: servo profile accel limit (0 = the map's device.max_accel_rad_s2) "
                                  "[rad/s^2]"),
}


def tracking_values(tr: dict) -> dict:
    """The tracking summary as /diagnostics key/values: tracking_<what>_<max|last>_<unit>, 6 significant digits."""
    out = {"tracking_command": tr["command_id"] or "", "tracking_samples": tr["samples"]}
    for k, v in tr.items():
        if k not in ("command_id", "samples"):
            out[f"tracking_{k}"] = f"{v:.6g}"
    return out


class DeltaDriverNode(GuardedDriverNode):
    """The delta's shell: backend and control loop at configure, the Cartesian target input."""

    ROBOT = "delta"
    PARAMS = PARAMS
    HARDWARE_ID = "gsk_c4_1100"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.create_subscription(PointStamped, names.DELTA_CARTESIAN_TARGET, self._on_cartesian, qos.STATE_QOS,
                                 callback_group=self._cb)

    def make_core(self, cell, guard):
        rm = load_register_map(self.p("register_map") or None)
        warn = check_placeholders(rm, str(self.p("backend")), bool(self.p("accept_placeholder_register_map")))
        if warn:
            self.get_logger().warning(warn)
        backend = self._make_backend(rm, cell)
        try:
            g = cell.delta
            limits = Limits(q_min=g.joint_min, q_max=g.joint_max, v_max=float(self.p("max_joint_speed_rad_s")),
                            **self.limits_kwargs())
            params = CoreParams(**{k: float(self.p(k)) for k in (
                "stream_rate_hz", "heartbeat_timeout_s", "settle_timeout_s", "goal_tolerance_rad",
                "cartesian_speed_m_s", "reconnect_backoff_min_s", "reconnect_backoff_max_s", "separation_hold_s")},
                                read_every=max(1, int(self.p("read_every"))))
            core = DriverCore(backend, cell, limits, params, guard=guard, safety=self.safety_of(cell),
                              separation=self.separation_of(cell, guard))
            core.connect()
        except Exception:
            backend.close()
            if hasattr(backend, "shutdown"):
                backend.shutdown()
            raise
        core.start_loop()
        return core

    def _make_backend(self, rm, cell):
        kind = self.p("backend")
        if kind == "sim":
            from aliquot_delta_driver.sim_backend import SimBackend

            g = cell.delta
            q0 = [float(v) for v in self.p("sim_initial_theta_rad")]
            return SimBackend(rm, joint_limits=(g.joint_min, g.joint_max), record_path=self.p("sim_record") or None,
                              initial_theta=q0 if len(q0) == 3 else None, delta_geometry=g,
                              arm_model=str(self.p("arm_model")), cell=cell,
                              max_speed_rad_s=float(self.p("sim_max_speed_rad_s")) or None,
                              max_accel_rad_s2=float(self.p("sim_max_accel_rad_s2")) or None)
        if kind != "modbus":
            raise ValueError(f"parameter backend must be 'modbus' or 'sim', got {kind!r}")
        from aliquot_delta_driver.modbus_backend import ModbusBackend

        return ModbusBackend(
            rm, transport=self.p("transport") or None, serial_port=self.p("serial_port") or None,
            host=self.p("tcp_host") or None, port=int(self.p("tcp_port")) or None,
            baudrate=int(self.p("baudrate")) or None, unit_id=int(self.p("unit_id")) or None,
            timeout_s=float(self.p("link_timeout_s")) or None,
            retries=None if int(self.p("link_retries")) < 0 else int(self.p("link_retries")))

    def release_core(self, core) -> None:
        core.release()
        if hasattr(core.backend, "shutdown"):
            core.backend.shutdown()

    def diagnostic_values(self, fields: dict) -> dict:
        """The framework's values, the link statistics unprefixed (crc_errors, timeouts, ...) and tracking_*."""
        extra = dict(fields["extra"])
        tr, link = extra.pop("tracking", None), extra.pop("link", {})
        out = {**super().diagnostic_values({**fields, "extra": extra}), **link}
        return {**out, **tracking_values(tr)} if tr else out

    def _on_cartesian(self, msg: PointStamped) -> None:
        cid = payloads.command_id(msg.header.stamp)
        why = self._not_active()
        if why:
            self.reject(names.DELTA_CARTESIAN_TARGET, why, cid)
            return
        sender, others = self._settled(lambda: self.sender_of_topic(names.DELTA_CARTESIAN_TARGET))
        out = self.core.submit_cartesian([msg.point.x, msg.point.y, msg.point.z], stamp_s(msg.header.stamp), cid,
                                         frame_id=msg.header.frame_id, sender=sender, others=others)
        if not out.accepted:
            self.reject(names.DELTA_CARTESIAN_TARGET, out.reason, cid)
        self.publish_status(force=True)


def main(argv: list[str] | None = None) -> int:
    """Console script delta_driver (run with --ros-args -r __ns:=/aliquot --params-file config/delta_driver.yaml)."""
    return run(DeltaDriverNode, argv, threads=4)


if __name__ == "__main__":
    sys.exit(main())
