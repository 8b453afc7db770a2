"""Regenerate the README's picture of the operator panel: a short run of the simulated cell (both drivers on
their sim backends, coordinator, simulated vision, sequencer on the demo's layout, contact monitor, robot
markers, panel) and a headless-Chromium screenshot in mid-cycle.

    source scripts/env.sh && python scripts/panel_screenshot.py docs/images/operator_panel.png [--after 40]
"""
from __future__ import annotations

import argparse
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

from aliquot_msgs_py.testing import Processes, ros_env
from aliquot_planner.config import repo_root
from aliquot_planner.demo import coordinator_overrides, write_sequencer_params
from aliquot_planner.hmi.testing import demo_cell_config, start_sim_drivers
from aliquot_planner.zones.testing import ensure_artifact

ROOT = repo_root()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path)
    ap.add_argument("--after", type=float, default=45.0, help="seconds of running before the picture")
    ap.add_argument("--strategy", default="motion")
    ap.add_argument("--delay", type=float, default=4.0)
    args = ap.parse_args()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    zones = ensure_artifact(ROOT / "build" / "zones", ROOT / "config" / "cell.yaml")
    tmp = Path(tempfile.mkdtemp(prefix="panel_shot_"))
    cell_cfg = demo_cell_config()
    seq_params = write_sequencer_params(tmp / "sequencer.yaml", {"delta_return_home": False})
    import yaml

    sp = yaml.safe_load(seq_params.read_text())["sequencer"]["ros__parameters"]
    ns = ["--ros-args", "-r", "__ns:=/aliquot"]
    with Processes() as procs:
        start_sim_drivers(procs, tmp, zones, aubo=("max_joint_speed_rad_s:=2.5", "max_joint_accel_rad_s2:=12.0"))
        procs.start(["coordinator", *ns, "--params-file", str(ROOT / "config" / "coordinator.yaml"),
                     *[x for o in coordinator_overrides(args.strategy, args.delay, 1.0, cell_cfg) for x in ("-p", o)]],
                    env=ros_env(), log=tmp / "coordinator.log")
        procs.start(["sim_vision", *ns, "--params-file", str(ROOT / "config" / "sim_vision.yaml"),
                     "-p", f"cell_config:={cell_cfg}", "-p", f"gripper_offset_m:={sp['gripper_offset_m']}",
                     "-p", f"grip_below_mouth_m:={sp['grip_below_mouth_m']}"], env=ros_env(), log=tmp / "vision.log")
        procs.start(["contact_monitor", *ns, "--params-file", str(ROOT / "config" / "contact_monitor.yaml"),
                     "-p", f"cell_config:={cell_cfg}", "-p", f"zones_dir:={zones}"], env=ros_env(),
                    log=tmp / "contact.log")
        procs.start(["sequencer", *ns, "--params-file", str(seq_params), "-p", f"zones_dir:={zones}",
                     "-p", f"cell_config:={cell_cfg}", "-p", f"params_file:={seq_params}",
                     "-p", f"strategy:={args.strategy}", "-p", f"delay_s:={args.delay}", "-p", "cycles:=4",
                     "-p", "aubo_joint_speed_rad_s:=2.5", "-p", "aubo_joint_accel_rad_s2:=12.0"],
                    env=ros_env(), log=tmp / "sequencer.log")
        procs.start(["operator_panel", *ns, "--params-file", str(ROOT / "config" / "operator_panel.yaml"),
                     "-p", "port:=0", "-p", f"zones_dir:={zones}", "-p", f"cell_config:={cell_cfg}"],
                    env=ros_env(), log=tmp / "panel.log")
        url = None
        for _ in range(200):
            m = re.search(r"operator panel on (\S+)", (tmp / "panel.log").read_text()
                          if (tmp / "panel.log").exists() else "")
            if m:
                url = m.group(1)
                break
            time.sleep(0.2)
        if url is None:
            print(f"the panel did not start; logs in {tmp}", file=sys.stderr)
            return 1
        opts = webdriver.ChromeOptions()
        opts.binary_location = shutil.which("chromium")
        for f in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--window-size=1400,1060", f"--user-data-dir={tmp / 'profile'}"):
            opts.add_argument(f)
        drv = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=opts)
        try:
            drv.get(url)
            time.sleep(3.0)
            drv.find_element("id", "btn-enable").click()  # the operator arms both robots; the run starts
            time.sleep(3.0)
            drv.find_element("id", "btn-start").click()
            time.sleep(args.after)
            args.out.parent.mkdir(parents=True, exist_ok=True)
            drv.save_screenshot(str(args.out))
        finally:
            drv.quit()
    print(f"wrote {args.out} (logs in {tmp})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
