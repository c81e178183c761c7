"""A loopback-only viewer: the standalone animation page served on 127.0.0.1.

The stock Meshcat server (``meshcat.servers.zmqserver``) starts a tornado web
server with ``app.listen(port)``, which binds every interface, and a ZeroMQ
socket; smm_pin does not use it. The page of :mod:`smm_pin.viz.html` already
holds the viewer and the whole scene, so serving it needs nothing but a tiny
``http.server`` bound to a loopback address: :class:`LoopbackViewer` refuses
any host that is not loopback (``127.0.0.0/8`` or ``::1``), binds exactly that
address (port 0 picks a free port), and serves the page at ``/``; other paths
get 404. :meth:`LoopbackViewer.update` swaps the page (a browser reload shows it).
"""

from __future__ import annotations

import ipaddress
import socket
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from ..exceptions import InvalidParameter

__all__ = ["DEFAULT_HOST", "LoopbackViewer", "check_loopback"]

#: The only interface the viewer listens on by default.
DEFAULT_HOST = "127.0.0.1"


def check_loopback(host: str) -> str:
    """Return ``host`` if it is a literal loopback address, else raise InvalidParameter."""
    try:
        addr = ipaddress.ip_address(host)
    except ValueError as err:
        raise InvalidParameter(
            "viewer host", host, "a literal loopback address such as 127.0.0.1 or ::1"
        ) from err
    if not addr.is_loopback:
        raise InvalidParameter(
            "viewer host", host, "a loopback address (127.0.0.0/8 or ::1); the viewer is local only"
        )
    return str(addr)


class _Server(ThreadingHTTPServer):
    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, host: str, port: int, viewer: LoopbackViewer) -> None:
        self.address_family = (
            socket.AF_INET6 if ipaddress.ip_address(host).version == 6 else socket.AF_INET
        )
        self.viewer = viewer
        super().__init__((host, port), _Handler)


class _Handler(BaseHTTPRequestHandler):
    server: _Server

    def do_GET(self) -> None:
        if self.path.split("?")[0].split("#")[0] not in ("/", "/index.html"):
            self.send_error(404, "only / is served")
            return
        body = self.server.viewer.page.encode("utf-8")
        self.send_response(200)
        self.send_header("Content-Type", "text/html; charset=utf-8")
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, format: str, *args: object) -> None:
        """Silence per-request logging."""


class LoopbackViewer:
    """Serve an HTML page on a loopback address only.

    Args:
        page: the HTML document (e.g. :func:`smm_pin.viz.html.animation_html`).
        host: loopback address to bind (``127.0.0.1`` by default).
        port: TCP port; 0 picks a free one.

    Attributes:
        host: the bound address.
        port: the bound port.
        page: the page served.

    Example:
        >>> with LoopbackViewer(page) as viewer:  # doctest: +SKIP
        ...     print(viewer.url)
    """

    def __init__(self, page: str, *, host: str = DEFAULT_HOST, port: int = 0) -> None:
        self.host = check_loopback(host)
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise InvalidParameter("viewer port", port, "an integer in [0, 65535]")
        self.page = page
        try:
            self._server = _Server(self.host, port, self)
        except OSError as err:
            raise InvalidParameter("viewer port", port, f"a free port ({err.strerror})") from err
        self.port = int(self._server.server_address[1])
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        """The page's address."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def update(self, page: str) -> None:
        """Serve ``page`` from now on."""
        self.page = page

    def start(self) -> LoopbackViewer:
        """Serve in a background thread; returns self."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)
            self._thread.start()
        return self

    def serve_forever(self) -> None:
        """Serve in this thread until :meth:`stop` or Ctrl-C (KeyboardInterrupt propagates)."""
        try:
            self._server.serve_forever(poll_interval=0.2)
        finally:
            self._server.server_close()

    def stop(self) -> None:
        """Stop serving and close the socket."""
        if self._thread is not None:
            self._server.shutdown()
            self._thread.join()
            self._thread = None
        self._server.server_close()

    def __enter__(self) -> LoopbackViewer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
