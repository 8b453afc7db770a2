"""Diagnostic statuses are named by the reporting node's fully qualified name and carry a hardware id."""
import pytest
import rclpy

from aliquot_msgs_py import diagnostics

pytestmark = pytest.mark.ros


@pytest.fixture
def ctx():
    c = rclpy.Context()
    rclpy.init(context=c)
    yield c
    rclpy.shutdown(context=c)


def test_two_namespaces_report_apart(ctx):
    a = rclpy.create_node("delta_driver", namespace="/aliquot", context=ctx)
    b = rclpy.create_node("delta_driver", namespace="/cell2", context=ctx)
    try:
        sa = diagnostics.node_status(a, diagnostics.OK, "ok", hardware_id="gsk_c4_1100 rtu:/dev/ttyUSB0 unit 1")
        sb = diagnostics.node_status(b, diagnostics.WARN, "late", {"x": 1})
        assert sa.name == "/aliquot/delta_driver" and sb.name == "/cell2/delta_driver"
        assert sa.hardware_id == "gsk_c4_1100 rtu:/dev/ttyUSB0 unit 1"
        assert sb.hardware_id == diagnostics.host_id() and sb.hardware_id.startswith("host:") and sb.hardware_id[5:]
        assert diagnostics.level_of(sb) == diagnostics.WARN and [(v.key, v.value) for v in sb.values] == [("x", "1")]
        sc = diagnostics.node_status(a, diagnostics.OK, "mark", component="cycle")
        assert sc.name == "/aliquot/delta_driver: cycle"
    finally:
        a.destroy_node()
        b.destroy_node()


def test_bad_level_is_refused(ctx):
    n = rclpy.create_node("x", namespace="/aliquot", context=ctx)
    try:
        with pytest.raises(ValueError):
            diagnostics.node_status(n, 7, "nope")
    finally:
        n.destroy_node()
