"""The operator_panel node in process (real rclpy, real aiohttp on localhost): a non-loopback address is
refused unless allowed, a stale zones artifact leaves the views without zones and says why, and the page's
snapshot carries both robots' links once their joint states come."""
from __future__ import annotations

import json
import urllib.request

import pytest
import rclpy
from rclpy.parameter import Parameter

from aliquot_planner.nodes.operator_panel import OperatorPanel

pytestmark = pytest.mark.ros


@pytest.fixture
def ctx():
    c = rclpy.Context()
    rclpy.init(context=c)
    try:
        yield c
    finally:
        rclpy.shutdown(context=c)


def _panel(ctx, **params):
    return OperatorPanel(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in
                                                           {"port": 0, **params}.items()])


def test_a_remote_address_is_refused(ctx):
    with pytest.raises(ValueError, match="not a loopback address"):
        _panel(ctx, host="0.0.0.0")


def test_stale_zones_are_reported_and_links_drawn(ctx, tmp_path, zones_dir):
    bad = tmp_path / "zones"
    bad.mkdir()
    meta = json.loads((zones_dir / "zones.json").read_text())
    meta["config_sha256"] = "0" * 64
    (bad / "zones.json").write_text(json.dumps(meta))
    (bad / "zones.npz").symlink_to(zones_dir / "zones.npz")
    node = _panel(ctx, zones_dir=str(bad))
    try:
        with urllib.request.urlopen(node.server.url + "api/scene", timeout=10) as r:
            sc = json.loads(r.read())
        assert sc["zones"] == {} and sc["error"]
        node.state.on_joints("delta", [0.3, 0.3, 0.3])
        with urllib.request.urlopen(node.server.url + "api/state", timeout=10) as r:
            snap = json.loads(r.read())
        assert [link["group"] for link in snap["links"]] == ["delta"] * 13
    finally:
        node.server.stop()
        node.destroy_node()
    good = _panel(ctx, zones_dir=str(zones_dir))
    try:
        assert good.scene["error"] == "" and "table" in good.scene["zones"]
        assert set(good.scene["scenario_zones"]["dosing"]) == {"guard_delta_dosing", "guard_aubo_dosing"}
    finally:
        good.server.stop()
        good.destroy_node()
