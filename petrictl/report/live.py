"""The live viewer: the report's page served on the loopback interface while a run goes on.

:class:`LiveViewer` is a run listener (``execute(..., listener=viewer)``, or called from
the command's own listener): each event is pushed at once to every page that is open, as a
server-sent event (``GET /events``, ``text/event-stream``); the pictures it needs (a
lesson's net, a plan's tree) follow as their own messages once drawn, so the event itself
is never held up by matplotlib. ``GET /`` is the viewer's page. The server binds
127.0.0.1 only (stdlib :mod:`http.server`, one thread per client); a page that connects
late, or reconnects, is sent every message from the first (or after ``Last-Event-ID``).

Messages (JSON in the ``data:`` line): ``{"type": "event", "seq", "event", "step"}``,
``{"type": "net", "index", "svg"}``, ``{"type": "tree", "index", "svg"}`` and, last,
``{"type": "end"}``.
"""

from __future__ import annotations

import contextlib
import json
import threading
from collections.abc import Mapping
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

from petrictl.errors import InputError
from petrictl.jsonable import json_default
from petrictl.report.html import event_for_page, net_picture, render_page, tree_picture
from petrictl.report.model import view_of
from petrictl.report.pictures import net_svg
from petrictl.run.levels import levels_in, sub_task_net

__all__ = ["LOOPBACK", "LiveViewer"]

#: The only address the live viewer listens on.
LOOPBACK = "127.0.0.1"
#: Seconds an idle event stream waits before a keep-alive comment (and a look at whether
#: the viewer was closed).
KEEPALIVE = 5.0


class LiveViewer:
    """Serve the run viewer on ``127.0.0.1:port`` (0: a free port) and push each event."""

    def __init__(self, port: int = 0, *, title: str = "petrictl live run"):
        self.messages: list[str] = []
        self.events: list[dict[str, Any]] = []
        self.cond = threading.Condition()
        self.closed = False
        self.streams = 0  # event streams open now
        self._trees: dict[tuple, str] = {}
        self._levels: set[str] = set()  # the sub-tasks whose pictures were pushed
        payload = {"facts": {"log": "live"}, "events": [], "steps": [], "nets": [],
                   "trees": [], "video": None, "live": True}
        self.page = render_page(payload, title).encode("utf-8")
        try:
            self.server = ThreadingHTTPServer((LOOPBACK, port), _handler(self))
        except OSError as exc:
            raise InputError(f"cannot serve the live viewer on {LOOPBACK}:{port}: "
                             f"{exc.strerror or exc}") from None
        self.server.daemon_threads = True
        self._thread = threading.Thread(target=self.server.serve_forever,
                                        name="petrictl-live", daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        """The port the viewer listens on."""
        return int(self.server.server_address[1])

    @property
    def url(self) -> str:
        """The page's address."""
        return f"http://{LOOPBACK}:{self.port}/"

    def publish(self, message: Mapping[str, Any]) -> None:
        """Queue one message for every stream (and for pages that connect later)."""
        text = json.dumps(message, sort_keys=True, default=json_default)
        with self.cond:
            self.messages.append(text)
            self.cond.notify_all()

    def __call__(self, event: Mapping[str, Any]) -> None:
        """A run listener: push ``event`` with its step, then any picture it brings."""
        record = json.loads(json.dumps(dict(event), default=json_default))
        record.setdefault("seq", len(self.events))
        self.events.append(record)
        view = view_of(self.events, "the live run")
        seq = len(self.events) - 1
        step = view.steps[seq]
        self.publish({"type": "event", "seq": seq, "event": event_for_page(record),
                      "step": step})
        if seq == 0 or step["lesson"] is not None:
            self._picture("net", step["net"], lambda: net_picture(view, step["net"]))
        if step["tree"] is not None:
            self._picture("tree", step["tree"],
                          lambda: tree_picture(view, step["tree"], self._trees))
        for path in levels_in([record]):  # a hierarchy's sub-task, named the first time
            if path not in self._levels:
                self._levels.add(path)
                self._picture("level", path, lambda p=path: net_svg(
                    sub_task_net(view.nets[0], p), f"sub-task {p}"))

    def _picture(self, kind: str, index: int | str, draw: Any) -> None:
        """Draw and push one picture; a picture that fails becomes a line saying so (the
        run itself must not end because its viewer could not draw)."""
        try:
            svg = draw()
        except Exception as exc:
            svg = (f'<svg xmlns="http://www.w3.org/2000/svg" width="480" height="40"><text '
                   f'x="8" y="24">cannot draw: {type(exc).__name__}</text></svg>')
        self.publish({"type": kind, "index": index, "svg": svg})

    def finish(self, linger: float = 5.0) -> None:
        """Say the run has ended, give open pages up to ``linger`` seconds to read
        everything, then stop serving."""
        self.publish({"type": "end"})
        with self.cond:
            self.cond.wait_for(lambda: self.streams == 0, timeout=linger)
            self.closed = True
            self.cond.notify_all()
        self.server.shutdown()
        self.server.server_close()

    def stream(self, start: int, write: Any) -> None:
        """Write the messages from ``start`` on with ``write`` until the ``end`` message
        is sent or the viewer closes (bounded by the run: it ends with ``end``)."""
        i = start
        with self.cond:
            self.streams += 1
        try:
            while True:
                with self.cond:
                    self.cond.wait_for(lambda at=i: len(self.messages) > at or self.closed,
                                       timeout=KEEPALIVE)
                    pending = self.messages[i:]
                    closed = self.closed
                if not pending:
                    if closed:
                        return
                    write(b": keep-alive\n\n")
                    continue
                for text in pending:
                    write(f"id: {i}\ndata: {text}\n\n".encode())
                    i += 1
                if pending[-1] == '{"type": "end"}':
                    return
        finally:
            with self.cond:
                self.streams -= 1
                self.cond.notify_all()


def _handler(viewer: LiveViewer) -> type[BaseHTTPRequestHandler]:
    """The request handler class bound to ``viewer``."""

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, format: str, *args: Any) -> None:
            """Quiet: the run's account on stderr is the user's, not the server's."""

        def do_GET(self) -> None:
            path = self.path.split("?", 1)[0]
            if path in ("/", "/index.html"):
                self._send(200, "text/html; charset=utf-8", viewer.page)
            elif path == "/events":
                self._events()
            else:
                self._send(404, "text/plain; charset=utf-8", b"not found\n")

        def _send(self, code: int, kind: str, body: bytes) -> None:
            self.send_response(code)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def _events(self) -> None:
            last = self.headers.get("Last-Event-ID")
            start = int(last) + 1 if last and last.isdigit() else 0
            self.send_response(200)
            self.send_header("Content-Type", "text/event-stream")
            self.send_header("Cache-Control", "no-store")
            self.end_headers()

            def write(data: bytes) -> None:
                self.wfile.write(data)
                self.wfile.flush()

            with contextlib.suppress(BrokenPipeError, ConnectionResetError):  # page closed
                viewer.stream(start, write)

    return Handler
