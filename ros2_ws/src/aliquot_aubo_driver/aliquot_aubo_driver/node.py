"""Lifecycle node `aubo_driver`: the guarded framework's shell (aliquot_planner.guarded.node) around
core.DriverCore, plus what is the AUBO's own: the backend (`backend`: sim | arcs | pyaubo_sdk), the joint
map to the controller's convention, connecting at activate and polling the controller at state_rate_hz.
Parameters come from config/aubo_driver.yaml; interfaces are in the package README.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from aliquot_aubo_driver.arm_model import READY_Q
from aliquot_aubo_driver.backend import AuboBackend, JointMap
from aliquot_aubo_driver.core import CoreParams, DriverCore
from aliquot_msgs_py import names
from aliquot_planner.guarded.node import GuardedDriverNode, resolve, run, trajectory_command

BACKENDS = ("sim", "arcs", "pyaubo_sdk")
__all__ = ["AuboDriverNode", "make_backend", "trajectory_command"]

PARAMS = {
    # name: (default, meaning); the common ones (limits, rates, zones) are aliquot_planner.guarded.node's
    "backend": ("sim", "sim (in-process arm) | arcs (our JSON-RPC client) | pyaubo_sdk (AUBO's SDK)"),
    "host": ("127.0.0.1", "controller address"),
    "port": (30004, "ARCS JSON-RPC port"),
    "framing": ("sof", "sof (what the official SDK sends) | json (plain JSON objects, no login)"),
    "rpc_timeout_s": (0.5, "per call; a timeout FAULTs the driver [s]"),
    "login": (True, "send the SDK's __login__ frame (sof only)"),
    "user_env": ("AUBO_USER", "env var holding the user name"),
    "secret_env": ("AUBO_PASSWORD", "env var holding the login secret"),
    "min_interface_version": (22000, "lowest SystemInfo.getInterfaceVersionCode accepted"),
    "max_interface_version": (999999, "highest SystemInfo.getInterfaceVersionCode accepted"),
    "speed_fraction": (1.0, "setSpeedFraction at connect, (0, 1]"),
    "joint_offsets_rad": ([0.0] * 6, "q_ctrl = sign * q_paper + offset, per joint [rad]"),
    "joint_signs": ([1.0] * 6, "q_ctrl = sign * q_paper + offset, per joint (+-1)"),
    "sim_q0_rad": (list(READY_Q), "sim arm start (paper convention) [rad]"),
    "state_rate_hz": (50.0, "controller reads, joint_states, fault detection [Hz]"),
    "max_joint_accel_rad_s2": (3.0, "a of moveJoint [rad/s^2]"),
    "stop_accel_rad_s2": (6.0, "stopJoint deceleration [rad/s^2]"),
    "max_stamp_age_s": (2.0, "commands with an older header.stamp are stale [s]"),
    "max_duration_s": (600.0, "longest trajectory [s]"),
    "start_tolerance_rad": (0.05, "a point at t = 0 stands for the measured position: this close to it [rad]"),
    "max_start_jump_rad": (0.35, "largest distance of the first point from the measured position [rad]"),
    "startup_timeout_s": (10.0, "power on + brake release on enable [s]"),
    "auto_startup": (True, "enable powers on and releases the brakes when needed"),
    "completion_grace_s": (0.5, "idle controller this long after sending = motion finished [s]"),
}


def make_backend(kind: str, p: dict, joint_map: JointMap) -> AuboBackend:
    """The backend named by the `backend` parameter."""
    if kind == "sim":
        from aliquot_aubo_driver.sim_backend import SimBackend
        return SimBackend(q0=p["sim_q0_rad"], joint_map=joint_map)
    if kind == "arcs":
        from aliquot_aubo_driver.arcs_backend import ArcsBackend
        return ArcsBackend(p["host"], p["port"], framing=p["framing"], timeout_s=p["rpc_timeout_s"],
                           login=p["login"], user_env=p["user_env"], secret_env=p["secret_env"],
                           min_interface_version=p["min_interface_version"],
                           max_interface_version=p["max_interface_version"],
                           speed_fraction=p["speed_fraction"], joint_map=joint_map)
    if kind == "pyaubo_sdk":
        from aliquot_aubo_driver.pyaubo_backend import PyauboBackend
        return PyauboBackend(p["host"], p["port"], timeout_s=p["rpc_timeout_s"], user_env=p["user_env"],
                             secret_env=p["secret_env"], speed_fraction=p["speed_fraction"], joint_map=joint_map)
    raise ValueError(f"backend must be one of {BACKENDS}, got {kind!r}")


class AuboDriverNode(GuardedDriverNode):
    """ROS front of the AUBO-i5 driver."""

    ROBOT = "aubo"
    PARAMS = PARAMS
    JOINT_FRAME = names.FRAME_AUBO_BASE
    HARDWARE_ID = "aubo_i5"

    def make_core(self, cell, guard):
        p = {k: self.get_parameter(k).value for k in self.params}
        if p["backend"] not in BACKENDS:
            raise ValueError(f"parameter backend must be one of {BACKENDS}, got {p['backend']!r}")
        if p["framing"] not in ("sof", "json"):
            raise ValueError(f"parameter framing must be 'sof' or 'json', got {p['framing']!r}")
        base = self._base_of(guard, resolve(p["zones_dir"]))
        jm = JointMap(tuple(float(x) for x in p["joint_offsets_rad"]), tuple(float(x) for x in p["joint_signs"]))
        backend = make_backend(p["backend"], p, jm)
        params = CoreParams(**{k: p[k] for k in CoreParams.__dataclass_fields__})
        return DriverCore(backend, guard, cell.aubo, base=base, params=params, safety=self.safety_of(cell),
                          separation=self.separation_of(cell, guard))

    @staticmethod
    def _base_of(guard, zones_dir: Path):
        """The AUBO base O in `cell` [m]: from the guard if it exposes it, else zones.json's placement."""
        for attr in ("aubo_base", "base", "O"):
            v = getattr(guard, attr, None)
            if v is not None and np.asarray(v).shape == (3,):
                return np.asarray(v, float)
        try:
            meta = json.loads((zones_dir / "zones.json").read_text())
            for key in ("O", "placement_O_m", "aubo_base_m", "placement"):
                v = meta.get(key)
                if isinstance(v, dict):
                    v = v.get("O_m") or v.get("O")
                if v is not None and np.asarray(v).shape == (3,):
                    return np.asarray(v, float)
        except (OSError, ValueError):
            pass
        return None

    def activate_core(self) -> None:
        self.core.connect()

    def on_deactivate(self, state):
        if self.core is not None:
            self.core.stop("driver deactivated")
        return super().on_deactivate(state)

    def release_core(self, core) -> None:
        core.disconnect()

    def poll_core(self):
        return self.core.poll()


def main(args: list[str] | None = None) -> int:
    return run(AuboDriverNode, args, threads=3)


if __name__ == "__main__":
    sys.exit(main())
