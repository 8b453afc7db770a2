"""operator_panel: a small web page on localhost that shows the running cell live and gives the operator
enable, start, pause, resume and stop. A thin shell: the state comes from aliquot_planner.hmi (CellState),
the commands from hmi.commands (the same services `aliquot cell` calls), the drawing from viz.scene (pure
numpy), the web server from panel.server (aiohttp).

Interfaces (names relative to the node's namespace, /aliquot in the cell):
  ~ delta/status, aubo/status, scenario, interaction/plan, monitor/contacts [std_msgs/String]: in (latched)
  ~ events/rejected [std_msgs/String]: in, the latest refusals
  ~ delta/joint_states, aubo/joint_states [sensor_msgs/JointState]: in, the links drawn in the views
  ~ /diagnostics [diagnostic_msgs/DiagnosticArray]: in (the sequencer's state and cycle times)
  ~ <robot>_driver/enable [SetBool], <robot>_driver/stop, sequencer/start|pause|resume|stop [Trigger]: called
  http://<host>:<port>/ : the page (host 127.0.0.1 by default: the panel is for the cell's own screen)
"""
from __future__ import annotations

import ipaddress
import sys

import numpy as np
from rclpy.node import Node

from aliquot_msgs_py import payloads
from aliquot_planner.cell.params import aubo_base_from_zones
from aliquot_planner.config import load_cell_config, repo_root
from aliquot_planner.hmi.commands import CellCommands
from aliquot_planner.hmi.state import CellState
from aliquot_planner.hmi.topics import subscribe_joints, subscribe_state
from aliquot_planner.nodes.params.operator_panel import SCHEMA
from aliquot_planner.nodes.runtime import spin_until_signal
from aliquot_planner.panel.server import PanelServer
from aliquot_planner.viz import scene
from aliquot_planner.zones import artifact

#: Zones drawn per scenario: the delta's keep-in and the AUBO's keep-out of the guard; the table always.
SCENARIO_ZONES = {sc: (f"guard_delta_{sc}", f"guard_aubo_{sc}") for sc in payloads.SCENARIOS}


class OperatorPanel(Node):
    """Serves the panel; state from the cell's topics, commands through CellCommands."""

    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", "/aliquot")
        super().__init__("operator_panel", **kwargs)
        SCHEMA.declare(self)
        v = lambda k: self.get_parameter(k).value  # noqa: E731
        host = str(v("host"))
        if not v("allow_remote") and not ipaddress.ip_address(host if host != "localhost" else "127.0.0.1").is_loopback:
            raise ValueError(f"host {host!r} is not a loopback address; set allow_remote: true to serve it "
                             "(the panel has no login: anyone who reaches it can press its buttons)")
        self.cell = load_cell_config(v("cell_config") or None)
        zdir = str(v("zones_dir"))
        zpath = zdir if zdir.startswith("/") else str(repo_root() / zdir)
        self.base = np.asarray(aubo_base_from_zones(zpath, tuple(v("aubo_base_m"))), dtype=float)
        self.scene = self._zones(zpath)
        self.server = PanelServer(self.snapshot, self.command, self.scene, host=host, port=int(v("port")),
                                  push_period_s=float(v("push_period_s")))
        self.state = CellState(on_change=self.server.notify)
        subscribe_state(self, self.state)
        subscribe_joints(self, self.state)
        self.commands = CellCommands(self, holder=self.get_fully_qualified_name(),
                                     service_timeout_s=float(v("service_timeout_s")))
        self.server.start()
        self.get_logger().info(f"operator panel on {self.server.url}")

    def _zones(self, zpath: str) -> dict:
        """The zones' footprints for the views (none, with the reason, when the artifact is missing/stale)."""
        try:
            a = artifact.load(zpath, expect_sha256=self.cell.sha256)
        except artifact.ZoneArtifactError as exc:
            self.get_logger().warning(f"no zones drawn: {exc}")
            return {"error": str(exc), "zones": {}, "bounds": None, "scenario_zones": {}}
        wanted = ["table", *[z for zs in SCENARIO_ZONES.values() for z in zs]]
        masks = {z: a.arrays[z] for z in wanted if z in a.arrays}
        out = scene.zones_scene(a.grid.lo, a.grid.shape, a.grid.delta, masks)
        out["scenario_zones"] = {sc: [z for z in zs if z in masks] for sc, zs in SCENARIO_ZONES.items()}
        out["error"] = ""
        return out

    def snapshot(self) -> dict:
        """The state for the page, with both robots' links in the views."""
        snap = self.state.snapshot()
        aubo = self.state.robot("aubo")
        carrying = aubo.carrying if aubo is not None else None
        try:
            links = scene.scene_links(self.cell, self.base, self.state.joints_of("delta"),
                                      self.state.joints_of("aubo"), carrying)
            snap["links"] = scene.link_views(links)
        except scene.SceneError as exc:
            snap["links"], snap["links_error"] = [], str(exc)
        return snap

    def command(self, body: dict) -> dict:
        """A button: run the action through CellCommands (blocking; the web server calls it in a worker)."""
        if body["action"] == "stop":  # this node has long discovered a running sequencer: do not wait for one
            out = self.commands.stop(body.get("robots"), sequencer_wait_s=0.2)
        else:
            out = self.commands.run(body["action"], body.get("robots"))
        self.get_logger().info(f"panel: {body['action']} -> {'ok' if out.ok else 'FAILED'}: {out.message}")
        return out.to_dict()


def main(argv: list[str] | None = None) -> int:
    """Serve until SIGINT/SIGTERM; exit 1 when the address is refused or cannot be bound."""
    return spin_until_signal(OperatorPanel, argv, on_stop=lambda node: node.server.stop(),
                             startup_errors=(ValueError, OSError))


if __name__ == "__main__":
    sys.exit(main())
