"""The delta driver's preflight checks (entry point aliquot.preflight: delta_driver), before the real cell moves.

The register map must be free of placeholders (or explicitly accepted), and for RTU the serial device must
exist, be a tty and be readable and writable by this user: each of those said apart, with what to do.
"""
from __future__ import annotations

import errno
import os
import stat
import termios

from aliquot_delta_driver.register_map import RegisterMapError, check_placeholders, load_register_map
from aliquot_planner.preflight import FAIL, OK, WARN, Check, Settings

MISSING, NOT_A_TTY, NO_PERMISSION, READY = "missing", "not a tty", "no permission", "ready"


def serial_device(path: str) -> tuple[str, str]:
    """(verdict, detail) of a serial device path: missing | not a tty | no permission | ready."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return MISSING, f"{path} does not exist"
    except PermissionError as exc:
        return NO_PERMISSION, f"{path}: {exc.strerror}"
    if not stat.S_ISCHR(st.st_mode):
        return NOT_A_TTY, f"{path} is not a character device"
    try:
        fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    except PermissionError:
        return NO_PERMISSION, f"{path} cannot be opened for reading and writing by this user"
    except OSError as exc:
        return MISSING, f"{path} cannot be opened: {exc.strerror}"
    try:
        termios.tcgetattr(fd)
    except termios.error as exc:
        if exc.args and exc.args[0] == errno.ENOTTY:
            return NOT_A_TTY, f"{path} is a character device but not a terminal (no serial line settings)"
        return NOT_A_TTY, f"{path}: {exc}"
    finally:
        os.close(fd)
    return READY, f"{path} is a tty, readable and writable"


HINTS = {
    MISSING: "plug in the USB-RS485 adapter and set serial_port in config/hardware/delta_driver.yaml to its "
             "path (`ls -l /dev/serial/by-id/` names it by its serial number, stable across reboots)",
    NOT_A_TTY: "serial_port must name the RS-485 adapter's tty (e.g. /dev/ttyUSB0), not a file or /dev/null",
    NO_PERMISSION: "add the user to the device's group (`sudo usermod -aG dialout $USER`, then log in again)",
}


def checks(s: Settings) -> list[Check]:
    """Register map and serial device of the delta driver as config/hardware starts it."""
    p = s.params.get("delta_driver", {})
    out: list[Check] = []
    backend = str(p.get("backend", "sim"))
    if backend != "modbus":
        out.append(Check("delta backend", FAIL, f"backend is {backend!r}: the real delta needs 'modbus'",
                         "set backend: modbus in config/hardware/delta_driver.yaml"))
    try:
        rm = load_register_map(s.resolve(p["register_map"]) if p.get("register_map") else
                               s.config_dir / "delta_modbus.yaml")
    except RegisterMapError as exc:
        return out + [Check("delta register map", FAIL, str(exc))]
    accept = bool(p.get("accept_placeholder_register_map", False))
    try:
        warn = check_placeholders(rm, "modbus", accept)
        out.append(Check("delta register map", WARN if warn else OK, warn or f"{rm.path}: no placeholder left",
                         "only the device emulator may run on placeholders" if warn else ""))
    except RegisterMapError as exc:
        out.append(Check("delta register map", FAIL, str(exc)))
    transport = str(p.get("transport") or rm.link.transport)
    unit = rm.link.unit_id
    if transport == "rtu":
        port = str(p.get("serial_port") or rm.link.serial_port)
        baud = int(p.get("baudrate") or rm.link.baudrate)
        verdict, detail = serial_device(port)
        out.append(Check("delta serial device", OK if verdict == READY else FAIL,
                         f"{detail} (RTU {baud} Bd, {rm.link.bytesize}{rm.link.parity}{rm.link.stopbits}, unit {unit})",
                         HINTS.get(verdict, "")))
    else:
        host = str(p.get("tcp_host") or rm.link.host)
        out.append(Check("delta Modbus TCP", WARN, f"TCP gateway {host}:{int(p.get('tcp_port') or rm.link.tcp_port)} "
                         f"unit {unit}: not probed (the driver reports the link when it configures)"))
    return out
