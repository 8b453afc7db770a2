"""A modbus backend refuses a register map with placeholder addresses unless they are explicitly accepted."""
import copy

import pytest
import yaml

from aliquot_delta_driver.register_map import (
    RegisterMapError,
    check_placeholders,
    default_map_path,
    parse_register_map,
    placeholder_points,
)

RAW = yaml.safe_load(default_map_path().read_text())


def test_the_shipped_map_is_all_placeholders_and_refused_for_modbus():
    rm = parse_register_map(RAW)
    ph = placeholder_points(rm)
    assert "target_theta1" in ph and "heartbeat" in ph and len(ph) >= 15
    with pytest.raises(RegisterMapError, match=r"placeholders.*GSK"):
        check_placeholders(rm, "modbus", accept=False)
    assert "accepted" in check_placeholders(rm, "modbus", accept=True)
    assert check_placeholders(rm, "sim", accept=False) is None


def test_one_placeholder_left_is_named():
    raw = copy.deepcopy(RAW)
    for d in raw["points"].values():
        d["placeholder"] = False
    rm = parse_register_map(raw)
    assert placeholder_points(rm) == [] and check_placeholders(rm, "modbus", accept=False) is None
    raw["points"]["quick_stop"]["placeholder"] = True
    with pytest.raises(RegisterMapError, match=r"1 register-map point\(s\).*quick_stop"):
        check_placeholders(parse_register_map(raw), "modbus", accept=False)


def test_a_point_without_the_flag_counts_as_placeholder():
    raw = copy.deepcopy(RAW)
    for d in raw["points"].values():
        d["placeholder"] = False
    del raw["points"]["servo_enable"]["placeholder"]
    assert placeholder_points(parse_register_map(raw)) == ["servo_enable"]
