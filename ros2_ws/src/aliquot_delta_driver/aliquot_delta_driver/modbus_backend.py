"""The real backend: a pymodbus 3.16 sync client over RTU (pyserial) or TCP, driven by the register map.

Per control tick it sends one FC16 (targets + start + heartbeat, one contiguous block) or an FC06
(heartbeat only), and/or one FC04/FC03 read of the state block (the core decides which, see core.tick). Timeouts, CRC errors and exception replies
raise BackendError; the core turns that into a FAULT.
"""
from __future__ import annotations

import logging
import time

from pymodbus.client import ModbusSerialClient, ModbusTcpClient
from pymodbus.exceptions import ConnectionException, ModbusException, ModbusIOException

from aliquot_delta_driver.backend import BackendError, DeltaBackend, DeviceState, LinkStats
from aliquot_delta_driver.register_map import RegisterMap

STATE_ROLES = ("status_enabled", "status_moving", "status_in_position", "status_alarm", "alarm_code",
               "start_ack", "device_heartbeat")


class ModbusBackend(DeltaBackend):
    """GSK controller (or delta_emulator) over Modbus; transport 'rtu' (serial_port) or 'tcp' (host, port)."""

    name = "modbus"

    def __init__(self, rm: RegisterMap, *, transport: str | None = None, serial_port: str | None = None,
                 host: str | None = None, port: int | None = None, baudrate: int | None = None,
                 timeout_s: float | None = None, retries: int | None = None, unit_id: int | None = None,
                 fault_on_crc_error: bool = True,
                 poll_interval_s: float = 0.0001):
        self.rm = rm
        link = rm.link
        self.transport = transport or link.transport
        if self.transport not in ("rtu", "tcp"):
            raise ValueError(f"transport must be rtu or tcp, got {self.transport!r}")
        self.serial_port = serial_port or link.serial_port
        self.host = host or link.host
        self.port = int(port or link.tcp_port)
        self.baudrate = int(baudrate or link.baudrate)
        self.timeout_s = float(timeout_s if timeout_s is not None else link.timeout_s)
        self.retries = int(retries if retries is not None else link.retries)
        self.fault_on_crc_error = fault_on_crc_error
        self.poll_interval_s = poll_interval_s
        self.unit = int(unit_id or link.unit_id)
        if not 1 <= self.unit <= 247:
            raise ValueError(f"Modbus unit id must be in 1..247, got {self.unit}")
        # pymodbus logs every timeout/retry at ERROR; the driver reports them itself (status, /diagnostics).
        logging.getLogger("pymodbus").setLevel(logging.CRITICAL)
        self._client = None
        self._ready = False
        self._connects = 0
        self._stats = LinkStats()
        # State block: the smallest range covering every state point.
        names = [rm.roles[r] for r in STATE_ROLES] + list(rm.roles["actuals"])
        self._state_names = names
        self._state_table, self._state_start, self._state_count = rm.block(names)
        self._targets = list(rm.roles["targets"])

    # ------------------------------------------------------------------------------------------ link
    def _make_client(self):
        if self.transport == "tcp":
            return ModbusTcpClient(self.host, port=self.port, timeout=self.timeout_s, retries=self.retries)
        link = self.rm.link
        c = ModbusSerialClient(self.serial_port, baudrate=self.baudrate, bytesize=link.bytesize,
                               parity=link.parity, stopbits=link.stopbits, timeout=self.timeout_s,
                               retries=self.retries)
        # pymodbus polls the tty every max(4 chars, 1 ms) for the end of a reply; 1 ms is a tenth of a
        # 100 Hz tick, so poll finer (pinned pymodbus 3.16.1 attribute).
        if hasattr(c, "_recv_interval"):
            c._recv_interval = self.poll_interval_s
        return c

    def _hook_crc_counter(self, client) -> None:
        """Count RTU frames dropped for a bad CRC (the framer discards them and waits for a retry)."""
        framer = getattr(client, "framer", None)
        if framer is None or self.transport != "rtu":
            return
        original = framer.decode
        stats = self._stats

        def decode(data: bytes):
            used, dev_id, tid, frame = original(data)
            if used and not frame and not dev_id:
                stats.crc_errors += 1
            return used, dev_id, tid, frame
        framer.decode = decode

    def connect(self) -> None:
        self.close()
        client = self._make_client()
        self._hook_crc_counter(client)
        if not client.connect():
            where = self.serial_port if self.transport == "rtu" else f"{self.host}:{self.port}"
            raise BackendError("disconnected", f"cannot open Modbus {self.transport} link to {where}")
        self._client = client
        try:
            self.read_state()  # the device must answer before we call it connected
        except BackendError:
            self.close()
            raise
        self._ready = True
        self._connects += 1
        self._stats.reconnects = self._connects - 1

    def close(self) -> None:
        if self._client is not None:
            try:
                self._client.close()
            except Exception:
                pass
        self._client = None
        self._ready = False

    @property
    def connected(self) -> bool:
        return self._client is not None and self._ready

    def stats(self) -> LinkStats:
        return self._stats

    # ------------------------------------------------------------------------------------------ requests
    def _call(self, what: str, fn, *args, **kwargs):
        if self._client is None:
            raise BackendError("disconnected", "Modbus link is not open")
        crc_before = self._stats.crc_errors
        t0 = time.perf_counter()
        try:
            rr = fn(*args, device_id=self.unit, **kwargs)
        except ModbusIOException as exc:
            self._stats.timeouts += 1
            self._stats.retries += self.retries
            kind = "crc" if self._stats.crc_errors > crc_before else "timeout"
            raise BackendError(kind, f"{what}: no valid reply within {self.timeout_s:g} s x "
                                     f"{self.retries + 1} tries ({kind}; {exc})") from None
        except ConnectionException as exc:
            self.close()
            raise BackendError("disconnected", f"{what}: link lost ({exc})") from None
        except ModbusException as exc:
            raise BackendError("protocol", f"{what}: {exc}") from None
        except OSError as exc:
            self.close()
            raise BackendError("disconnected", f"{what}: {exc}") from None
        self._stats.frames += 1
        self._stats.add_latency(time.perf_counter() - t0)
        unit = getattr(rr, "dev_id", self.unit)
        if unit != self.unit:  # pymodbus hands over a well-formed reply from any address: never use it
            self._stats.extra["wrong_unit"] = self._stats.extra.get("wrong_unit", 0) + 1
            raise BackendError("protocol", f"{what}: reply from unit id {unit}, expected {self.unit}")
        self._stats.retries += int(getattr(rr, "retries", 0) or 0)
        if rr.isError():
            self._stats.exceptions += 1
            code = getattr(rr, "exception_code", None)
            raise BackendError("exception", f"{what}: device answered exception code {code}")
        if self.fault_on_crc_error and self._stats.crc_errors > crc_before:
            raise BackendError("crc", f"{what}: CRC error on the reply (recovered by retry; link unreliable)")
        if self.rm.link.inter_request_delay_s > 0:
            time.sleep(self.rm.link.inter_request_delay_s)
        return rr

    def _write(self, values: dict[str, float]) -> None:
        start, regs = self.rm.encode_block(values)
        if len(regs) == 1:
            self._call(f"write {list(values)}", self._client.write_register, start, regs[0])
        else:
            self._call(f"write {list(values)}", self._client.write_registers, start, regs)

    def read_state(self) -> DeviceState:
        c = self._client
        if c is None:
            raise BackendError("disconnected", "Modbus link is not open")
        fn = c.read_input_registers if self._state_table == "input" else c.read_holding_registers
        rr = self._call("read state", fn, self._state_start, count=self._state_count)
        regs = list(rr.registers)
        if len(regs) != self._state_count:
            raise BackendError("protocol", f"read state: {len(regs)} registers, expected {self._state_count}")
        v = self.rm.decode_block(self._state_table, self._state_start, regs, self._state_names)
        roles = self.rm.roles
        return DeviceState(
            theta=tuple(v[n] for n in roles["actuals"]),
            enabled=bool(v[roles["status_enabled"]]), moving=bool(v[roles["status_moving"]]),
            in_position=bool(v[roles["status_in_position"]]), alarm=bool(v[roles["status_alarm"]]),
            alarm_code=int(v[roles["alarm_code"]]), start_ack=int(v[roles["start_ack"]]),
            device_heartbeat=int(v[roles["device_heartbeat"]]), stamp_s=time.monotonic(),
        )

    def set_enabled(self, on: bool) -> None:
        self._write({self.rm.roles["enable"]: 1 if on else 0})

    def reset_alarm(self) -> None:
        self._write({self.rm.roles["alarm_reset"]: 1})

    def quick_stop(self) -> None:
        self._write({self.rm.roles["stop"]: 1})

    def write_setpoint(self, setpoint, seq: int, heartbeat: int) -> None:
        roles = self.rm.roles
        vals = {n: float(q) for n, q in zip(self._targets, setpoint, strict=True)}
        vals[roles["start"]] = seq & 0xFFFF
        vals[roles["heartbeat"]] = heartbeat & 0xFFFF
        self._write(vals)
        self._stats.setpoints += 1

    def write_heartbeat(self, heartbeat: int) -> None:
        self._write({self.rm.roles["heartbeat"]: heartbeat & 0xFFFF})
