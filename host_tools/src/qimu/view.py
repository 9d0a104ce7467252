# SPDX-License-Identifier: MIT
"""`qimu view PORT`: the orientation stream live in a web browser, as a 3D board.

The same reader and decoder as `qimu monitor` (qimu.stream, qimu.wire) feed a small web server
on 127.0.0.1 (never another interface) that pushes the latest state to the page as server-sent
events (WHATWG HTML Living Standard, section 9.2 "Server-sent events"). The page
(qimu/view_web/) draws the board with three.js, vendored in qimu/view_web/vendor/three/, so
nothing is fetched from the network. Survives the device vanishing and coming back (the reader
reopens the port; the page shows the wait), stops on Ctrl-C and prints monitor's summary.

Endpoints: / (the page and its files), /events (the state as an event stream), /state (the
latest state as one JSON document).
"""
import argparse
import http.server
import json
import signal
import sys
import threading
import time
import webbrowser
from importlib import resources
from typing import Any, Optional

from qimu import monitor, stream, wire
from qimu.errors import CliError
from qimu.hints import SubParsers

HOST = "127.0.0.1"
KEEPALIVE_S = 10.0  # an SSE comment this often, so a dead client is noticed
# The files the page is made of: URL path -> (file in qimu/view_web, content type).
FILES = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/view.js": ("view.js", "text/javascript; charset=utf-8"),
    "/view.css": ("view.css", "text/css; charset=utf-8"),
    "/vendor/three/three.module.min.js": ("vendor/three/three.module.min.js",
                                          "text/javascript; charset=utf-8"),
    "/vendor/three/three.core.min.js": ("vendor/three/three.core.min.js",
                                        "text/javascript; charset=utf-8"),
    "/vendor/three/LICENSE": ("vendor/three/LICENSE", "text/plain; charset=utf-8"),
}


def add_parser(subparsers: SubParsers) -> None:
    p = subparsers.add_parser(
        "view", help="live 3D view of the orientation stream in a web browser",
        description="Serve a live 3D view of the qimu orientation stream (docs/wire-protocol.md) "
                    "on a serial device or pyserial URL: the board with its axes, yaw/pitch/roll, "
                    "the flags and the stream's health counters, on a local web page "
                    f"(http://{HOST}:PORT/, this machine only). Ctrl-C stops it and prints a "
                    "summary.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  qimu view /dev/ttyACM0 --open\n"
               "  qimu view socket://localhost:7777 --http-port 8080\n"
               "  qimu-replay tests/data/vehicle.csv.gz --stream pty:ttyQIMU --wait-stdin\n"
               "      (then `qimu view ttyQIMU --open` elsewhere, and Enter in the first)")
    stream.add_port_arguments(p)
    group = stream.add_run_arguments(p)
    group = p.add_argument_group("web page")
    group.add_argument("--http-port", type=int, default=0, metavar="N",
                       help=f"serve the page on {HOST}:N (default: 0, a free port; the URL "
                            "is printed)")
    group.add_argument("--open", action="store_true",
                       help="open the page in the default web browser")
    group.add_argument("--rate", type=float, default=30.0, metavar="HZ",
                       help="updates per second sent to the page (default: %(default)s)")
    p.set_defaults(func=run)


class Hub:
    """The latest state, encoded once, and a condition the event streams wait on."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self.update = 0
        self.data = b"{}"
        self.closed = False

    def publish(self, state: "dict[str, Any]") -> None:
        with self._cond:
            self.update += 1
            state["update"] = self.update
            self.data = json.dumps(state, separators=(",", ":")).encode()
            self._cond.notify_all()

    def wait(self, after: int, timeout_s: float) -> "tuple[int, Optional[bytes]]":
        """The state after update number `after`; (after, None) if none came within timeout_s
        or the hub closed."""
        with self._cond:
            self._cond.wait_for(lambda: self.update != after or self.closed, timeout_s)
            if self.update == after or self.closed:
                return after, None
            return self.update, self.data

    def close(self) -> None:
        with self._cond:
            self.closed = True
            self._cond.notify_all()


def snapshot(reader: stream.Reader, stats: monitor.Stats, now: float) -> "dict[str, Any]":
    """What the page shows, as JSON-ready values (monitor's view, field by field)."""
    counters = reader.decoder.counters.as_dict()
    counters["reopened"] = reader.reopens
    counters["bytes"] = reader.bytes
    state: "dict[str, Any]" = {
        "port": reader.port, "state": reader.state, "error": reader.error,
        "fps": round(stats.fps(now), 1), "counters": counters,
        "by_type": {wire.TYPE_NAMES.get(t, f"0x{t:02x}"): n
                    for t, n in sorted(stats.by_type.items())},
        "orientation": None, "device": None, "status": None, "earth_frame": None,
    }
    o = stats.orientation
    if o is not None:
        state["orientation"] = {
            "t_us": stats.orientation_t_us, "q": list(o.q), "flags": o.flags,
            "flag_bits": [[name, bool(o.flags & bit)] for bit, name in wire.OFLAG_NAMES.items()],
        }
    if stats.device is not None:
        state["device"] = monitor.device_text(stats.device)
        if stats.device.earth_frame < len(wire.EARTH_FRAMES):
            state["earth_frame"] = wire.EARTH_FRAMES[stats.device.earth_frame]
    if stats.status is not None:
        state["status"] = monitor.status_text(stats.status)
    return state


def load_files() -> "dict[str, tuple[bytes, str]]":
    """The page's files from the installed package (package data, pyproject.toml)."""
    root = resources.files("qimu").joinpath("view_web")
    try:
        return {path: (root.joinpath(name).read_bytes(), kind)
                for path, (name, kind) in FILES.items()}
    except OSError as e:
        raise CliError(f"the page's files are missing from the qimu package: {e}") from None


def make_handler(hub: Hub, files: "dict[str, tuple[bytes, str]]", port: "list[int]") -> type:
    class Handler(http.server.BaseHTTPRequestHandler):
        server_version = "qimu-view"
        protocol_version = "HTTP/1.1"

        def log_message(self, format: str, *args: Any) -> None:
            pass  # the terminal shows the stream, not every request

        def _host_ok(self) -> bool:
            # A page elsewhere cannot reach us through a name that resolves to 127.0.0.1
            # (DNS rebinding): only our own host names are served.
            return self.headers.get("Host", "") in (f"{HOST}:{port[0]}", f"localhost:{port[0]}")

        def _send(self, code: int, body: bytes, kind: str) -> None:
            self.send_response(code)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def do_GET(self) -> None:
            path = self.path.split("?", 1)[0]
            if not self._host_ok():
                self._send(403, b"forbidden host\n", "text/plain")
            elif path == "/events":
                self._events()
            elif path == "/state":
                self._send(200, hub.data, "application/json")
            elif path in files:
                self._send(200, *files[path])
            else:
                self._send(404, b"not found\n", "text/plain")

        def _events(self) -> None:
            self.send_response(200)
            self.send_header("Content-Type", "text/event-stream")
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.close_connection = True
            seen = 0
            try:
                self.wfile.write(b"retry: 500\n\n")
                while not hub.closed:
                    seen, data = hub.wait(seen, KEEPALIVE_S)
                    self.wfile.write(b": keep-alive\n\n" if data is None
                                     else b"data: " + data + b"\n\n")
                    self.wfile.flush()
            except (BrokenPipeError, ConnectionResetError):
                pass

    return Handler


def serve(hub: Hub, http_port: int) -> http.server.ThreadingHTTPServer:
    files = load_files()
    port = [http_port]
    try:
        server = http.server.ThreadingHTTPServer((HOST, http_port),
                                                 make_handler(hub, files, port))
    except OSError as e:
        raise CliError(f"cannot serve on {HOST}:{http_port}: {e.strerror or e}") from None
    server.daemon_threads = True
    port[0] = server.server_address[1]
    return server


def run(args: argparse.Namespace) -> int:
    limit = stream.RunLimit(args)
    if not 0 <= args.http_port <= 65535:
        raise CliError(f"--http-port must be 0 to 65535, not {args.http_port}")
    if not 0 < args.rate <= 1000:
        raise CliError(f"--rate must be above 0 and at most 1000, not {args.rate:g}")
    settings = stream.port_settings(args)
    reader = stream.Reader(args.port, settings, line=args.line, reopen=not args.no_reopen)
    hub = Hub()
    stats = monitor.Stats()
    hub.publish(snapshot(reader, stats, time.monotonic()))
    try:
        server = serve(hub, args.http_port)
    except CliError:
        reader.close()
        raise
    url = f"http://{HOST}:{server.server_address[1]}/"
    thread = threading.Thread(target=server.serve_forever, name="qimu-view-http", daemon=True)
    thread.start()
    signal.signal(signal.SIGTERM, stop_on_sigterm)
    try:
        print(f"qimu view: {args.port} on {url}  (Ctrl-C to stop)", flush=True)
        if args.open:
            # In its own thread: a browser command may not return until the browser closes.
            threading.Thread(target=open_browser, args=(url,), daemon=True).start()
        loop(reader, stats, hub, limit, 1.0 / args.rate)
    except KeyboardInterrupt:
        pass
    except EOFError as e:
        print(f"qimu view: the port went away: {e}", file=sys.stderr)
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        hub.close()
        server.shutdown()
        server.server_close()
        reader.close()
    print(monitor.summary(reader, stats), flush=True)
    return 0


def open_browser(url: str) -> None:
    if not webbrowser.open(url):
        print(f"qimu view: no web browser found; open {url}", file=sys.stderr, flush=True)


def stop_on_sigterm(signum: int, frame: Any) -> None:
    """SIGTERM (kill, systemd) stops the view as Ctrl-C does: the summary is printed."""
    raise KeyboardInterrupt


def loop(reader: stream.Reader, stats: monitor.Stats, hub: Hub, limit: stream.RunLimit,
         period_s: float) -> None:
    next_push = 0.0
    while True:
        frames = reader.poll()
        now = time.monotonic()
        stats.add(frames, now)
        done = limit.reached(reader.decoder.counters.frames, now)
        if now >= next_push or done:
            hub.publish(snapshot(reader, stats, now))
            next_push = now + period_s
        if done:
            return
