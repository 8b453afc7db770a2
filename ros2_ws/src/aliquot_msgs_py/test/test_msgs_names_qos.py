"""Names and QoS follow the table in docs/interfaces.md."""
import pytest
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from aliquot_msgs_py import names, qos


def test_every_topic_has_a_type_and_a_qos():
    for topic in names.TOPIC_TYPES:
        assert qos.qos_for(topic) is not None
        assert qos.qos_for(names.absolute(topic)) is qos.qos_for(topic)


@pytest.mark.parametrize("topic", [names.INTERACTION_POINT, names.INTERACTION_PLAN, names.SCENARIO,
                                   names.DELTA_STATUS, names.AUBO_STATUS, names.ZONES_MARKERS])
def test_latched_topics_are_reliable_transient_local(topic):
    p = qos.qos_for(topic)
    assert p.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert p.reliability == ReliabilityPolicy.RELIABLE


def test_events_are_reliable_depth_50():
    p = qos.qos_for(names.TUBE_PHOTOGRAPHED)
    assert p.depth == 50 and p.reliability == ReliabilityPolicy.RELIABLE
    assert p.durability == DurabilityPolicy.VOLATILE


def test_service_names_and_bad_robot():
    assert names.driver_service("delta", "enable") == "delta_driver/enable"
    assert names.absolute(names.SEQUENCER_START) == "/aliquot/sequencer/start"
    assert names.absolute(names.DIAGNOSTICS) == "/diagnostics"
    with pytest.raises(ValueError):
        names.driver_service("ur5", "enable")
    with pytest.raises(KeyError):
        qos.qos_for("nope/topic")
