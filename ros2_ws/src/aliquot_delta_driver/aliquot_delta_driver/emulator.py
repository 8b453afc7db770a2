"""delta_emulator: a Modbus device (RTU on a tty, or TCP) built from config/delta_modbus.yaml that stands in
for the GSK delta controller in tests and the demo.

Its three servo joints move toward their setpoints under speed and acceleration limits (--arm-model
kinematic: arm_model.JointArm; dynamic: aliquot_planner.dynamics.DynamicJointArm, PID loops + drives +
rigid-body model, so the measured angles lag the setpoints as the real arm would); it sets the status bits, raises an alarm on a setpoint outside the joint limits, trips a watchdog
when the driver's heartbeat stops, and injects faults on demand (dropped, delayed and corrupted frames,
exception responses, alarms, a frozen device heartbeat). It records every setpoint it receives (JSON lines
with --record FILE, and over the control socket) so a test can check what reached the "robot".

The Modbus server is written here rather than taken from pymodbus because fault injection has to act on
the wire bytes (drop/delay/corrupt a response); the client side is the real pymodbus client.

Control socket (--control HOST:PORT, one JSON object per line, one reply line each):
  {"cmd": "state"}                      -> joint angles, enabled, alarm, counters
  {"cmd": "record"}                     -> {"setpoints": [...every setpoint...], "events": [...all events...]}
  {"cmd": "inject", "fault": F, ...}    -> F in drop|corrupt|delay|exception|alarm|freeze_heartbeat|
                                           silence|arm_nan|wrong_unit (the reply from another unit id, with
                                           a valid CRC); count (default 1), delay_s, code
                                           (arm_nan: the arm model's state turns NaN at the next tick, which
                                           the device answers with a servo alarm, as any model failure)
  {"cmd": "clear"}                      -> clears pending injected faults (not an alarm: that takes alarm_reset)
"""
from __future__ import annotations

import argparse
import json
import signal
import socket
import socketserver
import struct
import sys
import threading
import time
from pathlib import Path

from aliquot_delta_driver.arm_model import ARM_MODELS, ArmModelFault, make_arm, poison, step_checked
from aliquot_delta_driver.register_map import RegisterMap, load_register_map

ALARM_LIMITS = 1
ALARM_WATCHDOG = 2
ALARM_SERVO = 3

EXC_ILLEGAL_FUNCTION = 1
EXC_ILLEGAL_ADDRESS = 2
EXC_ILLEGAL_VALUE = 3
EXC_DEVICE_FAILURE = 4


def crc16(data: bytes) -> int:
    """Modbus RTU CRC-16 (poly 0xA001, init 0xFFFF); transmitted low byte first."""
    crc = 0xFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return crc


def rtu_frame(unit: int, pdu: bytes) -> bytes:
    """An RTU ADU: unit id + PDU + CRC (low byte first)."""
    body = bytes([unit]) + pdu
    return body + struct.pack("<H", crc16(body))


def rtu_request_length(buf: bytes) -> int | None:
    """Length of the RTU request frame at the start of buf, or None if more bytes are needed to tell."""
    if len(buf) < 2:
        return None
    fc = buf[1]
    if fc in (1, 2, 3, 4, 5, 6):
        return 8
    if fc in (15, 16):
        return None if len(buf) < 7 else 9 + buf[6]
    if fc == 23:
        return None if len(buf) < 11 else 13 + buf[10]
    return 4  # unknown function: unit + fc + crc; answered with an exception if the CRC holds


class DeltaDevice:
    """The emulated controller: register tables, servo model, alarms, watchdog, fault queue and record."""

    def __init__(self, rm: RegisterMap, *, joint_limits: tuple[float, float] | None = None,
                 record_path: str | None = None, arm_model: str = "kinematic", initial_theta=None,
                 delta_geometry=None, cell=None, max_speed_rad_s: float | None = None,
                 max_accel_rad_s2: float | None = None):
        """arm_model: kinematic | dynamic (needs `cell`, a CellConfig; default the checkout's cell.yaml).
        max_speed_rad_s / max_accel_rad_s2 override the map's device limits of the servo profile."""
        if arm_model not in ARM_MODELS:
            raise ValueError(f"arm_model must be one of {ARM_MODELS}, got {arm_model!r}")
        if arm_model == "dynamic" and cell is None:
            from aliquot_planner.config import load_cell_config

            cell = load_cell_config()
            delta_geometry = delta_geometry or cell.delta
        self.rm = rm
        dev = rm.device
        jmin, jmax = joint_limits if joint_limits is not None else (dev.joint_min_rad, dev.joint_max_rad)
        if jmin is None or jmax is None:
            raise ValueError("joint limits: give joint_limits (from cell.yaml) or device.joint_*_rad in the map")
        if delta_geometry is None and initial_theta is None and dev.initial_theta_rad is None:
            from aliquot_planner.config import load_cell_config

            delta_geometry = load_cell_config().delta
        q0 = dev.initial_theta(delta_geometry) if initial_theta is None else tuple(float(v) for v in initial_theta)
        vmax = float(max_speed_rad_s or dev.max_speed_rad_s)
        amax = float(max_accel_rad_s2 or dev.max_accel_rad_s2)
        if not (vmax > 0 and amax > 0):
            raise ValueError(f"servo limits must be > 0 (speed {vmax} rad/s, accel {amax} rad/s²)")
        self.arm_model = arm_model

        def new_arm(q):
            return make_arm(arm_model, q, max_speed=vmax, max_accel=amax, joint_min=jmin, joint_max=jmax, cell=cell)
        self._new_arm = new_arm
        self.arm = new_arm(q0)
        self.unit = rm.link.unit_id
        self.lock = threading.RLock()
        spans = {t: rm.table_span(t) for t in ("holding", "input")}
        self.tables = {t: [0] * (s + n) for t, (s, n) in spans.items()}
        self._writable = {a for p in rm.points.values() if p.table == "holding" and p.writable
                          for a in range(p.address, p.address + p.count)}
        self._readable = {t: {a for p in rm.points.values() if p.table == t for a in range(p.address, p.address + p.count)}
                          for t in ("holding", "input")}
        self.enabled = False
        self.alarm = 0
        self.seq_ack = 0
        self.dev_heartbeat = 0
        self.heartbeat_frozen = False
        self._poison_arm = False
        self._last_hb = None
        self._last_hb_change = time.monotonic()
        self.faults: list[dict] = []
        self.frames = 0
        self.setpoints: list[dict] = []
        self.events: list[dict] = []
        self._record_file = open(record_path, "a", buffering=1) if record_path else None  # noqa: SIM115
        self._t_last = time.monotonic()
        self._t_last_wall = time.time()  # wall time [s] of the last servo tick (≈ the instant `actual` refers to)
        self._step_acc = 0.0              # time [s] not yet integrated (less than one servo period)
        self.model_steps = 0              # servo periods integrated so far (the model's clock)
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._servers: list = []
        self._write_point("servo_enable" if "servo_enable" in rm.points else rm.roles["enable"], 0)
        self._refresh_inputs()

    # ----------------------------------------------------------------------------------------- registers
    def _write_point(self, name: str, value: float) -> None:
        p = self.rm.points[name]
        for i, r in enumerate(p.encode(value)):
            self.tables[p.table][p.address + i] = r

    def _read_point(self, name: str) -> float:
        p = self.rm.points[name]
        return p.decode(self.tables[p.table][p.address:p.address + p.count])

    def _refresh_inputs(self) -> None:
        """Copy the model state into the input registers (status bits, alarm, actuals, acks, heartbeat)."""
        rm = self.rm
        bits = {"status_ready": self.alarm == 0, "status_enabled": self.enabled, "status_moving": self.arm.moving,
                "status_in_position": self.arm.in_position, "status_alarm": self.alarm != 0}
        words: dict[int, int] = {}
        for role, val in bits.items():
            if role not in rm.roles:
                continue
            p = rm.role(role)
            words.setdefault(p.address, 0)
            if val:
                words[p.address] |= 1 << (p.bit or 0)
        for addr, w in words.items():
            self.tables["input"][addr] = w
        self._write_point(rm.roles["alarm_code"], self.alarm)
        for name, th in zip(rm.roles["actuals"], self.arm.theta, strict=True):
            self._write_point(name, float(th))
        self._write_point(rm.roles["start_ack"], self.seq_ack)
        self._write_point(rm.roles["device_heartbeat"], self.dev_heartbeat)

    def _raise_alarm(self, code: int, why: str) -> None:
        if self.alarm == 0:
            self.alarm = code
            self._log({"event": "alarm", "code": code, "reason": why})
        self.enabled = False
        self._write_point(self.rm.roles["enable"], 0)
        self.arm.stop_now()

    def _log(self, rec: dict) -> None:
        rec = {"t": time.time(), **rec}
        self.events.append(rec)
        if rec.get("event") == "setpoint":
            self.setpoints.append(rec)
        if self._record_file is not None:
            self._record_file.write(json.dumps(rec) + "\n")

    def _on_write(self, start: int, regs: list[int]) -> None:
        """Apply a write of holding registers start.. and run the device logic of the touched roles."""
        rm = self.rm
        touched = {p.name for p in rm.points.values() if p.table == "holding"
                   and p.address < start + len(regs) and p.address + p.count > start}
        old_seq = self._read_point(rm.roles["start"])
        for i, r in enumerate(regs):
            self.tables["holding"][start + i] = r & 0xFFFF
        if rm.roles["alarm_reset"] in touched and self._read_point(rm.roles["alarm_reset"]) == 1:
            self._write_point(rm.roles["alarm_reset"], 0)
            if self.alarm:
                self._log({"event": "alarm_reset", "code": self.alarm})
            self.alarm = 0
        if rm.roles["enable"] in touched:
            want = self._read_point(rm.roles["enable"]) == 1
            if want and self.alarm:
                self._write_point(rm.roles["enable"], 0)
            else:
                if want and not self.enabled:
                    self._last_hb_change = time.monotonic()
                    self.arm.stop_now()
                if want != self.enabled:
                    self._log({"event": "servo_on" if want else "servo_off",
                               "actual": [float(v) for v in self.arm.theta]})
                self.enabled = want
                if not want:
                    self.arm.stop_now()
        if rm.roles["stop"] in touched and self._read_point(rm.roles["stop"]) == 1:
            self._write_point(rm.roles["stop"], 0)
            self.arm.hold()
            self._log({"event": "quick_stop", "actual": [float(v) for v in self.arm.theta]})
        if rm.roles["heartbeat"] in touched:
            hb = self._read_point(rm.roles["heartbeat"])
            if hb != self._last_hb:
                self._last_hb = hb
                self._last_hb_change = time.monotonic()
        seq = self._read_point(rm.roles["start"])
        targets_touched = touched & set(rm.roles["targets"])
        if rm.roles["start"] in touched and seq != old_seq:
            q = [self._read_point(n) for n in rm.roles["targets"]]
            rec = {"event": "setpoint", "seq": int(seq), "theta": q, "enabled": self.enabled,
                   "actual": [float(v) for v in self.arm.theta], "actual_t": self._t_last_wall,
                   "model_step": self.model_steps}
            if not self.enabled:
                rec["accepted"], rec["reason"] = False, "servo off"
            elif not self.arm.in_limits(q):
                rec["accepted"], rec["reason"] = False, "outside the joint limits"
                self._raise_alarm(ALARM_LIMITS, f"setpoint {q} outside the joint limits")
            else:
                rec["accepted"] = True
                self.arm.set_target(q)
                self.seq_ack = int(seq)
            self._log(rec)
        elif targets_touched:
            self._log({"event": "targets_written", "theta": [self._read_point(n) for n in rm.roles["targets"]]})
        self._refresh_inputs()

    # ----------------------------------------------------------------------------------------- protocol
    def handle_pdu(self, pdu: bytes) -> bytes:
        """Response PDU for a request PDU (exceptions as fc|0x80 + code)."""
        if not pdu:
            return bytes([0x80, EXC_ILLEGAL_FUNCTION])
        fc = pdu[0]
        with self.lock:
            self.frames += 1
            fault = self._take_fault("exception")
            if fault is not None:
                return bytes([fc | 0x80, int(fault.get("code", 4))])
            try:
                if fc in (3, 4):
                    start, count = struct.unpack(">HH", pdu[1:5])
                    table = "holding" if fc == 3 else "input"
                    if not 1 <= count <= 125:
                        return bytes([fc | 0x80, EXC_ILLEGAL_VALUE])
                    if any(a not in self._readable[table] for a in range(start, start + count)):
                        return bytes([fc | 0x80, EXC_ILLEGAL_ADDRESS])
                    regs = self.tables[table][start:start + count]
                    return bytes([fc, 2 * count]) + struct.pack(f">{count}H", *regs)
                if fc == 6:
                    addr, val = struct.unpack(">HH", pdu[1:5])
                    if addr not in self._writable:
                        return bytes([fc | 0x80, EXC_ILLEGAL_ADDRESS])
                    self._on_write(addr, [val])
                    return pdu[:5]
                if fc == 16:
                    start, count, nbytes = struct.unpack(">HHB", pdu[1:6])
                    if not 1 <= count <= 123 or nbytes != 2 * count or len(pdu) < 6 + nbytes:
                        return bytes([fc | 0x80, EXC_ILLEGAL_VALUE])
                    if any(a not in self._writable for a in range(start, start + count)):
                        return bytes([fc | 0x80, EXC_ILLEGAL_ADDRESS])
                    regs = list(struct.unpack(f">{count}H", pdu[6:6 + nbytes]))
                    self._on_write(start, regs)
                    return bytes([fc]) + struct.pack(">HH", start, count)
            except struct.error:
                return bytes([fc | 0x80, EXC_ILLEGAL_VALUE])
            except Exception as exc:  # noqa: BLE001 - a device answers (device failure + alarm), never hangs up
                self._raise_alarm(ALARM_SERVO, f"request failed in the device: {exc!r}")
                try:
                    self._refresh_inputs()
                except Exception:  # noqa: BLE001 - the next tick refreshes them
                    pass
                return bytes([fc | 0x80, EXC_DEVICE_FAILURE])
            return bytes([fc | 0x80, EXC_ILLEGAL_FUNCTION])

    def _take_fault(self, kind: str) -> dict | None:
        """Pop one pending injected fault of this kind (each has a remaining count)."""
        for f in self.faults:
            if f["fault"] == kind and f.get("count", 1) > 0:
                f["count"] = f.get("count", 1) - 1
                if f["count"] <= 0:
                    self.faults.remove(f)
                return f
        return None

    def wire_fault(self) -> dict | None:
        """The frame-level fault to apply to the next response: silence (no answer, never ends), drop,
        delay, corrupt or wrong_unit."""
        with self.lock:
            if any(f["fault"] == "silence" for f in self.faults):
                return {"fault": "drop"}
            for kind in ("drop", "delay", "corrupt", "wrong_unit"):
                f = self._take_fault(kind)
                if f is not None:
                    return f
        return None

    # ----------------------------------------------------------------------------------------- model
    def tick(self) -> None:
        """Advance the servo model to now, run the heartbeat watchdog and refresh the inputs.

        The model integrates in fixed steps of the servo period 1/tick_hz whatever the thread's scheduling
        (a late tick catches up in whole periods, at most 0.05 s), like a drive's servo cycle: a loaded
        machine does not change the arm's response, and model_steps is the model's exact clock."""
        now = time.monotonic()
        with self.lock:
            dt, self._t_last = now - self._t_last, now
            self._t_last_wall = time.time()
            if self.enabled:
                good = self.arm.theta.copy()
                period = 1.0 / self.rm.device.tick_hz
                self._step_acc = min(self._step_acc + dt, 0.05)
                n = int(self._step_acc / period + 1e-9)
                self._step_acc -= n * period
                try:
                    for _ in range(n):
                        if self._poison_arm:   # poisoned only right before a step, which then detects it:
                            self._poison_arm = False   # a NaN state must never outlive this lock
                            poison(self.arm)
                        step_checked(self.arm, period)
                        self.model_steps += 1
                except ArmModelFault as exc:
                    # The model cannot go on (DynamicsFault, NaN): servo alarm, arm held at the last good pose.
                    self.arm = self._new_arm(good)
                    self._raise_alarm(ALARM_SERVO, f"arm model fault: {exc}")
                if self.enabled and now - self._last_hb_change > self.rm.device.watchdog_s:
                    self._raise_alarm(ALARM_WATCHDOG, "driver heartbeat lost")
            if not self.heartbeat_frozen:
                self.dev_heartbeat = (self.dev_heartbeat + 1) & 0xFFFF
            self._refresh_inputs()

    def inject(self, spec: dict) -> dict:
        """Queue a fault (see the module docstring); alarms and heartbeat freezes act at once."""
        kind = spec.get("fault")
        with self.lock:
            if kind == "alarm":
                self._raise_alarm(int(spec.get("code", ALARM_SERVO)), "injected alarm")
            elif kind == "freeze_heartbeat":
                self.heartbeat_frozen = bool(spec.get("on", True))
            elif kind == "arm_nan":
                self._poison_arm = True
            elif kind in ("drop", "corrupt", "delay", "exception", "silence", "wrong_unit"):
                self.faults.append({"fault": kind, "count": int(spec.get("count", 1)),
                                    "delay_s": float(spec.get("delay_s", 0.3)), "code": int(spec.get("code", 4))})
            else:
                return {"ok": False, "error": f"unknown fault {kind!r}"}
        return {"ok": True}

    def clear(self) -> None:
        with self.lock:
            self.faults.clear()
            self.heartbeat_frozen = False

    def state(self) -> dict:
        with self.lock:
            return {"theta": [float(v) for v in self.arm.theta], "setpoint": [float(v) for v in self.arm.setpoint],
                    "arm_model": self.arm_model, "enabled": self.enabled, "alarm": self.alarm, "frames": self.frames,
                    "setpoints": len(self.setpoints), "seq_ack": self.seq_ack, "moving": self.arm.moving}

    # ----------------------------------------------------------------------------------------- servers
    def _spawn(self, fn, name: str) -> None:
        t = threading.Thread(target=fn, name=name, daemon=True)
        t.start()
        self._threads.append(t)

    def start(self) -> None:
        """Start the servo tick thread."""
        period = 1.0 / self.rm.device.tick_hz

        def run():
            nxt = time.monotonic()
            while not self._stop.is_set():
                try:
                    self.tick()
                except Exception as exc:  # noqa: BLE001 - the device must keep answering (with an alarm)
                    with self.lock:
                        self.enabled = False
                        if self.alarm == 0:
                            self.alarm = ALARM_SERVO
                            self._log({"event": "alarm", "code": ALARM_SERVO, "reason": f"servo tick failed: {exc!r}"})
                nxt += period
                delay = nxt - time.monotonic()
                if delay < -0.1:
                    nxt = time.monotonic()
                self._stop.wait(max(delay, 0.0))
        self._spawn(run, "delta-emulator-tick")

    def serve_tcp(self, host: str = "127.0.0.1", port: int = 0) -> int:
        """Serve Modbus TCP (MBAP framing); returns the bound port."""
        dev = self

        class Handler(socketserver.BaseRequestHandler):
            def handle(self):
                sock = self.request
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                buf = b""
                while not dev._stop.is_set():
                    try:
                        chunk = sock.recv(512)
                    except OSError:
                        return
                    if not chunk:
                        return
                    buf += chunk
                    while len(buf) >= 7:
                        tid, pid, length, unit = struct.unpack(">HHHB", buf[:7])
                        if len(buf) < 6 + length:
                            break
                        pdu, buf = buf[7:6 + length], buf[6 + length:]
                        if unit != dev.unit:
                            continue  # a bus device that is not addressed stays silent
                        resp = dev.handle_pdu(pdu)
                        fault = dev.wire_fault()
                        if fault and fault["fault"] == "drop":
                            continue
                        if fault and fault["fault"] == "delay":
                            time.sleep(fault["delay_s"])
                        if fault and fault["fault"] == "corrupt":
                            tid ^= 0x5A5A  # TCP has no CRC: a garbled header is what the client can detect
                        if fault and fault["fault"] == "wrong_unit":
                            unit = (unit % 247) + 1  # another bus address answering
                        try:
                            sock.sendall(struct.pack(">HHHB", tid, pid, len(resp) + 1, unit) + resp)
                        except OSError:
                            return

        class Server(socketserver.ThreadingTCPServer):
            allow_reuse_address = True
            daemon_threads = True

        srv = Server((host, port), Handler)
        self._servers.append(srv)
        self._spawn(lambda: srv.serve_forever(poll_interval=0.05), "delta-emulator-tcp")
        return srv.server_address[1]

    def serve_serial(self, device: str, baudrate: int | None = None) -> None:
        """Serve Modbus RTU on a tty (a pty_pair end in tests, an RS-485 adapter otherwise)."""
        import serial  # pyserial

        link = self.rm.link
        ser = serial.Serial(device, baudrate=baudrate or link.baudrate, bytesize=link.bytesize,
                            parity=link.parity, stopbits=link.stopbits, timeout=0.002)
        self._servers.append(ser)
        char_s = link.char_bits / float(baudrate or link.baudrate)
        gap_s = max(3.5 * char_s, 0.02)  # a silence this long ends a partial frame

        def run():
            buf = b""
            last = time.monotonic()
            while not self._stop.is_set():
                try:
                    chunk = ser.read(max(1, ser.in_waiting))
                except Exception:  # closed at stop, or the tty went away
                    return
                now = time.monotonic()
                if chunk:
                    buf += chunk
                    last = now
                elif buf and now - last > gap_s:
                    buf = b""  # incomplete frame: discard, as a real device does after t3.5
                while buf:
                    n = rtu_request_length(buf)
                    if n is None or len(buf) < n:
                        break
                    frame, buf = buf[:n], buf[n:]
                    if struct.unpack("<H", frame[-2:])[0] != crc16(frame[:-2]):
                        buf = b""  # bad CRC: no answer; resynchronise on the next frame
                        break
                    if frame[0] != self.unit:
                        continue
                    resp = rtu_frame(self.unit, self.handle_pdu(frame[1:-2]))
                    fault = self.wire_fault()
                    if fault and fault["fault"] == "drop":
                        continue
                    if fault and fault["fault"] == "delay":
                        time.sleep(fault["delay_s"])
                    if fault and fault["fault"] == "corrupt":
                        resp = resp[:-1] + bytes([resp[-1] ^ 0xFF])
                    if fault and fault["fault"] == "wrong_unit":
                        resp = rtu_frame((self.unit % 247) + 1, resp[1:-2])  # valid CRC, another address
                    try:
                        ser.write(resp)
                    except Exception:
                        return
        self._spawn(run, "delta-emulator-rtu")

    def serve_control(self, host: str = "127.0.0.1", port: int = 0) -> int:
        """Serve the JSON-lines control/inspection socket; returns the bound port."""
        dev = self

        class Handler(socketserver.StreamRequestHandler):
            def handle(self):
                for line in self.rfile:
                    try:
                        req = json.loads(line)
                        cmd = req.get("cmd")
                        if cmd == "state":
                            rep = dev.state()
                        elif cmd == "record":
                            with dev.lock:
                                rep = {"setpoints": list(dev.setpoints), "events": list(dev.events)}
                        elif cmd == "inject":
                            rep = dev.inject(req)
                        elif cmd == "clear":
                            dev.clear()
                            rep = {"ok": True}
                        else:
                            rep = {"ok": False, "error": f"unknown cmd {cmd!r}"}
                    except (ValueError, AttributeError) as exc:
                        rep = {"ok": False, "error": str(exc)}
                    self.wfile.write((json.dumps(rep) + "\n").encode())

        class Server(socketserver.ThreadingTCPServer):
            allow_reuse_address = True
            daemon_threads = True

        srv = Server((host, port), Handler)
        self._servers.append(srv)
        self._spawn(lambda: srv.serve_forever(poll_interval=0.05), "delta-emulator-control")
        return srv.server_address[1]

    def close(self) -> None:
        """Stop every thread and server and close the record."""
        self._stop.set()
        for s in self._servers:
            try:
                if hasattr(s, "shutdown"):
                    s.shutdown()
                    s.server_close()
                else:
                    s.close()
            except Exception:
                pass
        for t in self._threads:
            t.join(timeout=2.0)
        if self._record_file is not None:
            self._record_file.close()
            self._record_file = None


class ControlClient:
    """Client of the emulator's control socket (tests and benchmarks)."""

    def __init__(self, host: str, port: int, timeout: float = 5.0):
        self.sock = socket.create_connection((host, port), timeout=timeout)
        self.rfile = self.sock.makefile("rb")

    def call(self, **req) -> dict:
        self.sock.sendall((json.dumps(req) + "\n").encode())
        return json.loads(self.rfile.readline())

    def close(self) -> None:
        self.rfile.close()
        self.sock.close()


def _hostport(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    return host or "127.0.0.1", int(port)


def main(argv: list[str] | None = None) -> int:
    """Console script: run the emulator until SIGINT/SIGTERM; prints one JSON 'ready' line with the ports."""
    ap = argparse.ArgumentParser(prog="delta_emulator", description=__doc__.splitlines()[0])
    ap.add_argument("--register-map", required=True, help="config/delta_modbus.yaml")
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--tcp", metavar="HOST:PORT", help="serve Modbus TCP (port 0 = any free port)")
    mode.add_argument("--serial", metavar="DEVICE", help="serve Modbus RTU on this tty")
    ap.add_argument("--baudrate", type=int, default=None, help="RTU baud rate (default: the map's)")
    ap.add_argument("--control", metavar="HOST:PORT", default=None, help="JSON-lines control socket")
    ap.add_argument("--record", metavar="FILE", default=None, help="append every setpoint as JSON lines")
    ap.add_argument("--arm-model", choices=ARM_MODELS, default="kinematic",
                    help="kinematic: ideal limited servos; dynamic: aliquot_planner.dynamics (PID, drives, "
                         "rigid body), the measured angles carry the tracking error")
    ap.add_argument("--max-speed", type=float, default=None, metavar="RAD_S",
                    help="servo profile speed limit [rad/s] (default: the map's device.max_speed_rad_s)")
    ap.add_argument("--max-accel", type=float, default=None, metavar="RAD_S2",
                    help="servo profile acceleration limit [rad/s²] (default: the map's device.max_accel_rad_s2)")
    ap.add_argument("--initial-theta", default=None, metavar="T1,T2,T3",
                    help="power-on joint angles [rad] (default: the map's device.initial_theta_rad)")
    ap.add_argument("--cell-config", default=None, help="cell.yaml for the joint limits (default: the checkout's)")
    args = ap.parse_args(argv)
    try:
        from aliquot_planner.config import load_cell_config

        rm = load_register_map(Path(args.register_map))
        cell = load_cell_config(args.cell_config)
        g = cell.delta
        limits = None
        if rm.device.joint_min_rad is None or rm.device.joint_max_rad is None:
            limits = (g.joint_min, g.joint_max)
        q0 = [float(v) for v in args.initial_theta.split(",")] if args.initial_theta else None
        if q0 is not None and len(q0) != 3:
            raise ValueError("--initial-theta needs 3 comma-separated angles")
        dev = DeltaDevice(rm, joint_limits=limits, record_path=args.record, arm_model=args.arm_model,
                          initial_theta=q0, delta_geometry=g, cell=cell, max_speed_rad_s=args.max_speed,
                          max_accel_rad_s2=args.max_accel)
    except Exception as exc:
        print(f"delta_emulator: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    ready: dict = {"ready": True, "arm_model": dev.arm_model}
    try:
        dev.start()
        if args.tcp:
            ready["tcp_port"] = dev.serve_tcp(*_hostport(args.tcp))
        else:
            dev.serve_serial(args.serial, args.baudrate)
            ready["serial"] = args.serial
        if args.control:
            ready["control_port"] = dev.serve_control(*_hostport(args.control))
        print(json.dumps(ready), flush=True)
        while not stop.is_set():
            stop.wait(0.2)
    finally:
        dev.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
