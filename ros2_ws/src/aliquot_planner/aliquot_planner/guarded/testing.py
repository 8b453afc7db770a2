"""Test helpers: the other robot's driver as a real node (sim backend, autostart), so that a driver under
test hears a peer (the two-phase scenario switch and the separation check need the other robot's state)."""
from __future__ import annotations

from pathlib import Path

from aliquot_msgs_py.testing import ros_env
from aliquot_planner.config import repo_root


def start_peer(procs, robot: str, log: Path, zones_dir, params=()):
    """Start `<robot>_driver` with the sim backend, configured and activated (a process of procs)."""
    argv = [f"{robot}_driver", "--ros-args", "-r", "__ns:=/aliquot", "--params-file",
            str(repo_root() / "config" / f"{robot}_driver.yaml"), "-p", "backend:=sim", "-p", "autostart:=true",
            "-p", f"zones_dir:={zones_dir}", *params]
    return procs.start(argv, env=ros_env(), log=log)
