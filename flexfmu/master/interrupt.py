"""Stopping a run cleanly on SIGINT, SIGTERM and SIGHUP.

While `handling_signals()` is active (the CLI's run and sweep; `execute` too, when it is called in
the main thread and the handlers are Python's defaults), the first of these signals is only
recorded and told to the executions that listen (`telling`: an execution's `stop`), whose step
loop stops at the next tick boundary; every FMU is released as FMI
allows, every recorded row is kept, the CSV ends with '# INTERRUPTED at t=... by SIGTERM', and
RunInterrupted is raised. FMU code is never interrupted half-way by the first signal. A second
signal raises RunInterrupted at once, wherever the run is; rows already written stay whole.
The CLI exits with 128 + the signal's number (130, 143, 129) and one line, no traceback.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from typing import Any

SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))

pending: signal.Signals | None = None  # the first signal received while handling, until it is dealt with
_depth = 0
_listeners: list[Callable[[signal.Signals], None]] = []  # told of the first signal: an execution's stop()


class RunInterrupted(KeyboardInterrupt):
    """The run was stopped by a signal; `result` holds what was recorded (set by `execute`)."""

    def __init__(self, signum: int, time: float | None = None):
        self.signum = signal.Signals(signum)
        self.time = time
        self.result: Any = None
        super().__init__(f"interrupted by {self.signum.name}" + (f" at t={time:.9g} s" if time is not None else ""))

    @property
    def exit_code(self) -> int:
        return 128 + int(self.signum)


def _handler(signum: int, frame: Any) -> None:
    global pending
    if pending is None:
        pending = signal.Signals(signum)
        for stop in list(_listeners):
            stop(pending)
        return
    raise RunInterrupted(signum)  # a second signal: stop now


@contextlib.contextmanager
def telling(stop: Callable[[signal.Signals], None]) -> Iterator[None]:
    """While inside, the first signal handled calls `stop(signal)` (at once, if one is pending)."""
    _listeners.append(stop)
    try:
        if pending is not None:
            stop(pending)
        yield
    finally:
        _listeners.remove(stop)


@contextlib.contextmanager
def handling_signals(only_if_default: bool = False) -> Iterator[bool]:
    """Record SIGINT, SIGTERM and SIGHUP instead of dying of them; yields whether it handles them
    (only in the main thread; with `only_if_default`, only where no one else set a handler)."""
    global pending, _depth
    if threading.current_thread() is not threading.main_thread():
        yield False
        return
    if _depth:
        _depth += 1
        try:
            yield True
        finally:
            _depth -= 1
        return
    defaults = (signal.default_int_handler, signal.SIG_DFL, None)
    saved = {s: signal.getsignal(s) for s in SIGNALS}
    if only_if_default and any(h not in defaults for h in saved.values()):
        yield False
        return
    pending, _depth = None, 1
    for s in SIGNALS:
        signal.signal(s, _handler)
    try:
        yield True
    finally:
        for s, h in saved.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)
        pending, _depth = None, 0
