"""The real Modbus backend (pymodbus) against delta_emulator: over a pty pair (real RTU frames, the emulator
as its own process) and over TCP; the device logic and every injected fault give the documented error."""
import time

import pytest

from aliquot_delta_driver.backend import BackendError
from aliquot_delta_driver.emulator import DeltaDevice, crc16, rtu_frame
from aliquot_delta_driver.modbus_backend import ModbusBackend
from aliquot_delta_driver.register_map import load_register_map
from aliquot_delta_driver.testing import read_record, start_emulator
from aliquot_msgs_py.pty_pair import PtyPair
from aliquot_msgs_py.testing import Processes
from aliquot_planner.config import load_cell_config

RM = load_register_map()
G = load_cell_config().delta
LIMITS = (G.joint_min, G.joint_max)


def wait(pred, timeout=3.0):
    t = time.monotonic() + timeout
    while time.monotonic() < t:
        if pred():
            return True
        time.sleep(0.01)
    return pred()


def test_crc_matches_the_modbus_reference_frame():
    # Modbus spec example: read 1 holding register at 0 from unit 1 -> 01 03 00 00 00 01 84 0A
    assert rtu_frame(1, bytes([3, 0, 0, 0, 1])) == bytes.fromhex("010300000001840a")
    assert crc16(bytes.fromhex("010300000001840a")) == 0  # a frame with its CRC checks to zero


@pytest.fixture()
def tcp_device():
    dev = DeltaDevice(RM, joint_limits=LIMITS)
    dev.start()
    port = dev.serve_tcp()
    be = ModbusBackend(RM, transport="tcp", host="127.0.0.1", port=port, timeout_s=0.1, retries=1)
    try:
        be.connect()
        yield dev, be
    finally:
        be.close()
        dev.close()


def test_rtu_over_pty_with_emulator_process_moves_and_records(tmp_path):
    record = tmp_path / "rec.jsonl"
    with PtyPair(baudrate=115200) as pp, Processes() as procs:
        _, _, ctl = start_emulator(procs, tmp_path / "emu.log", serial=pp.a, record=record)
        be = ModbusBackend(RM, transport="rtu", serial_port=pp.b, timeout_s=0.2, retries=1)
        try:
            be.connect()
            st = be.cycle(None, 0, 1)
            assert not st.enabled and not st.alarm
            be.set_enabled(True)
            target = (0.40, 0.30, 0.50)
            hb = 2
            for seq in range(1, 4):
                be.cycle(target, seq, hb)
                hb += 1
            assert wait(lambda: ctl.call(cmd="state")["setpoints"] >= 3)

            def arrived():
                nonlocal hb
                hb += 1
                s = be.cycle(None, 3, hb)
                return max(abs(a - b) for a, b in zip(s.theta, target, strict=True)) < 1e-5 and s.in_position
            assert wait(arrived, 3.0)
            assert be.stats().frames > 5 and be.stats().crc_errors == 0
            # Bad CRC on the reply: counted and raised as a CRC fault.
            ctl.call(cmd="inject", fault="corrupt")
            with pytest.raises(BackendError) as err:
                be.cycle(None, 3, hb + 1)
            assert err.value.kind == "crc" and be.stats().crc_errors == 1
        finally:
            be.close()
            ctl.close()
    recs = [r for r in read_record(record) if r["event"] == "setpoint"]
    assert [r["seq"] for r in recs] == [1, 2, 3] and all(r["accepted"] for r in recs)
    assert recs[0]["theta"] == pytest.approx(list(target), abs=1e-6)


def test_setpoint_outside_the_joint_limits_raises_the_device_alarm(tcp_device):
    dev, be = tcp_device
    be.set_enabled(True)
    st = be.cycle((0.3, G.joint_max + 0.1, 0.3), 1, 1)
    assert st.alarm and st.alarm_code == 1 and not st.enabled
    assert dev.setpoints[-1]["accepted"] is False
    be.set_enabled(True)  # refused while the alarm is latched
    assert not be.cycle(None, 1, 2).enabled
    be.reset_alarm()
    be.set_enabled(True)
    st = be.cycle(None, 1, 3)
    assert st.enabled and not st.alarm


def test_watchdog_trips_when_the_heartbeat_stops(tcp_device):
    dev, be = tcp_device
    be.set_enabled(True)
    be.cycle(None, 0, 1)
    time.sleep(RM.device.watchdog_s + 0.2)
    st = be.read_state()
    assert st.alarm and st.alarm_code == 2 and not st.enabled


def test_setpoints_while_servo_off_do_not_move(tcp_device):
    dev, be = tcp_device
    before = be.cycle(None, 0, 1).theta
    be.cycle((0.5, 0.5, 0.5), 1, 2)
    time.sleep(0.1)
    assert be.read_state().theta == pytest.approx(before)
    assert dev.setpoints[-1]["accepted"] is False and dev.setpoints[-1]["reason"] == "servo off"


@pytest.mark.parametrize("fault, kind", [("drop", "timeout"), ("exception", "exception"), ("delay", "timeout"),
                                         ("corrupt", "timeout"), ("wrong_unit", None)])
def test_injected_wire_faults_raise(tcp_device, fault, kind):
    dev, be = tcp_device
    dev.inject({"fault": fault, "count": 2, "delay_s": 0.5, "code": 4})
    with pytest.raises(BackendError) as err:
        be.cycle(None, 0, 1)
    assert err.value.kind == kind or (kind is None and err.value.kind in ("timeout", "protocol"))
    dev.clear()


def test_illegal_address_is_an_exception_reply(tcp_device):
    dev, be = tcp_device
    rr = be._client.read_holding_registers(200, count=2, device_id=RM.link.unit_id)
    assert rr.isError() and rr.exception_code == 2


def test_no_device_is_a_clear_connect_error():
    be = ModbusBackend(RM, transport="tcp", host="127.0.0.1", port=1, timeout_s=0.1, retries=0)
    with pytest.raises(BackendError, match="cannot open"):
        be.connect()


def test_a_failure_inside_the_device_is_an_exception_reply_and_an_alarm_not_a_hang_up(tcp_device, monkeypatch):
    # CI caught the emulator's TCP handler dying on an internal error (a NaN arm state reaching a register):
    # the driver saw "connection closed" instead of the device's alarm. A device answers, and latches an alarm.
    dev, be = tcp_device
    be.set_enabled(True)

    def broken(*_a, **_k):
        raise ValueError("cannot convert float NaN to integer")
    monkeypatch.setattr(dev, "_on_write", broken)
    with pytest.raises(BackendError) as err:
        be.cycle((0.3, 0.3, 0.3), 1, 1)
    assert err.value.kind == "exception"
    monkeypatch.undo()
    st = be.read_state()                                  # the same connection still answers
    assert st.alarm and st.alarm_code == 3 and not st.enabled


def test_arm_nan_never_leaves_a_non_finite_state_between_ticks():
    # The poison is applied right before a servo step, which detects it under the same lock: a tick that runs
    # no step (early wake-up) must not leave NaN angles for the next request to put in the registers.
    import math
    dev = DeltaDevice(RM, joint_limits=LIMITS)
    dev.enabled = True
    dev._last_hb_change = time.monotonic()
    dev.inject({"fault": "arm_nan"})
    dev._t_last = time.monotonic() + 1.0                # dt < 0: no whole servo period has passed
    dev.tick()
    assert all(math.isfinite(v) for v in dev.arm.theta) and dev.alarm == 0 and dev._poison_arm
    dev._t_last = time.monotonic() - 0.02               # now a step runs and trips the servo alarm
    dev.tick()
    assert all(math.isfinite(v) for v in dev.arm.theta) and dev.alarm == 3 and not dev.enabled
    dev.close()
