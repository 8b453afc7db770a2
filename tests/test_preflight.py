"""`aliquot preflight`: each hardware problem said apart (serial device missing / not a tty / no permission,
placeholders, controller silent, login unset), and READY on a site that has everything (a pty, the AUBO
emulator, a map without placeholders); the delta driver refuses to configure on placeholders."""
from __future__ import annotations

import json
import os
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from aliquot_aubo_driver import preflight as aubo_pf
from aliquot_aubo_driver.testing import EmulatorProcess
from aliquot_delta_driver import preflight as delta_pf
from aliquot_msgs_py.pty_pair import PtyPair
from aliquot_msgs_py.testing import Processes, executable, ros_env
from aliquot_planner import preflight

ROOT = Path(__file__).resolve().parents[1]


def test_serial_device_missing_not_a_tty_ready(tmp_path):
    assert delta_pf.serial_device(str(tmp_path / "ttyUSB9"))[0] == delta_pf.MISSING
    assert delta_pf.serial_device("/dev/null")[0] == delta_pf.NOT_A_TTY        # writable, but no line
    f = tmp_path / "file"
    f.write_text("")
    assert delta_pf.serial_device(str(f))[0] == delta_pf.NOT_A_TTY
    with PtyPair() as pp:
        assert delta_pf.serial_device(pp.b) == (delta_pf.READY, f"{pp.b} is a tty, readable and writable")


def test_serial_device_no_permission(tmp_path):
    """A tty this user may not open: as root, checked in a forked child that became nobody; else chmod 000."""
    with PtyPair() as pp:
        if os.geteuid() != 0:
            os.chmod(pp.b, 0o000)
            assert delta_pf.serial_device(pp.b)[0] == delta_pf.NO_PERMISSION
            return
        os.chmod(pp.b, 0o600)
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: drop to nobody, check, report, exit without running any cleanup
            try:
                os.setgroups([])
                os.setgid(65534)
                os.setuid(65534)
                os.write(w, delta_pf.serial_device(pp.b)[0].encode())
            finally:
                os._exit(0)
        os.close(w)
        os.waitpid(pid, 0)
        verdict = os.read(r, 100).decode()
        os.close(r)
        assert verdict == delta_pf.NO_PERMISSION


def test_login_and_controller(monkeypatch):
    monkeypatch.delenv("PF_USER", raising=False)
    monkeypatch.delenv("PF_SECRET", raising=False)
    p = {"login": True, "framing": "sof", "user_env": "PF_USER", "secret_env": "PF_SECRET"}
    c = aubo_pf.login(p)
    assert c.level == preflight.FAIL and "PF_USER, PF_SECRET" in c.message
    monkeypatch.setenv("PF_USER", "lab")
    monkeypatch.setenv("PF_SECRET", "s3cret")
    c = aubo_pf.login(p)
    assert c.level == preflight.OK and "s3cret" not in c.message + c.hint
    assert aubo_pf.login({**p, "framing": "json"}).level == preflight.FAIL
    emu = EmulatorProcess().start()
    try:
        ok = aubo_pf.controller("127.0.0.1", emu.port, "sof", 0.5, 0, 999999)
        assert ok.level == preflight.OK and "interface" in ok.message
        old = aubo_pf.controller("127.0.0.1", emu.port, "sof", 0.5, 990000, 999999)
        assert old.level == preflight.FAIL and "outside the supported range" in old.message
    finally:
        emu.stop()
    silent = aubo_pf.controller("127.0.0.1", emu.port, "sof", 0.3, 0, 999999)   # nothing listens now
    assert silent.level == preflight.FAIL and "does not answer" in silent.message


def _cli(*args, env=None):
    r = subprocess.run([executable("aliquot"), "preflight", "--json", *args], capture_output=True, text=True,
                       timeout=300, env=env or os.environ.copy(), cwd=ROOT)
    return r.returncode, json.loads(r.stdout)


def _by_name(rep):
    return {c["name"]: c for c in rep["checks"]}


def test_default_config_says_what_is_missing(zones_dir):
    env = {k: v for k, v in os.environ.items() if k not in ("AUBO_USER", "AUBO_PASSWORD")}
    rc, rep = _cli(env=env)
    assert rc == 1 and not rep["ready"]
    c = _by_name(rep)
    assert c["delta register map"]["level"] == "FAIL" and "placeholder" in c["delta register map"]["message"]
    assert c["AUBO login"]["level"] == "FAIL" and "AUBO_USER" in c["AUBO login"]["message"]
    assert c["delta serial device"]["level"] in ("FAIL", "OK")   # OK only where a real /dev/ttyUSB0 exists
    assert any(n.startswith("zones artifact") and v["level"] == "OK" for n, v in c.items())
    assert all(v["level"] == "OK" for n, v in c.items() if n.startswith("layout")), c


def test_a_complete_site_is_ready(zones_dir, tmp_path):
    cfg = tmp_path / "config"
    cfg.mkdir()
    for f in ("cell.yaml", "delta_driver.yaml", "aubo_driver.yaml"):
        (cfg / f).write_text((ROOT / "config" / f).read_text())
    raw = yaml.safe_load((ROOT / "config/delta_modbus.yaml").read_text())
    for d in raw["points"].values():
        d["placeholder"] = False   # as after the GSK manual's addresses were entered
    (cfg / "delta_modbus.yaml").write_text(yaml.safe_dump(raw))
    emu = EmulatorProcess().start()
    with PtyPair() as pp:
        try:
            hw = cfg / "hardware"
            hw.mkdir()
            (hw / "delta_driver.yaml").write_text(yaml.safe_dump({"/**/delta_driver": {"ros__parameters": {
                "backend": "modbus", "transport": "rtu", "serial_port": pp.b, "baudrate": 115200, "unit_id": 1,
                "accept_placeholder_register_map": False, "zones_dir": str(zones_dir)}}}))
            (hw / "aubo_driver.yaml").write_text(yaml.safe_dump({"/**/aubo_driver": {"ros__parameters": {
                "backend": "arcs", "host": "127.0.0.1", "port": emu.port, "framing": "sof", "login": True,
                "user_env": "PF_USER", "secret_env": "PF_SECRET", "zones_dir": str(zones_dir),
                "cell_config": str(cfg / "cell.yaml")}}}))
            env = dict(os.environ, PF_USER="lab", PF_SECRET="token")
            rc, rep = _cli("--config", str(cfg), env=env)
        finally:
            emu.stop()
    assert rc == 0 and rep["ready"], json.dumps(rep, indent=1)
    assert all(c["level"] == "OK" for c in rep["checks"]), rep


@pytest.mark.ros
def test_delta_driver_refuses_placeholders_on_modbus(tmp_path):
    """No params file: the code default accept_placeholder_register_map=false; the map ships placeholders."""
    log = tmp_path / "delta.log"
    with Processes() as procs:
        proc = procs.start([executable("delta_driver"), "--ros-args", "-r", "__ns:=/aliquot", "-p", "backend:=modbus",
                            "-p", "autostart:=true", "-p", "transport:=tcp", "-p", "tcp_host:=127.0.0.1",
                            "-p", "tcp_port:=1"], env=ros_env(), log=log, cwd=ROOT)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and "configure failed" not in log.read_text(errors="replace"):
            time.sleep(0.1)
        text = log.read_text(errors="replace")
        assert proc.poll() is None
    assert "configure failed" in text and "placeholders" in text and "accept_placeholder_register_map" in text
    assert "cannot" not in text.split("configure failed", 1)[1].splitlines()[0]  # refused before any link
