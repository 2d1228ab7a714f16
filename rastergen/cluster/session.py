"""Connecting to Ray: the optional extra, the cluster's address, the shared folders.

``ray_session(options)`` imports Ray (exit 3 naming the ``rastergen[ray]`` extra when
it is missing), starts a local Ray instance on this machine (``address`` None) or
joins the cluster at ``address`` (``auto``, ``HOST:PORT`` or ``ray://HOST:PORT``; an
address that does not answer exits 3 naming it, before anything is written), and
shuts Ray down (or disconnects) at the end. A process that has already called
``ray.init`` keeps its own connection.

``check_shared(ray, folders)`` is the start-up check of the folders every worker
reads and writes (the prepared-scene cache, the FE panel cache): the driver writes a
token into each, and a zero-CPU task pinned to every live node reads it back; a node
that sees another folder, or none, is reported by name, address and folder.
"""

from __future__ import annotations

import os
import socket
import uuid
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from rastergen.errors import ConfigError, EnvironmentProblem, RastergenError

EXTRA = "pip install 'rastergen[ray]'"
#: seconds to wait for an address to accept a TCP connection before giving up on it
CONNECT_TIMEOUT_S = 5.0


@dataclass(frozen=True)
class RayOptions:
    """How a command runs on Ray (``--ray [ADDRESS]`` and its companions)."""

    address: str | None = None  # None: a local Ray instance on this machine
    num_cpus: int | None = None  # a local instance's CPUs (default: this machine's cores)
    render_cpus: int | None = None  # CPUs of a render task (llvmpipe's threads); None: 2
    chunk_frames: int = 16  # frames per render task (a shard is one or more tasks)

    def __post_init__(self) -> None:
        problems = []
        if self.num_cpus is not None and self.num_cpus < 1:
            problems.append(f"--ray-cpus: {self.num_cpus}; allowed: 1 or more")
        if self.render_cpus is not None and self.render_cpus < 1:
            problems.append(f"--render-cpus: {self.render_cpus}; allowed: 1 or more")
        if self.chunk_frames < 1:
            problems.append(f"--ray-chunk: {self.chunk_frames} frames; allowed: 1 or more")
        if problems:
            raise ConfigError(problems)


def import_ray() -> ModuleType:
    """The ``ray`` module, or exit 3 naming the extra that installs it."""
    try:
        import ray
    except ImportError as err:
        raise EnvironmentProblem(
            f"--ray needs Ray, which is an optional extra of rastergen: {EXTRA} "
            f"(import failed: {err})"
        ) from None
    return ray


def _host_port(address: str) -> tuple[str, int] | None:
    """``(host, port)`` of ``HOST:PORT`` or ``ray://HOST:PORT`` (None for ``auto``)."""
    if address == "auto":
        return None
    text = address.removeprefix("ray://")
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ConfigError(
            [
                f"--ray: {address!r}; allowed: no value (a local Ray), auto, HOST:PORT or "
                "ray://HOST:PORT"
            ]
        )
    return host.strip("[]"), int(port)


def _reachable(address: str) -> None:
    hp = _host_port(address)
    if hp is None:
        return
    try:
        with socket.create_connection(hp, timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as err:
        raise EnvironmentProblem(
            f"--ray {address}: no Ray cluster answers there ({err}); start one with "
            "'ray start --head' or give the head node's address (docs/cluster.md)"
        ) from None


@contextmanager
def ray_session(options: RayOptions) -> Iterator[ModuleType]:
    """Ray, connected (module docstring); disconnected again at the end."""
    ray = import_ray()
    if ray.is_initialized():  # the caller's own connection: keep it
        yield ray
        return
    if options.address is not None:
        _reachable(options.address)
    try:
        if options.address is None:
            ray.init(
                num_cpus=options.num_cpus or os.cpu_count() or 1,
                include_dashboard=False,
                logging_level="ERROR",
            )
        else:
            ray.init(address=options.address, logging_level="ERROR")
    except (ConnectionError, RuntimeError, ValueError) as err:
        where = options.address or "a local instance"
        raise EnvironmentProblem(f"--ray {where}: cannot connect to Ray ({err})") from None
    try:
        yield ray
    finally:
        ray.shutdown()


def render_cpus(ray: ModuleType, options: RayOptions) -> int:
    """The CPUs of each render task: ``options.render_cpus``, or 2 (at most the largest
    node's CPUs); a value no node can give is refused (exit 2) rather than left
    waiting for a node that never comes."""
    largest = max(
        (int(n.get("Resources", {}).get("CPU", 0)) for n in ray.nodes() if n.get("Alive")),
        default=0,
    )
    if options.render_cpus is None:
        return max(1, min(2, largest))
    if options.render_cpus > largest:
        raise ConfigError(
            [
                f"--render-cpus: {options.render_cpus}; allowed: at most {largest}, the CPUs of "
                "the cluster's largest node (a render task runs on one node)"
            ]
        )
    return options.render_cpus


@contextmanager
def ray_errors(ray: ModuleType) -> Iterator[None]:
    """Ray's errors as the user sees them: the ``RastergenError`` raised inside a task
    keeps its message and exit status; anything else is a ``RastergenError`` naming
    what failed."""
    try:
        yield
    except ray.exceptions.RayTaskError as err:
        cause = getattr(err, "cause", None)
        if isinstance(cause, RastergenError):
            raise cause from None
        raise RastergenError(f"a Ray task failed: {cause or err}") from None
    except ray.exceptions.RayError as err:
        raise RastergenError(f"Ray failed: {err}") from None


def probe(folders: list[str], token: str) -> list[str]:
    """On one node: the folders of ``folders`` whose probe file does not hold ``token``."""
    bad = []
    for folder in folders:
        try:
            seen = (Path(folder) / f".rastergen-probe-{token}").read_text(encoding="utf-8")
        except OSError:
            seen = ""
        if seen != token:
            bad.append(folder)
    return bad


def check_shared(ray: ModuleType, folders: dict[str, Path]) -> int:
    """Every live node sees the same ``folders`` (name -> path); returns the number of
    nodes checked, or raises ``EnvironmentProblem`` naming each node and folder that
    does not."""
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    token = uuid.uuid4().hex
    probes = []
    try:
        for path in folders.values():
            path.mkdir(parents=True, exist_ok=True)
            p = path / f".rastergen-probe-{token}"
            p.write_text(token, encoding="utf-8")
            probes.append(p)
        nodes = [n for n in ray.nodes() if n.get("Alive")]
        task = ray.remote(num_cpus=0, max_retries=0)(probe)
        refs = [
            task.options(
                scheduling_strategy=NodeAffinitySchedulingStrategy(n["NodeID"], soft=False)
            ).remote([str(p) for p in folders.values()], token)
            for n in nodes
        ]
        answers = ray.get(refs, timeout=300)
    finally:
        for p in probes:
            with suppress(OSError):
                p.unlink()
    names = {str(p): name for name, p in folders.items()}
    problems = [
        f"node {n.get('NodeManagerAddress', '?')} ({n['NodeID'][:12]}) does not see the "
        f"{names[folder]} {folder}"
        for n, bad in zip(nodes, answers, strict=True)
        for folder in bad
    ]
    if problems:
        raise EnvironmentProblem(
            "--ray: every node must see the same cache folders; "
            + "; ".join(problems)
            + ". Mount a shared folder at the same path on every node and point "
            "--cache-dir (or RASTERGEN_CACHE_DIR) and RASTERGEN_PANEL_CACHE_DIR at it "
            "(docs/cluster.md)"
        )
    return len(nodes)
