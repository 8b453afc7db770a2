"""The operator panel's web server (aiohttp, over real TCP on localhost): the page and its assets, the state as
JSON and pushed over the WebSocket on a change, and commands only with the panel's header and a known action."""
from __future__ import annotations

import asyncio
import json
import threading

import aiohttp
import pytest

from aliquot_planner.panel.server import HEADER, PanelServer


class Cell:
    """The server's two callables: a snapshot that a test changes, and a command log."""

    def __init__(self):
        self.lock = threading.Lock()
        self.state = {"robots": {"delta": {"state": "IDLE"}}, "n": 0}
        self.commands = []

    def snapshot(self):
        with self.lock:
            return json.loads(json.dumps(self.state))

    def command(self, body):
        self.commands.append(body)
        if body["action"] == "start":
            raise ValueError("bad start")
        return {"ok": True, "message": f"{body['action']} done", "targets": {}}


@pytest.fixture
def served():
    cell = Cell()
    srv = PanelServer(cell.snapshot, cell.command, {"zones": {}, "bounds": None}, port=0, push_period_s=0.02)
    srv.start()
    try:
        yield srv, cell
    finally:
        srv.stop()


def test_page_state_and_commands(served):
    srv, cell = served

    async def go():
        async with aiohttp.ClientSession() as s:
            async with s.get(srv.url) as r:
                assert r.status == 200 and "Aliquot cell" in await r.text()
            for asset in ("static/panel.js", "static/panel.css"):
                async with s.get(srv.url + asset) as r:
                    assert r.status == 200
            async with s.get(srv.url + "favicon.ico") as r:
                assert r.status == 204
            async with s.get(srv.url + "api/state") as r:
                assert await r.json() == cell.snapshot()
            async with s.get(srv.url + "api/scene") as r:
                assert await r.json() == {"zones": {}, "bounds": None}
            url = srv.url + "api/command"
            async with s.post(url, json={"action": "stop"}) as r:  # no header: a page of another origin
                assert r.status == 403
            assert cell.commands == []
            h = {HEADER: "1"}
            async with s.post(url, json={"action": "format_disk"}, headers=h) as r:
                assert r.status == 400 and "action must be one of" in (await r.json())["message"]
            async with s.post(url, data=b"{not json", headers={**h, "Content-Type": "application/json"}) as r:
                assert r.status == 400
            async with s.post(url, json={"action": "enable", "robots": "delta"}, headers=h) as r:
                assert r.status == 400
            assert cell.commands == []
            async with s.post(url, json={"action": "stop"}, headers=h) as r:
                assert r.status == 200 and await r.json() == {"ok": True, "message": "stop done", "targets": {}}
            async with s.post(url, json={"action": "start"}, headers=h) as r:
                assert r.status == 400 and (await r.json())["message"] == "bad start"
            assert [c["action"] for c in cell.commands] == ["stop", "start"]

    asyncio.run(go())


def test_the_websocket_pushes_every_change(served):
    srv, cell = served

    async def go():
        async with aiohttp.ClientSession() as s, s.ws_connect(srv.url + "ws") as ws:
            first = json.loads((await ws.receive(timeout=30)).data)
            assert first["robots"]["delta"]["state"] == "IDLE"
            for i in range(1, 4):
                with cell.lock:
                    cell.state["n"] = i
                    cell.state["robots"]["delta"]["state"] = "MOVING" if i % 2 else "IDLE"
                srv.notify()
                got = json.loads((await ws.receive(timeout=30)).data)
                assert got["n"] == i and got["robots"]["delta"]["state"] == ("MOVING" if i % 2 else "IDLE")
            assert srv.clients == 1

    asyncio.run(go())


def test_bad_settings_are_refused():
    with pytest.raises(ValueError):
        PanelServer(dict, dict, {}, push_period_s=0.0)
    with pytest.raises(ValueError):
        PanelServer(dict, dict, {}, push_period_s=float("nan"))
