"""The operator panel's web side (aiohttp; no ROS import): serves the page, the cell's state as JSON and over a
WebSocket (pushed on every change, at most every `push_period_s`), and the operator's commands.

Routes: `GET /` the page, `GET /static/...` its script and style, `GET /api/state` one snapshot, `GET /api/scene`
the zones' footprints (once), `GET /ws` the live snapshots, `POST /api/command` {action, robots?, scenario?,
carrying?} -> the command's outcome. A command must carry the header `X-Aliquot-Panel: 1`: a page of another
origin cannot send it without a CORS preflight, which this server never grants, so a web page elsewhere in
the operator's browser cannot press the buttons.
"""
from __future__ import annotations

import asyncio
import json
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from aiohttp import WSMsgType, web

STATIC = Path(__file__).resolve().parent / "static"
#: Commands the panel's buttons give (a subset of aliquot_planner.hmi.commands.ACTIONS).
PANEL_ACTIONS = ("enable", "disable", "start", "pause", "resume", "stop")
HEADER = "X-Aliquot-Panel"


def _dumps(data: Any) -> str:
    return json.dumps(data, allow_nan=False, separators=(",", ":"))


class PanelServer:
    """The web server in its own thread and asyncio loop.

    snapshot(): the cell's state (JSON-ready dict); command(dict) -> dict: runs a command, blocking (called
    in a worker thread); scene: static drawing data (zones). notify() (from any thread) pushes a new snapshot.
    """

    def __init__(self, snapshot: Callable[[], dict], command: Callable[[dict], dict], scene: dict, *,
                 host: str = "127.0.0.1", port: int = 8080, push_period_s: float = 0.1) -> None:
        if push_period_s <= 0 or push_period_s != push_period_s:
            raise ValueError(f"push_period_s must be > 0, got {push_period_s}")
        self._snapshot, self._command, self._scene = snapshot, command, scene
        self.host, self.port, self.push_period_s = host, int(port), float(push_period_s)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._events: set[asyncio.Event] = set()
        self._runner: web.AppRunner | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._stop: asyncio.Event | None = None
        self.error: BaseException | None = None
        self.clients = 0

    # ---------------------------------------------------------------------------------------- routes
    def app(self) -> web.Application:
        """The aiohttp application (routes above)."""
        app = web.Application()
        app.add_routes([web.get("/", self._index), web.get("/api/state", self._state),
                        web.get("/api/scene", self._scene_route),
                        web.get("/favicon.ico", self._no_icon), web.get("/ws", self._ws),
                        web.post("/api/command", self._command_route),
                        web.static("/static", STATIC, show_index=False)])
        return app

    async def _index(self, _req: web.Request) -> web.FileResponse:
        return web.FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})

    async def _no_icon(self, _req: web.Request) -> web.Response:
        return web.Response(status=204)

    async def _state(self, _req: web.Request) -> web.Response:
        return web.Response(text=_dumps(self._snapshot()), content_type="application/json")

    async def _scene_route(self, _req: web.Request) -> web.Response:
        return web.Response(text=_dumps(self._scene), content_type="application/json")

    async def _command_route(self, req: web.Request) -> web.Response:
        if req.headers.get(HEADER) != "1":
            return web.json_response({"ok": False, "message": f"missing header {HEADER}: 1"}, status=403)
        try:
            body = await req.json()
        except (json.JSONDecodeError, UnicodeDecodeError):
            return web.json_response({"ok": False, "message": "the body must be a JSON object"}, status=400)
        if not isinstance(body, dict) or body.get("action") not in PANEL_ACTIONS:
            return web.json_response({"ok": False, "message": f"action must be one of {list(PANEL_ACTIONS)}"},
                                     status=400)
        robots = body.get("robots")
        if robots is not None and not (isinstance(robots, list) and all(isinstance(r, str) for r in robots)):
            return web.json_response({"ok": False, "message": "robots must be a list of names"}, status=400)
        try:
            out = await asyncio.get_running_loop().run_in_executor(None, self._command, body)
        except ValueError as exc:
            return web.json_response({"ok": False, "message": str(exc)}, status=400)
        self.notify()
        return web.Response(text=_dumps(out), content_type="application/json")

    async def _ws(self, req: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=10.0)
        await ws.prepare(req)
        self.clients += 1
        sender = asyncio.ensure_future(self._push(ws))
        try:
            async for msg in ws:  # the page sends nothing that matters; reading keeps the socket serviced
                if msg.type == WSMsgType.ERROR:
                    break
        finally:
            sender.cancel()
            self.clients -= 1
        return ws

    async def _push(self, ws: web.WebSocketResponse) -> None:
        changed = asyncio.Event()
        self._events.add(changed)
        try:
            last = None
            while not ws.closed:
                changed.clear()
                text = _dumps(self._snapshot())
                if text != last:
                    await ws.send_str(text)
                    last = text
                try:
                    await asyncio.wait_for(changed.wait(), timeout=1.0)
                except TimeoutError:
                    pass  # at least once a second (the ages move on)
                await asyncio.sleep(self.push_period_s)
        finally:
            self._events.discard(changed)

    # ---------------------------------------------------------------------------------------- thread
    def notify(self) -> None:
        """Something changed: push a snapshot soon (callable from any thread)."""
        loop = self._loop
        if loop is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(self._set_all)
            except RuntimeError:  # closed meanwhile
                pass

    def _set_all(self) -> None:
        for ev in list(self._events):
            ev.set()

    def start(self, timeout_s: float = 10.0) -> None:
        """Serve in a background thread; returns once listening (raises what stopped it from listening)."""
        self._thread = threading.Thread(target=self._serve, name="operator_panel_http", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise RuntimeError(f"the panel's web server did not start within {timeout_s} s")
        if self.error is not None:
            raise self.error

    def _serve(self) -> None:
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        self._loop = loop
        self._stop = asyncio.Event()
        try:
            loop.run_until_complete(self._main())
        except BaseException as exc:  # noqa: BLE001 - reported to start()
            self.error = exc
            self._ready.set()
        finally:
            loop.close()

    async def _main(self) -> None:
        self._runner = web.AppRunner(self.app(), handle_signals=False, access_log=None)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port)
        await site.start()
        self.port = int(self._runner.addresses[0][1])  # the bound port when port = 0
        self._ready.set()
        await self._stop.wait()
        await self._runner.cleanup()

    @property
    def url(self) -> str:
        """The panel's address."""
        return f"http://{self.host}:{self.port}/"

    def stop(self, timeout_s: float = 5.0) -> None:
        """Close every connection and stop serving."""
        if self._loop is not None and self._stop is not None and not self._loop.is_closed():
            self._loop.call_soon_threadsafe(self._stop.set)
        if self._thread is not None:
            self._thread.join(timeout_s)
