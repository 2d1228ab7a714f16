"""``rastergen tune``: the interactive trajectory tuner in the browser (``docs/tune.md``).

``TuneSession`` (``session``) holds the path being edited and computes on one OpenGL
thread (``gl``): live frames and incremental sweep metrics (``live``); ``path`` is the
path model with its checks, ``files`` the working folder and the plan formats, ``app``
the viser page. ``serve`` runs the page until interrupted.
"""

from __future__ import annotations

import errno
import logging
import socket
import time
from pathlib import Path

from rastergen.errors import ConfigError
from rastergen.spec import RunConfig
from rastergen.spec.plans import PlanSpec
from rastergen.store.cache import SceneCache
from rastergen.tune.path import TunePath, Waypoint
from rastergen.tune.session import TuneSession

__all__ = ["TunePath", "TuneSession", "Waypoint", "check_port", "serve"]

log = logging.getLogger(__name__)

LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")


def check_port(host: str, port: int) -> None:
    """``ConfigError`` (exit 2) naming the port when something already listens there."""
    if not 0 <= port <= 65535:
        raise ConfigError([f"--port: {port}; allowed: 0..65535 (0: any free port)"])
    if port == 0:
        return
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((host, port))
        except OSError as err:
            if err.errno == errno.EADDRINUSE:
                raise ConfigError(
                    [f"--port: {port} on {host} is already in use; choose another with --port"]
                ) from None
            raise ConfigError([f"--host/--port: cannot listen on {host}:{port}: {err}"]) from None


def serve(
    config: RunConfig,
    config_path: Path,
    workdir: Path,
    cache: SceneCache | None,
    plan: PlanSpec | None = None,
    host: str = "127.0.0.1",
    port: int = 8080,
    building: int | None = None,
    min_standoff_m: float | None = None,
    on_ready=None,
    stop_after_s: float | None = None,
) -> None:
    """Open the tuner and serve its page until interrupted (or ``stop_after_s``);
    ``on_ready(url)`` is called once the page is up."""
    from rastergen.tune.app import TuneApp

    check_port(host, port)  # before the scene opens (minutes the first time)
    session = TuneSession(
        config, config_path, workdir, cache, plan, building, min_standoff_m=min_standoff_m
    )
    try:
        app = TuneApp(session, host, port)
        try:
            if on_ready is not None:
                on_ready(app.url)
            t0 = time.monotonic()
            while stop_after_s is None or time.monotonic() - t0 < stop_after_s:
                time.sleep(0.2)
        finally:
            app.close()
    finally:
        session.close()
