"""Benchmark: ``rastergen tune`` on the quickstart building: live-view updates per second
while a waypoint is dragged, and the metrics refresh after an edit.

The tuner opens the quickstart's building (prepared scene from the scene cache, made
first if it is not there) on a ``uav_survey`` of ``--views`` views (3 rings). Rows, in
this one command:

* live view while dragging: a thread moves the selected waypoint by 5 cm every
  1/60 s (a mouse drag's rate) for ``--seconds``; frames rendered and frames encoded and
  sent to a connected websocket client per second, against the reference: back-to-back
  renders of the same 640x360 pass with the same renderer (no edits, no sending);
* one pass per row: RGB, then a label pass (``component``) and ``depth``;
* metrics after one edit: one waypoint moved, its view scored again and the path's
  metrics made afresh, against the reference: all ``--views`` views scored from an
  empty cache (what a tuner without the per-view cache would do after every edit).

Not a test; timings on a shared 2-core machine are noisy: compare ratios of one run.

    python tools/bench_tune.py [--views 50] [--seconds 6]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def drag_rate(session, app, seconds: float) -> tuple[float, float, int]:
    """(frames rendered/s, frames sent/s, moves) while a drag moves waypoint 0."""
    rendered = [0]

    def count(_image) -> None:
        rendered[0] += 1

    session.listeners.live.append(count)
    session.select(0)
    time.sleep(0.5)
    start = session.path.waypoints[0]
    sent0, rendered[0] = app.frames_sent, 0
    moves = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        k = moves % 40
        session.move(0, (start.x + 0.05 * k, start.y, start.z))
        moves += 1
        time.sleep(1 / 60)
    dt = time.perf_counter() - t0
    frames, sent = rendered[0], app.frames_sent - sent0
    session.listeners.live.remove(count)
    session.move(0, (start.x, start.y, start.z))
    return frames / dt, sent / dt, moves


def reference_rate(session, n: int = 20) -> float:
    from rastergen.tune.live import live_image

    cam, name = session.live_camera(), session.pass_name

    def run(s) -> list[float]:
        times = []
        for _ in range(n):
            t = time.perf_counter()
            live_image(s, session.scene, cam, name)
            times.append(time.perf_counter() - t)
        return times

    times = session.gl.call(run)
    return 1.0 / statistics.median(times[3:])


def client(port: int, stop: threading.Event) -> None:
    """A websocket client that reads (and drops) every message the server sends."""
    import viser
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    url, proto = f"ws://127.0.0.1:{port}", [f"viser-v{viser.__version__}"]
    with connect(url, subprotocols=proto, max_size=None) as ws:
        while not stop.is_set():
            try:
                ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except ConnectionClosed:
                return


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--views", type=int, default=50, help="views of the path (3 rings)")
    ap.add_argument("--seconds", type=float, default=6.0, help="drag time per pass")
    ap.add_argument("--repeat", type=int, default=5, help="metric refreshes per row (median)")
    args = ap.parse_args()

    from rastergen import pipeline
    from rastergen.spec.plans import UavSurvey
    from rastergen.store.cache import SceneCache
    from rastergen.tune.app import TuneApp
    from rastergen.tune.session import TuneSession

    cfg = ROOT / "configs" / "quickstart.yaml"
    config = pipeline.load_config(cfg)
    per_ring = max(1, round(args.views / 3))
    plan = UavSurvey(rings=3, views_per_ring=per_ring)
    with tempfile.TemporaryDirectory() as work:
        t0 = time.perf_counter()
        session = TuneSession(config, cfg, Path(work), SceneCache(), plan)
        opened = time.perf_counter() - t0
        app = TuneApp(session, port=0)
        stop = threading.Event()
        reader = threading.Thread(target=client, args=(app.port, stop), daemon=True)
        reader.start()
        time.sleep(1.0)
        n = len(session.path.waypoints)
        print(
            f"quickstart building, {n} views, live view {session.live_size}; opened in "
            f"{opened:.1f} s"
        )
        print()
        print(
            "| live view (640x360) | reference renders/s | rendered/s while dragging | "
            "sent/s | moves/s |"
        )
        print("|---|---|---|---|---|")
        for name in ("rgb", "component", "depth"):
            session.set_pass(name)
            ref = reference_rate(session)
            got, sent, moves = drag_rate(session, app, args.seconds)
            print(f"| {name} | {ref:.1f} | {got:.1f} | {sent:.1f} | {moves / args.seconds:.0f} |")
        session.set_pass("rgb")

        # metrics after an edit: the edit made on the path directly (no refresh of its
        # own is scheduled), then one refresh timed
        session.refresh_metrics()
        one, full = [], []
        for k in range(args.repeat):
            with session.lock:
                wp = session.path.waypoints[k + 1]
                session.path.move(k + 1, (wp.x, wp.y, wp.z + 0.2))
            t = time.perf_counter()
            r = session.refresh_metrics()
            one.append((time.perf_counter() - t, r.scored))
        for _ in range(args.repeat):
            session.gl.call(lambda s: session.metrics.cache.clear())
            t = time.perf_counter()
            r = session.refresh_metrics()
            full.append((time.perf_counter() - t, r.scored))
        print()
        print(f"| metrics refresh ({n} views) | views scored | seconds (median of {args.repeat}) |")
        print("|---|---|---|")
        print(
            f"| after moving one waypoint | {one[0][1]} | "
            f"{statistics.median(x[0] for x in one):.3f} |"
        )
        print(
            f"| reference: every view from scratch | {full[0][1]} | "
            f"{statistics.median(x[0] for x in full):.3f} |"
        )
        stop.set()
        app.close()
        session.close()


if __name__ == "__main__":
    main()
