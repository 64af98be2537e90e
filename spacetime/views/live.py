"""A live meshcat viewer: a meshcat server listening on 127.0.0.1 only
(`spacetime.views.meshcat_server`; the first free port from `port` up) or a running one
(`zmq_url`), the scene drawn into it, and the page opened in a browser."""

from __future__ import annotations

import os
import selectors
import subprocess
import sys
import threading
import time

from spacetime.errors import SpacetimeError
from spacetime.views.motion import FPS, Motion
from spacetime.views.scene import draw


class LiveView:
    """A meshcat viewer showing a motion; `url` is the page. `close()` stops a server it started."""

    def __init__(self, window, server: subprocess.Popen | None, motion: Motion):
        self.window, self.server, self.motion = window, server, motion

    url = property(lambda self: self.window.web_url, doc="the viewer's web page (http://127.0.0.1:PORT/static/)")
    zmq_url = property(lambda self: self.window.zmq_url, doc="where more commands can be sent (attach here)")

    def close(self) -> None:
        self.window.zmq_socket.close(linger=0)
        if self.server is not None and self.server.poll() is None:
            self.server.terminate()
            try:
                self.server.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.server.kill()
                self.server.wait()

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


SERVER_START_TIMEOUT = 30.0  # s, for the server to print its URLs
SERVER_REPLY_TIMEOUT = 10.0  # s, for a server to answer one command


def _window(zmq_url: str, web_url: str | None = None):
    """meshcat's ViewerWindow on a server at zmq_url, with timeouts instead of waiting forever."""
    import zmq
    from meshcat.visualizer import ViewerWindow

    window = ViewerWindow.__new__(ViewerWindow)  # its __init__ prints and has no timeouts
    window.server_proc, window.zmq_url = None, zmq_url
    window.zmq_socket = ViewerWindow.context.socket(zmq.REQ)
    for option, value in ((zmq.RCVTIMEO, int(SERVER_REPLY_TIMEOUT * 1000)),
                          (zmq.SNDTIMEO, int(SERVER_REPLY_TIMEOUT * 1000)), (zmq.LINGER, 0)):
        window.zmq_socket.setsockopt(option, value)
    try:
        window.zmq_socket.connect(zmq_url)
    except zmq.ZMQError as exc:
        window.zmq_socket.close(linger=0)
        raise SpacetimeError(f"cannot connect to a meshcat server at {zmq_url!r} ({zmq.strerror(exc.errno)}); "
                             "expected an address such as tcp://127.0.0.1:6000") from None
    try:
        window.web_url = web_url or window.request_web_url()
    except zmq.Again:
        window.zmq_socket.close(linger=0)
        raise SpacetimeError(f"no meshcat server answers at {zmq_url} (waited {SERVER_REPLY_TIMEOUT:g} s); "
                             "start one with `meshcat-server`, or leave --zmq-url out to start one") from None
    return window


def start_server(port: int = 7000, zmq_port: int = 6000) -> tuple[subprocess.Popen, str, str]:
    """Start a loopback meshcat server (first free ports from `port`, `zmq_port`; `port` 0: any free
    web port): (process, zmq_url, web_url), web_url naming the port the server listens on.
    It ends when this process ends, even killed by SIGKILL (`spacetime.views.meshcat_server --parent-pid`)."""
    for name, value, lowest in (("port", port, 0), ("zmq_port", zmq_port, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or not lowest <= value <= 65535:
            raise SpacetimeError(f"meshcat server: {name} must be an integer from {lowest} to 65535, got {value!r}")
    # -P: not the working folder first on the path, which may hold a spacetime source tree
    process = subprocess.Popen([sys.executable, "-P", "-m", "spacetime.views.meshcat_server", "--web-port", str(port),
                                "--zmq-port", str(zmq_port), "--parent-pid", str(os.getpid())],
                               stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL, start_new_session=True,
                               env=_server_environment())
    output, values = b"", {}
    deadline = time.monotonic() + SERVER_START_TIMEOUT
    with selectors.DefaultSelector() as selector:  # raw reads: a buffered readline would hide lines from select
        selector.register(process.stdout, selectors.EVENT_READ)
        while len(values) < 2 and time.monotonic() < deadline and process.poll() is None:
            if selector.select(timeout=0.2):
                output += os.read(process.stdout.fileno(), 4096)
                values = dict(line.split("=", 1) for line in output.decode("utf-8", "replace").splitlines()
                              if line.startswith(("zmq_url=", "web_url=")))
    if len(values) < 2:
        process.kill()
        process.wait()
        raise SpacetimeError(f"the meshcat server did not start within {SERVER_START_TIMEOUT:g} s "
                             f"(exit code {process.returncode})")
    # Keep reading its output, so that a full pipe never blocks it.
    threading.Thread(target=lambda: [None for _ in process.stdout], daemon=True).start()
    return process, values["zmq_url"], values["web_url"]


def _server_environment() -> dict[str, str]:
    environment = dict(os.environ)
    from spacetime._paths import CHECKOUT_FOLDER

    package_parent = str(CHECKOUT_FOLDER)
    environment["PYTHONPATH"] = os.pathsep.join(p for p in (package_parent, environment.get("PYTHONPATH")) if p)
    return environment


def live_view(results, model=None, *, zmq_url: str | None = None, port: int = 7000, steps: int | None = None,
         fps: float = FPS, open_browser: bool = False) -> LiveView:
    """Show a motion in a live meshcat viewer: a new loopback server, or the one at `zmq_url`."""
    from meshcat.visualizer import Visualizer

    if zmq_url is None:
        server, zmq_url, web_url = start_server(port)
    else:
        server, web_url = None, None
    try:
        window = _window(zmq_url, web_url)
        live = LiveView(window, server, None)
        live.motion = draw(Visualizer(window=window), results, model, steps=steps, fps=fps)
    except BaseException:
        if server is not None:
            server.kill()
            server.wait()
        raise
    if open_browser:
        open_in_browser(live.url)
    return live


def open_in_browser(url: str) -> bool:
    """Open a page in the user's web browser; False (and nothing raised) when there is none."""
    import webbrowser

    try:
        return bool(webbrowser.get().open(url, new=2))
    except webbrowser.Error:
        return False
