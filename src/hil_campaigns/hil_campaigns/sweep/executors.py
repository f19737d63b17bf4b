"""Executors of sweep runs: in-process serial, a local process pool (default) and Dask distributed.

One interface: ``run(tasks, on_outcome)`` executes :class:`~hil_campaigns.sweep.worker.RunTask` s with
:func:`~hil_campaigns.sweep.worker.execute_run` and calls ``on_outcome(RunOutcome)`` in the calling thread as
each finishes; ``close()`` releases the workers; ``transfer`` says where workers write bags
(``shared``: straight into the sweep directory; ``gather``: in a worker temp dir, files returned with
the outcome and written by the caller, for clusters without a shared filesystem); ``describe()``
names the executor for the sweep summary. Every worker process gets a ROS domain of its own
(``ROS_DOMAIN_ID`` 40, 41, ...; base from ``HIL_SWEEP_DOMAIN_BASE``) so runs in mode ``ros``
executing side by side never see each other.

Failures of the infrastructure become failed outcomes, so the sweep goes on:

- process pool: a worker that dies (segfault, ``os._exit``, OOM kill) breaks a
  ``ProcessPoolExecutor`` and every run in flight with it. The runs in flight are then re-run one at a
  time, each in a fresh one-worker pool: the culprit dies alone and is recorded as failed, the others
  complete; then a new pool carries on. Workers ignore SIGINT: on Ctrl-C the caller stops submitting,
  records the runs in flight as they finish, then re-raises (a second Ctrl-C aborts at once).
- Dask: a task whose worker died is reported by the scheduler (``KilledWorker``) and recorded as
  failed. The local cluster is configured so one death fails only the task that was running
  (``allowed-failures: 0``, ``worker-saturation: 1.0``: one task per worker thread at a time).

Dask over Ray (see ``docs/sweeps.md``): pure Python wheels already pinned in the venv, no usage
statistics or dashboard required (bokeh is absent, ``dashboard_address=None``), a scheduler plus
``dask worker`` processes on any machine, and ``LocalCluster(host='127.0.0.1')`` keeps every socket
on loopback for tests.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import uuid
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from typing import Any

from hil_campaigns.errors import CampaignError
from hil_campaigns.sweep.worker import RunOutcome, RunTask, execute_run, resolve_run_fn

__all__ = [
    "EXECUTORS",
    "LOCAL_DASK_CONFIG",
    "DaskExecutor",
    "LocalPoolExecutor",
    "SerialExecutor",
    "default_workers",
    "make_executor",
    "ros_domains",
]

EXECUTORS: tuple[str, ...] = ("process", "dask", "serial")
START_METHODS: tuple[str, ...] = ("forkserver", "spawn")
TRANSFERS: tuple[str, ...] = ("shared", "gather")

# Dask settings for the local cluster (and the client side of a remote one): a dead worker fails only
# the run it was executing, no GPU probing. There is no usage-statistics reporting in Dask.
LOCAL_DASK_CONFIG: dict[str, Any] = {
    "distributed.scheduler.allowed-failures": 0,
    "distributed.scheduler.worker-saturation": 1.0,
    "distributed.diagnostics.nvml": False,
}

_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _infra_failure(task: RunTask, message: str) -> RunOutcome:
    return RunOutcome(run_id=task.run_id, status="failed", error=message)


def _check_transfer(transfer: str) -> str:
    if transfer not in TRANSFERS:
        raise CampaignError(f"transfer: unknown {transfer!r}; allowed: {', '.join(TRANSFERS)}", field="transfer")
    return transfer


class SerialExecutor:
    """Runs every task in the calling process, in order (debugging, and callables that cannot pickle)."""

    transfer = "shared"
    workers = 1

    def describe(self) -> str:
        return "serial (in-process)"

    def run(self, tasks: Iterable[RunTask], on_outcome: Callable[[RunOutcome], None]) -> None:
        for task in tasks:
            on_outcome(execute_run(task))

    def close(self) -> None:
        return None


def _pool_worker_init(domains: Any) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for var in _THREAD_VARS:  # one core per worker: no BLAS/numba thread oversubscription
        os.environ.setdefault(var, "1")
    # a ROS domain of its own per worker, so runs in mode 'ros' executing side by side never meet
    os.environ["ROS_DOMAIN_ID"] = str(domains.get(timeout=60))


def _set_ros_domain(domain: int) -> int:
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    return domain


def ros_domains(n: int, base: int | None = None) -> list[int]:
    """``n`` distinct ROS domain ids for parallel workers: ``base`` (env HIL_SWEEP_DOMAIN_BASE,
    default 40) upwards, within the Linux-safe range 0..101."""
    if base is None:
        base = int(os.environ.get("HIL_SWEEP_DOMAIN_BASE", "40"))
    if base < 0 or base + n - 1 > 101:
        raise CampaignError(f"workers: {n} workers need ROS domains {base}..{base + n - 1}; allowed 0..101 "
                         "(set HIL_SWEEP_DOMAIN_BASE or use fewer workers)", field="workers")
    return list(range(base, base + n))


class LocalPoolExecutor:
    """A ``ProcessPoolExecutor`` on this machine (``forkserver`` by default, ``spawn`` optional).

    ``workers`` defaults to the usable cores. At most ``2 * workers`` runs are submitted at a time.
    """

    transfer = "shared"

    def __init__(self, workers: int | None = None, start_method: str = "forkserver") -> None:
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
            raise CampaignError(f"workers: must be an integer >= 1, got {workers!r}", field="workers")
        if start_method not in START_METHODS:
            raise CampaignError(f"start_method: unknown {start_method!r}; allowed: {', '.join(START_METHODS)}",
                             field="start_method")
        self.workers = workers or default_workers()
        self.start_method = start_method
        self._pool: ProcessPoolExecutor | None = None

    def describe(self) -> str:
        return f"process pool ({self.workers} workers, {self.start_method})"

    def _new_pool(self, n: int) -> ProcessPoolExecutor:
        ctx = multiprocessing.get_context(self.start_method)
        domains = ctx.Queue()
        for d in ros_domains(n):
            domains.put(d)
        return ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_pool_worker_init,
                                   initargs=(domains,))

    def _isolated(self, task: RunTask) -> RunOutcome:
        pool = self._new_pool(1)
        try:
            return pool.submit(execute_run, task).result()
        except BrokenProcessPool:
            return _infra_failure(task, "worker process died while running this run (killed by a signal, "
                                        "os._exit or out of memory; its stderr has the details)")
        finally:
            pool.shutdown(wait=True, cancel_futures=True)

    def run(self, tasks: Iterable[RunTask], on_outcome: Callable[[RunOutcome], None]) -> None:
        pending = deque(tasks)
        inflight: dict[Future[RunOutcome], RunTask] = {}
        window = 2 * self.workers
        if self._pool is None:
            self._pool = self._new_pool(self.workers)
        try:
            while pending or inflight:
                broken: list[RunTask] = []
                while pending and len(inflight) < window:
                    task = pending.popleft()
                    try:
                        inflight[self._pool.submit(execute_run, task)] = task
                    except BrokenProcessPool:
                        broken.append(task)
                        break
                done, _ = wait(list(inflight), return_when=FIRST_COMPLETED) if inflight else (set(), set())
                for fut in done:
                    task = inflight.pop(fut)
                    try:
                        outcome = fut.result()
                    except BrokenProcessPool:
                        broken.append(task)
                        continue
                    except Exception as exc:  # pickling errors and the like: the run's own failure
                        outcome = _infra_failure(task, f"{type(exc).__name__}: {exc}")
                    on_outcome(outcome)
                if broken:
                    # The pool is dead: every future still in flight fails too. Collect what did
                    # finish, then re-run each suspect alone so only the culprit is recorded failed.
                    for fut in list(inflight):
                        task = inflight.pop(fut)
                        try:
                            on_outcome(fut.result())
                        except Exception:
                            broken.append(task)
                    self._pool.shutdown(wait=True, cancel_futures=True)
                    self._pool = None
                    for task in broken:
                        on_outcome(self._isolated(task))
                    self._pool = self._new_pool(self.workers)
        except KeyboardInterrupt:
            for fut in inflight:
                fut.cancel()
            for fut, task in list(inflight.items()):
                if fut.cancelled():
                    continue
                try:
                    on_outcome(fut.result())
                except Exception as exc:
                    on_outcome(_infra_failure(task, f"interrupted: {type(exc).__name__}: {exc}"))
            raise

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def _probe_worker(run_fn: str | Callable[..., Any]) -> str:
    """Runs on each Dask worker before the sweep: '' if the run function imports there, else why not."""
    try:
        resolve_run_fn(run_fn)
    except Exception as exc:
        return f"{type(exc).__name__}: {exc}"
    return ""


@contextmanager
def _dask_config() -> Iterator[None]:
    import dask

    with dask.config.set(LOCAL_DASK_CONFIG):
        yield


class DaskExecutor:
    """Dask distributed: a scheduler at ``address`` (``tcp://host:8786``), or a ``LocalCluster``.

    Without an address a local cluster of ``workers`` single-threaded worker processes is started,
    bound to 127.0.0.1, with no dashboard. ``transfer`` defaults to ``shared`` for the local cluster
    and ``gather`` for a remote one (bags come back to the caller through Dask).
    """

    def __init__(self, address: str | None = None, workers: int | None = None, transfer: str | None = None,
                 connect_timeout_s: float = 30.0) -> None:
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
            raise CampaignError(f"workers: must be an integer >= 1, got {workers!r}", field="workers")
        if address is not None and "://" not in address and ":" not in address:
            raise CampaignError(f"address: {address!r} is not a scheduler address like tcp://host:8786",
                             field="address")
        self.address = address
        self.workers = workers or default_workers()
        self.transfer = _check_transfer(transfer or ("gather" if address else "shared"))
        self.connect_timeout_s = connect_timeout_s
        self._cluster: Any = None
        self._client: Any = None

    def describe(self) -> str:
        where = self.address or f"local cluster on 127.0.0.1, {self.workers} workers"
        return f"dask ({where}, bags {self.transfer})"

    def client(self) -> Any:
        """The ``distributed.Client`` (started on first use)."""
        if self._client is not None:
            return self._client
        import logging

        from distributed import Client, LocalCluster

        with _dask_config():
            if self.address is None:
                self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                             host="127.0.0.1", dashboard_address=None, protocol="tcp",
                                             silence_logs=logging.WARNING)
                self._client = Client(self._cluster, set_as_default=False)
            else:
                try:
                    self._client = Client(self.address, timeout=self.connect_timeout_s, set_as_default=False)
                except OSError as exc:
                    raise CampaignError(f"address: cannot reach the Dask scheduler at {self.address}: {exc}",
                                     field="address") from None
        return self._client

    def _check_workers(self, client: Any, run_fn: str | Callable[..., Any]) -> None:
        replies = client.run(_probe_worker, run_fn)
        if not replies:
            raise CampaignError(f"the Dask cluster at {self.address or 'localhost'} has no workers", field="address")
        bad = {w: r for w, r in replies.items() if r}
        if bad:
            lines = "; ".join(f"{w}: {r}" for w, r in sorted(bad.items()))
            raise CampaignError("run_fn: cannot load the run function on these Dask workers (start them in the "
                             f"project environment: source scripts/env.sh): {lines}", field="run_fn")

    def run(self, tasks: Iterable[RunTask], on_outcome: Callable[[RunOutcome], None]) -> None:
        from distributed import as_completed

        pending = deque(tasks)
        if not pending:
            return
        client = self.client()
        self._check_workers(client, pending[0].run_fn)
        if any(t.mode == "ros" for t in pending):  # one ROS domain per worker process
            addresses = sorted(client.scheduler_info()["workers"])
            for addr, domain in zip(addresses, ros_domains(len(addresses)), strict=True):
                client.run(_set_ros_domain, domain, workers=[addr])
        threads = sum(client.nthreads().values()) or 1
        window = max(2 * threads, 4)
        tag = uuid.uuid4().hex[:8]
        inflight: dict[str, RunTask] = {}
        ac = as_completed(loop=client.loop)

        def submit() -> None:
            while pending and len(inflight) < window:
                task = pending.popleft()
                fut = client.submit(execute_run, task, key=f"hil-run-{task.run_id}-{tag}", pure=False)
                inflight[fut.key] = task
                ac.add(fut)

        submit()
        try:
            for fut in ac:
                task = inflight.pop(fut.key)
                try:
                    outcome = fut.result()
                except Exception as exc:  # KilledWorker, lost connection, ...
                    outcome = _infra_failure(task, f"{type(exc).__name__}: {exc}")
                fut.release()
                on_outcome(outcome)
                submit()
        except KeyboardInterrupt:
            client.cancel(list(ac.futures))
            raise

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def make_executor(name: str = "process", *, workers: int | None = None, address: str | None = None,
                  transfer: str | None = None, start_method: str = "forkserver") -> Any:
    """An executor by name: ``process`` (default), ``dask`` or ``serial``."""
    if name not in EXECUTORS:
        raise CampaignError(f"executor: unknown {name!r}; allowed: {', '.join(EXECUTORS)}", field="executor")
    if address is not None and name != "dask":
        raise CampaignError("address: only with executor dask", field="address")
    if name == "dask":
        return DaskExecutor(address=address, workers=workers, transfer=transfer)
    if transfer not in (None, "shared"):
        raise CampaignError(f"transfer: {transfer} needs executor dask; {name} writes bags in place", field="transfer")
    if name == "serial":
        return SerialExecutor()
    return LocalPoolExecutor(workers=workers, start_method=start_method)
