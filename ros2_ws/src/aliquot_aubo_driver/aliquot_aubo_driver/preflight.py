"""The AUBO driver's preflight checks (entry point aliquot.preflight: aubo_driver), before the real cell moves.

The controller must answer at its address (TCP connect, then SystemInfo.getInterfaceVersionCode within the
accepted range) and, with login on, both environment variables the config names must be set. The values
are never printed or sent here: the driver logs in when it configures.
"""
from __future__ import annotations

import os

from aliquot_aubo_driver.arcs_client import ArcsClient, ArcsError, version_text
from aliquot_planner.preflight import FAIL, OK, WARN, Check, Settings


def controller(host: str, port: int, framing: str, timeout_s: float, lo: int, hi: int) -> Check:
    """Does the controller answer, and with an interface version the driver accepts?"""
    c = ArcsClient(host, port, framing=framing, timeout_s=timeout_s, connect_timeout_s=max(timeout_s, 1.0))
    try:
        c.connect()
        code = c.check_version(lo, hi)
    except ArcsError as exc:
        return Check("AUBO controller", FAIL, f"{host}:{port} does not answer as an ARCS controller: {exc}",
                     "power the controller, check the cable and host/port in config/hardware/aubo_driver.yaml "
                     "(`ping` the host; the ARCS interface listens on TCP 30004)")
    finally:
        c.close()
    return Check("AUBO controller", OK, f"{host}:{port} answers, interface {version_text(code)} ({code})")


def login(p: dict) -> Check:
    """With login on, are the user and secret environment variables set (non-empty)?"""
    if not bool(p.get("login", True)):
        return Check("AUBO login", WARN, "login is off: the controller must accept clients without a login")
    if str(p.get("framing", "sof")) != "sof":
        return Check("AUBO login", FAIL, "login needs framing sof", "set framing: sof")
    names = [str(p.get("user_env", "AUBO_USER")), str(p.get("secret_env", "AUBO_PASSWORD"))]
    unset = [n for n in names if not os.environ.get(n)]
    if unset:
        return Check("AUBO login", FAIL, f"environment variable(s) {', '.join(unset)} not set",
                     f"export {' and '.join(unset)} in the shell that starts aubo_driver (never in a config file)")
    return Check("AUBO login", OK, f"{names[0]} and {names[1]} are set")


def checks(s: Settings) -> list[Check]:
    """Backend, controller and login of the AUBO driver as config/hardware starts it."""
    p = s.params.get("aubo_driver", {})
    out: list[Check] = []
    backend = str(p.get("backend", "sim"))
    if backend not in ("arcs", "pyaubo_sdk"):
        out.append(Check("AUBO backend", FAIL, f"backend is {backend!r}: the real arm needs 'arcs' or 'pyaubo_sdk'",
                         "set backend: arcs in config/hardware/aubo_driver.yaml"))
    out.append(controller(str(p.get("host", "127.0.0.1")), int(p.get("port", 30004)), str(p.get("framing", "sof")),
                          float(p.get("rpc_timeout_s", 0.5)), int(p.get("min_interface_version", 0)),
                          int(p.get("max_interface_version", 999999))))
    out.append(login(p))
    return out
