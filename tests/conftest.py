"""Cross-package fixtures. `zones_dir`: the zones artifact of the current config/cell.yaml, built once.

The artifact is cached in build/zones and rebuilt only when its config_sha256 differs from the current
config's (what `aliquot zones build --if-stale` does), so a session that finds it current pays nothing.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from aliquot_planner.zones.testing import ensure_artifact

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def zones_dir() -> Path:
    """Path of a zones artifact (zones.npz + zones.json + figures) matching config/cell.yaml."""
    return ensure_artifact(ROOT / "build" / "zones", ROOT / "config" / "cell.yaml")


@pytest.fixture(scope="module")
def rcl():
    """rclpy initialised in this process for a test module's graph tests (the run's private domain)."""
    import rclpy
    rclpy.init()
    try:
        yield
    finally:
        rclpy.try_shutdown()
