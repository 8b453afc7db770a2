"""The operator panel in a real headless browser (Debian's Chromium through chromium-driver) against the real
nodes over Fast DDS: both drivers (sim backends) and the operator_panel node as processes.

The page loads and shows both drivers; a change of state (the Enable button arms both drivers) is on the page
within a second of the driver publishing it (the page's own record of when it showed each change, against
the status stamp); STOP stops both robots mid-motion; a button whose service is missing says so.
Skipped, with the reason, where chromium or chromedriver is not installed (`make test` says so too)."""
from __future__ import annotations

import re
import shutil
import time

import numpy as np
import pytest

from aliquot_msgs_py.testing import Processes, ros_env
from aliquot_planner.hmi.commands import CellCommands
from aliquot_planner.hmi.testing import SLOW_MOVE, Probe, start_sim_drivers

pytestmark = pytest.mark.ros
ROBOTS = ("delta", "aubo")
CHROMIUM, CHROMEDRIVER = shutil.which("chromium"), shutil.which("chromedriver")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--window-size=1400,1000")


def browser(profile_dir):
    """Headless Chromium with a fresh profile (the machine has no network: nothing may be fetched)."""
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        pytest.skip("selenium is not installed: the operator panel's browser test is skipped")
    if not (CHROMIUM and CHROMEDRIVER):
        pytest.skip("no chromium/chromedriver on PATH (apt-get install chromium chromium-driver): "
                    "the operator panel's browser test is skipped")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for f in (*FLAGS, f"--user-data-dir={profile_dir}"):
        opts.add_argument(f)
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)


def _panel_url(log, timeout_s=40.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        m = re.search(r"operator panel on (http://127\.0\.0\.1:\d+/)", log.read_text() if log.exists() else "")
        if m:
            return m.group(1)
        time.sleep(0.2)
    raise AssertionError(f"the panel did not start:\n{log.read_text() if log.exists() else ''}")


def test_panel_in_a_browser(tmp_path, zones_dir):
    if not (CHROMIUM and CHROMEDRIVER):
        pytest.skip("no chromium/chromedriver on PATH (apt-get install chromium chromium-driver): "
                    "the operator panel's browser test is skipped")
    with Processes() as procs:
        start_sim_drivers(procs, tmp_path, zones_dir)
        procs.start(["operator_panel", "--ros-args", "-r", "__ns:=/aliquot", "-p", "port:=0",
                     "-p", f"zones_dir:={zones_dir}"], env=ros_env(), log=tmp_path / "panel.log")
        probe = Probe()
        drv = None
        try:
            assert probe.until(lambda: all(probe.state(r) == "DISABLED" for r in ROBOTS), 40), \
                "\n".join(f.read_text()[-2000:] for f in tmp_path.glob("*.log"))
            url = _panel_url(tmp_path / "panel.log")
            drv = browser(tmp_path / "chromium-profile")
            drv.set_script_timeout(10)
            drv.get(url)
            assert "operator panel" in drv.title
            text = lambda i: drv.find_element("id", i).text  # noqa: E731

            def page(pred, timeout_s=20.0):
                end = time.monotonic() + timeout_s
                while time.monotonic() < end:
                    probe.spin(0.02)
                    if pred():
                        return True
                return pred()

            assert page(lambda: text("delta-state") == "DISABLED" and text("aubo-state") == "DISABLED"), \
                (text("delta-state"), text("aubo-state"))
            assert text("link") == "live"
            # the views: both robots' links (13 + 8 + the gripper) and the zones of the artifact
            n_links = drv.execute_script("return window.panel.last.links.length")
            assert n_links == 13 + 8 + 1
            assert drv.execute_script("return Object.keys(window.panel.scene.zones).length") >= 1
            assert drv.execute_script("return window.panel.scene.error") == ""

            # a change: Enable arms both drivers; each status change is shown within a second of its stamp
            drv.find_element("id", "btn-enable").click()
            assert page(lambda: text("delta-state") == "IDLE" and text("aubo-state") == "IDLE"), \
                (text("delta-state"), text("aubo-state"), text("result"))
            assert page(lambda: text("result").startswith("enable: ok")), text("result")
            shown = drv.execute_script("return window.panel.changes")
            idle = {c["robot"]: c for c in shown if c["state"] == "IDLE"}
            assert set(idle) == set(ROBOTS), shown
            for r, c in idle.items():
                assert 0.0 <= c["shown_s"] - c["stamp_s"] < 1.0, (r, c)
            print("panel latency (status stamp -> shown) [s]:",
                  {r: round(c["shown_s"] - c["stamp_s"], 3) for r, c in idle.items()})

            # STOP stops both robots mid-motion
            out = CellCommands(probe.node).scenario("dosing")  # the robots apart: no separation question
            assert out.ok, out.message
            ok, why = probe.claim()  # the motions come from the probe: it holds control (where there is a lease)
            assert ok, why
            assert page(lambda: text("scenario").startswith("dosing")), text("scenario")
            q0 = {r: np.array(probe.status[r].joint_positions_rad) for r in ROBOTS}
            for r in ROBOTS:
                probe.move(r, SLOW_MOVE[r], 60.0)
            assert page(lambda: text("delta-state") == "MOVING" and text("aubo-state") == "MOVING"), \
                (text("delta-state"), text("aubo-state"), text("delta-last"), text("aubo-last"))
            drv.find_element("id", "btn-stop").click()
            assert probe.until(lambda: all(probe.state(r) == "IDLE" and probe.status[r].last_result == "stopped"
                                           for r in ROBOTS), 15), {r: probe.status[r] for r in ROBOTS}
            for r in ROBOTS:
                moved = np.abs(np.array(probe.status[r].joint_positions_rad) - q0[r]).max()
                assert moved < 0.95 * np.abs(SLOW_MOVE[r]).max(), (r, moved)
            assert page(lambda: text("result").startswith("stop: ok")), text("result")
            assert probe.release()[0]
            assert page(lambda: text("delta-state") == "IDLE" and text("delta-last").startswith("stopped"))
            assert page(lambda: text("aubo-state") == "IDLE" and text("aubo-last").startswith("stopped"))

            # a button whose service is not there (no sequencer runs): the page says so
            drv.find_element("id", "btn-start").click()
            assert page(lambda: "FAILED" in text("result") and "sequencer/start" in text("result"), 30), \
                text("result")
            drv.save_screenshot(str(tmp_path / "panel.png"))
        finally:
            if drv is not None:
                drv.quit()
            probe.close()
