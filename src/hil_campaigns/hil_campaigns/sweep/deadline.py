"""A wall-clock limit on one run: :func:`deadline` raises :class:`RunTimeout` in the running thread."""

from __future__ import annotations

import contextlib
import ctypes
import signal
import threading
from collections.abc import Iterator
from typing import Any

__all__ = ["RunTimeout", "deadline"]


class RunTimeout(Exception):  # noqa: N818 - the name a user reads in the index's error column
    """A run went past its sweep's ``timeout_s``."""


@contextlib.contextmanager
def deadline(timeout_s: float) -> Iterator[None]:
    """Raise :class:`RunTimeout` in this thread once ``timeout_s`` wall seconds have passed.

    In a process's main thread (the pool's workers, the serial executor) a ``SIGALRM`` timer; in any
    other thread (a Dask worker's task thread) a watchdog thread sets the exception asynchronously
    (``PyThreadState_SetAsyncExc``). Either way it arrives at the next Python bytecode: a compiled
    kernel finishes its call first, a sleep or blocking read is interrupted by the signal. A pending
    exception is cleared on the way out, so nothing fires after the block.
    """
    if not timeout_s:
        yield
        return
    message = f"the run took longer than the sweep's timeout_s = {timeout_s:g} s (wall clock)"
    if threading.current_thread() is threading.main_thread() and hasattr(signal, "setitimer"):
        def on_alarm(signum: int, frame: Any) -> None:
            raise RunTimeout(message)

        previous = signal.signal(signal.SIGALRM, on_alarm)
        signal.setitimer(signal.ITIMER_REAL, timeout_s)
        try:
            yield
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, previous)
        return
    tid = ctypes.c_ulong(threading.get_ident())
    lock, state = threading.Lock(), {"done": False}

    def fire() -> None:
        with lock:
            if not state["done"]:
                ctypes.pythonapi.PyThreadState_SetAsyncExc(tid, ctypes.py_object(RunTimeout))

    timer = threading.Timer(timeout_s, fire)
    timer.daemon = True
    timer.start()
    try:
        try:
            yield
        except RunTimeout:
            raise RunTimeout(message) from None
    finally:
        with lock:
            state["done"] = True
        timer.cancel()
        ctypes.pythonapi.PyThreadState_SetAsyncExc(tid, None)  # drop one that has not arrived yet
