"""The browser face of the live view: a page served on 127.0.0.1 (``page.html``) that polls
``/state.json`` five times a second and draws the track (local metres from the first fix), an
artificial horizon with heading and altitude, the numbers and the status log.

Bound to 127.0.0.1 unless told otherwise (``--web-host``): the page shows a live vehicle's
position.  The server runs in daemon threads (``ThreadingHTTPServer``); the state it answers from
is ``LiveState``'s locked snapshot, so the program's loop never waits for a browser.
"""
import json
import os
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlparse

PAGE = os.path.join(os.path.dirname(__file__), "page.html")
DEFAULT_PORT = 8765


class WebView:
    def __init__(self, state, host="127.0.0.1", port=DEFAULT_PORT):
        """``port`` 0: any free port (``self.port`` tells which)."""
        with open(PAGE, "rb") as f:
            page = f.read()
        view = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self):
                u = urlparse(self.path)
                if u.path in ("/", "/index.html"):
                    self._send(200, "text/html; charset=utf-8", page)
                elif u.path == "/state.json":
                    try:
                        since = int(parse_qs(u.query).get("track_from", ["0"])[0])
                    except ValueError:
                        since = 0
                    self._send(200, "application/json", json.dumps(view.state.snapshot(max(since, 0))).encode())
                else:
                    self._send(404, "text/plain", b"not found")

            def _send(self, code, ctype, body):
                self.send_response(code)
                self.send_header("Content-Type", ctype)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                try:
                    self.wfile.write(body)
                except (BrokenPipeError, ConnectionResetError):
                    pass

            def log_message(self, *a):       # no request log on the dashboard's screen
                pass

        self.state = state
        self.server = ThreadingHTTPServer((host, port), Handler)
        self.server.daemon_threads = True
        self.host, self.port = self.server.server_address[:2]
        self.thread = threading.Thread(target=self.server.serve_forever, name="tgins-web", daemon=True)
        self.thread.start()

    @property
    def url(self):
        return "http://%s:%d/" % (self.host, self.port)

    def tick(self, force=False):
        pass

    def close(self):
        self.server.shutdown()
        self.server.server_close()
