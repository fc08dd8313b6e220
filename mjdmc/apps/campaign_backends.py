"""Where a campaign's runs are flown: local processes or Ray tasks.

    with open_backend(Backend("ray", jobs=4)) as session:
        for index, result in session.run_all(function, items):
            ...

`run_all` calls `function(item)` for every item, in parallel, and yields
`(index, result)` as each call finishes (completion order; the caller sorts).
Leaving the iteration early (an exception in the caller, e.g. SIGINT) stops
the calls still going: local worker processes are terminated, Ray tasks are
cancelled.  A worker that dies, or a call that raises, is an `MjdmcError`.

- `local` (default): a `concurrent.futures.ProcessPoolExecutor` of `jobs`
  processes (default: one per core).  The workers ignore SIGINT (Ctrl-C
  reaches the whole process group; the parent decides what stops) and die on
  SIGTERM.
- `ray`: Ray is imported only here, and only for this backend (the extra
  `mjdmc[ray]`).  Without `address`, a local Ray instance with `jobs` CPUs is
  started (`ray.init(num_cpus=jobs)`) and shut down afterwards; with one
  (`auto`, `HOST:6379`, `ray://HOST:10001`), the cluster there is used and
  left running.  Each call is a task of one CPU; at most `jobs` are in flight
  when `jobs` is given (default on a cluster: all of them, Ray schedules).
  The workers import mjdmc, so every node needs the same mjdmc installed.
"""

from __future__ import annotations

import itertools
import logging
import multiprocessing
import os
import re
import signal
import socket
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from mjdmc.errors import ConfigError, MjdmcError

BACKENDS = ("local", "ray")
RAY_INSTALL = "pip install 'mjdmc[ray]' (in a checkout: .venv/bin/pip install -e '.[ray]')"
RAY_OBJECT_STORE = 200 * 1024 ** 2  # [bytes] of a local Ray instance's object store (results are small)
POLL = 0.5  # [s] between checks of the Ray tasks (signals are handled in between)
CONNECT_TIMEOUT = 5.0  # [s] for a cluster's HOST:PORT to accept a connection (ray.init retries for minutes)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


@dataclass(frozen=True)
class Backend:
    """Where runs are flown: `kind` one of BACKENDS; `jobs` runs at once (None: one per core, or on a Ray
    cluster as many as it schedules); `address` a Ray cluster (None: a local instance)."""

    kind: str = "local"
    jobs: int | None = None
    address: str | None = None

    def check(self) -> None:
        """A one-line ConfigError naming the option, unless these runs can be flown (Ray importable)."""
        if self.kind not in BACKENDS:
            raise ConfigError(f"--backend: expected one of {', '.join(BACKENDS)}, got {self.kind!r}")
        if self.jobs is not None and (isinstance(self.jobs, bool) or not isinstance(self.jobs, int)
                                      or self.jobs < 1):
            raise ConfigError(f"--jobs: expected a positive integer, got {self.jobs!r}")
        if self.address is not None and self.kind != "ray":
            raise ConfigError(f"--ray-address: goes with --backend ray, got --backend {self.kind}")
        if self.address is not None and not self.address.strip():
            raise ConfigError("--ray-address: expected a Ray cluster address (auto, HOST:6379, ray://HOST:10001), "
                              "got ''")
        if self.kind == "ray":
            _import_ray()

    @property
    def concurrency(self) -> int | None:
        """Runs at once as flown: `workers` on this machine, the cap (or None: Ray decides) on a cluster."""
        return self.jobs if self.address is not None else self.workers

    @property
    def workers(self) -> int:
        """Runs at once on this machine (local processes, a local Ray instance)."""
        return self.jobs if self.jobs is not None else (os.cpu_count() or 1)


def _import_ray():
    try:
        import ray
    except ImportError as err:
        raise ConfigError(f"--backend ray: the ray package is not installed ({_one_line(err)}); install the "
                          f"extra: {RAY_INSTALL}") from None
    return ray


class LocalSession:
    """Runs in local processes (`concurrent.futures`)."""

    def __init__(self, backend: Backend):
        self.jobs = backend.workers

    def run_all(self, function: Callable[[Any], Any], items: Sequence) -> Iterator[tuple[int, Any]]:
        if not items:
            return
        others = set(multiprocessing.active_children())  # the caller's own child processes, left alone
        pool = ProcessPoolExecutor(min(self.jobs, len(items)), initializer=_worker_signals)
        try:
            futures = {pool.submit(function, item): k for k, item in enumerate(items)}
            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in sorted(done, key=futures.__getitem__):
                    try:
                        result = future.result()
                    except BrokenProcessPool as err:
                        raise MjdmcError(f"a worker process died ({_one_line(err) or 'killed'})") from None
                    except Exception as err:
                        raise MjdmcError(f"a run raised {type(err).__name__}: {_one_line(err)}") from err
                    yield futures[future], result
        finally:
            _stop_pool(pool, others)

    def close(self) -> None:
        pass


def _worker_signals() -> None:
    """In a worker: Ctrl-C is the parent's to handle; SIGTERM (the parent stopping the pool) ends it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _stop_pool(pool: ProcessPoolExecutor, others: set) -> None:
    """Cancel what has not started and terminate the workers still flying a run (the child processes
    started since `others` were: the executor has no public way to stop a running call before
    Python 3.14's terminate_workers, and its shutdown() forgets its workers)."""
    processes = [p for p in multiprocessing.active_children() if p not in others]
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join()
    pool.shutdown(wait=True)


class RaySession:
    """Runs as Ray tasks, on a local instance started here or on a cluster."""

    def __init__(self, backend: Backend):
        ray = self.ray = _import_ray()
        self.jobs = backend.jobs
        self.started = False
        if ray.is_initialized():  # the caller's own Ray (e.g. a test's ray.init)
            return
        handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
        options = dict(include_dashboard=False, logging_level=logging.ERROR, log_to_driver=False)
        if backend.address is not None:
            _check_reachable(backend.address)
        try:
            if backend.address is None:
                ray.init(num_cpus=backend.workers, object_store_memory=RAY_OBJECT_STORE, **options)
            else:
                ray.init(address=backend.address, **options)
        except Exception as err:  # ConnectionError, ValueError, RuntimeError: Ray's, of many kinds
            where = f"--ray-address {backend.address}" if backend.address else "--backend ray"
            raise ConfigError(f"{where}: Ray could not be started or reached ({_one_line(err)})") from None
        finally:
            if threading.current_thread() is threading.main_thread():
                for s, handler in handlers.items():  # ray.init installs its own SIGTERM handler
                    if handler is not None:
                        signal.signal(s, handler)
        self.started = True

    def run_all(self, function: Callable[[Any], Any], items: Sequence) -> Iterator[tuple[int, Any]]:
        ray = self.ray
        task = ray.remote(num_cpus=1, max_retries=0)(function)
        queue = iter(enumerate(items))
        cap = self.jobs if self.jobs is not None else len(items)
        flying = {task.remote(item): k for k, item in itertools.islice(queue, cap)}
        try:
            while flying:
                done, _ = ray.wait(list(flying), num_returns=1, timeout=POLL)
                for ref in done:
                    k = flying.pop(ref)
                    try:
                        result = ray.get(ref)
                    except Exception as err:  # RayTaskError, WorkerCrashedError, ...
                        raise MjdmcError(f"a Ray task failed: {_one_line(err)[:300]}") from None
                    for k_next, item in itertools.islice(queue, 1):
                        flying[task.remote(item)] = k_next
                    yield k, result
        finally:
            for ref in flying:
                ray.cancel(ref, force=True)

    def close(self) -> None:
        if self.started:
            self.ray.shutdown()


def _check_reachable(address: str) -> None:
    """A `HOST:PORT` or `ray://HOST:PORT` address accepts a TCP connection within CONNECT_TIMEOUT, else a one-line
    ConfigError (other forms, such as `auto`, Ray checks at once itself)."""
    match = re.fullmatch(r"(?:ray://)?\[?([^\[\]/]+?)\]?:(\d+)", address.strip())
    if match is None:
        return
    host, port = match[1], int(match[2])
    if not 1 <= port <= 65535:
        raise ConfigError(f"--ray-address {address}: expected a port in 1..65535, got {port}")
    try:
        socket.create_connection((host, port), timeout=CONNECT_TIMEOUT).close()
    except OSError as err:
        raise ConfigError(f"--ray-address {address}: no Ray cluster answers there ({err.strerror or err}); start "
                          f"one with `ray start --head`, or give the address it prints") from None


@contextmanager
def open_backend(backend: Backend) -> Iterator[LocalSession | RaySession]:
    """A session that flies runs on `backend` (checked first; Ray started or reached), closed on leaving."""
    backend.check()
    session = RaySession(backend) if backend.kind == "ray" else LocalSession(backend)
    try:
        yield session
    finally:
        session.close()
