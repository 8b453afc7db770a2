"""docs/ is the contract in the repository's own words: nothing points outside the repository, every topic
and service is documented under the name it resolves to, every link resolves, and the quick start's
example moves both robots of the emulated cell."""
from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from aliquot_aubo_driver.testing import EmulatorProcess
from aliquot_delta_driver.testing import start_emulator
from aliquot_msgs_py import names
from aliquot_msgs_py.testing import Processes, ros_env

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
#: Pointers to material a clone does not have (spelled in two parts so this file does not match itself).
OUTSIDE = ("../" + "shared", "/work/" + "shared", "shared/" + "reference", "PROTOCOLS" + ".md", "DESIGN" + ".md",
           "PROTOCOLS" + " §")


def tracked_text_files() -> list[Path]:
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout.split()
    files = []
    for rel in out:
        p = ROOT / rel
        if p.is_file() and p.suffix in (".py", ".md", ".yaml", ".yml", ".txt", ".xml", ".cfg", ".toml", ".sh", ""):
            files.append(p)
    return files


def test_nothing_points_outside_the_repository():
    hits = []
    for p in tracked_text_files():
        try:
            text = p.read_text(encoding="utf-8")
        except (UnicodeDecodeError, IsADirectoryError):
            continue
        for needle in OUTSIDE:
            for i, line in enumerate(text.splitlines(), 1):
                if needle in line:
                    hits.append(f"{p.relative_to(ROOT)}:{i}: {line.strip()[:100]}")
    assert not hits, "pointers outside the repository:\n" + "\n".join(hits)


def test_interfaces_are_written_as_they_resolve():
    bad = []
    for p in [ROOT / "README.md", *DOCS.glob("*.md"), *(ROOT / "ros2_ws" / "src").glob("*/README.md")]:
        for i, line in enumerate(p.read_text().splitlines(), 1):
            if re.search(r"`~/?[a-z]", line):
                bad.append(f"{p.relative_to(ROOT)}:{i}: {line.strip()[:100]}")
    assert not bad, "private-namespace names (`~/...`) where the interface is /aliquot/...:\n" + "\n".join(bad)


def test_every_topic_and_service_is_documented():
    text = (DOCS / "interfaces.md").read_text()
    rows = {}
    for line in text.splitlines():
        if line.startswith("| `/"):
            for name in re.findall(r"`(/[^`]+)`", line.split("|")[1]):
                rows[name] = line
    for topic, msgtype in names.TOPIC_TYPES.items():
        full = names.absolute(topic)
        assert full in rows, f"{full} is not in docs/interfaces.md"
        pkg, _, typ = msgtype.split("/")
        assert f"{pkg}/{typ}" in rows[full], f"{full}: type {msgtype} not given"
    services = [names.SEQUENCER_START, names.SEQUENCER_PAUSE, names.SEQUENCER_RESUME, names.SEQUENCER_STOP,
                names.COORDINATOR_RESET, *(names.driver_service(r, s) for r in names.ROBOTS for s in ("enable", "stop"))]
    for s in services:
        assert names.absolute(s) in rows, f"service {names.absolute(s)} is not in docs/interfaces.md"


def test_every_relative_link_resolves():
    broken = []
    for p in [ROOT / "README.md", *DOCS.glob("*.md"), *(ROOT / "ros2_ws" / "src").glob("*/README.md")]:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", p.read_text()):
            if "://" in target:
                continue
            if not (p.parent / target).exists():
                broken.append(f"{p.relative_to(ROOT)} -> {target}")
    assert not broken, "broken links:\n" + "\n".join(broken)


def test_the_readme_links_the_docs():
    text = (ROOT / "README.md").read_text()
    for page in ("docs/README.md", "docs/quickstart.md", "docs/interfaces.md", "docs/parameters.md",
                 "docs/protocols.md", "docs/bringup.md"):
        assert f"({page})" in text, page


@pytest.mark.ros
@pytest.mark.slow
def test_quickstart_moves_both_robots(tmp_path, zones_dir):
    """The quick start's steps 1-3 as a newcomer types them: emulators, drivers with autostart, the example."""
    env = ros_env()
    with Processes() as procs:
        _, info, _ctl = start_emulator(procs, tmp_path / "delta_emu.log", tcp=True)
        emu = EmulatorProcess(env=env).start()
        try:
            # The params file first: a later --params-file would win over the -p before it.
            def args(drv):
                return ["--ros-args", "-r", "__ns:=/aliquot", "--params-file", str(ROOT / "config" / f"{drv}.yaml"),
                        "-p", f"zones_dir:={zones_dir}", "-p", "autostart:=true"]
            procs.start(["delta_driver", *args("delta_driver"), "-p", "backend:=modbus", "-p", "transport:=tcp",
                         "-p", "tcp_host:=127.0.0.1", "-p", f"tcp_port:={info['tcp_port']}"], env=env,
                        log=tmp_path / "delta.log", cwd=ROOT)
            procs.start(["aubo_driver", *args("aubo_driver"), "-p", "backend:=arcs", "-p", f"port:={emu.port}",
                         "-p", "login:=false"], env=env, log=tmp_path / "aubo.log", cwd=ROOT)
            t0 = time.monotonic()
            r = subprocess.run([sys.executable, str(DOCS / "examples" / "move_robots.py"), "--wait", "120"], env=env,
                               cwd=ROOT, capture_output=True, text=True, timeout=280)
            logs = "\n".join(f"--- {n}\n{(tmp_path / n).read_text(errors='replace')[-3000:]}"
                             for n in ("delta.log", "aubo.log") if (tmp_path / n).exists())
            assert r.returncode == 0, f"{r.stdout}\n{r.stderr[-3000:]}\n{logs}"
            assert "delta: moved and back, succeeded" in r.stdout and "aubo: moved and back, succeeded" in r.stdout
            assert time.monotonic() - t0 < 280
        finally:
            emu.stop()
