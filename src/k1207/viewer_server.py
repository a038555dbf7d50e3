"""A meshcat server bound to 127.0.0.1 only.

meshcat 0.3.2's own server binds its ZeroMQ socket to 127.0.0.1 but its web server (tornado
``Application.listen(port)``) to every interface. This one passes ``address="127.0.0.1"`` to the
web server too; otherwise it is meshcat's ``ZMQWebSocketBridge``, run as a subprocess the way
``meshcat.Visualizer()`` runs its own (``python -m k1207.viewer_server``).
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
import warnings
from dataclasses import dataclass
from types import ModuleType

__all__ = ["HOST", "LocalServer", "import_meshcat", "main", "start_local_server", "zmqserver"]

HOST = "127.0.0.1"


@dataclass
class LocalServer:
    """A running server subprocess: ``zmq_url`` for ``meshcat.Visualizer(zmq_url=...)``, ``web_url`` for a browser."""

    process: subprocess.Popen
    zmq_url: str
    web_url: str

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


def import_meshcat() -> ModuleType:
    """``import meshcat`` without its warning: meshcat 0.3.2 imports zmq.eventloop.ioloop, deprecated in pyzmq 17."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        try:
            import meshcat
            import meshcat.servers.zmqserver
        except ImportError as exc:  # pragma: no cover - meshcat is a dependency
            raise ImportError("the viewer needs meshcat: pip install 'meshcat>=0.3.2'") from exc
    return meshcat


def zmqserver() -> ModuleType:
    """meshcat's server module (for its page template helpers and bridge)."""
    return import_meshcat().servers.zmqserver


def _bridge():  # type: ignore[no-untyped-def]
    from meshcat.servers.tree import walk

    class LocalBridge(zmqserver().ZMQWebSocketBridge):
        def make_app(self):  # type: ignore[no-untyped-def]
            app = super().make_app()
            app.listen = functools.partial(app.listen, address=HOST)
            return app

        def send_scene(self, websocket):  # type: ignore[no-untyped-def]
            # meshcat's replay to a new page sends the root's animation first; an animation set
            # before the objects and properties it drives loses to them, so send it last
            animations = []
            for node in walk(self.tree):
                for blob in (node.object, *node.properties, node.transform):
                    if blob is not None:
                        websocket.write_message(blob, binary=True)
                if node.animation is not None:
                    animations.append(node.animation)
            for blob in animations:
                websocket.write_message(blob, binary=True)

    return LocalBridge(host=HOST)


def start_local_server(timeout: float = 30.0) -> LocalServer:
    """Start the server as a subprocess (stopped at exit) and wait for its URLs."""
    import atexit

    server_module = zmqserver()
    proc = subprocess.Popen(
        [sys.executable, "-u", "-m", "k1207.viewer_server", str(os.getpid())],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        env=dict(os.environ),
        start_new_session=True,  # Ctrl-C in a notebook or terminal reaches us, not the server
        text=True,
    )
    lines: list[str] = []
    while len(lines) < 2:
        line = proc.stdout.readline() if proc.stdout else ""
        if not line:
            proc.wait(timeout=timeout)
            raise RuntimeError(f"the meshcat server exited with code {proc.returncode} before printing its URLs")
        if line.startswith(("zmq_url=", "web_url=")):
            lines.append(line.strip())
    server = LocalServer(proc, server_module.match_zmq_url(lines[0]), server_module.match_web_url(lines[1]))
    atexit.register(server.close)
    return server


def main(argv: list[str] | None = None) -> None:
    """Serve until interrupted, or until the process given as the first argument has gone."""
    import tornado.ioloop

    argv = sys.argv[1:] if argv is None else argv
    bridge = _bridge()
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    if argv:
        parent = int(argv[0])

        def stop_if_orphaned() -> None:  # the parent may die without running atexit (SIGTERM, SIGKILL)
            if os.getppid() != parent:
                bridge.ioloop.stop()

        tornado.ioloop.PeriodicCallback(stop_if_orphaned, 1000).start()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
