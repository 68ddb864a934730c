"""Ctrl-C and SIGTERM: a command stops within STOP_S of the first one, whatever it is blocked
in, with every file it wrote whole (they are written atomically).

``install`` (``cli.main_guard``) makes either signal raise KeyboardInterrupt where the main
thread is and records it (``signalled``). Inside ``stop_on_signals`` it only records it:
``simulate`` asks between chunks of the compiled loop and keeps what it simulated; but in a
Python controller's code (called through ``user_code``) it raises there too, so that a
controller stuck in ``step`` stops the run at that sample. A Python signal handler runs only
when the main thread returns to Python, so a watchdog thread, woken by the signal itself
(``signal.set_wakeup_fd``: the C handler writes to it wherever the main thread is), ends the
process and its child processes GRACE_S after the first signal if it is still running, or at
once on a second one; ``keeping`` holds it off while what was finished is written. The
process's own command ends there (``end_process``): Python's teardown of its modules, which
no thread outlives, is not waited for.
"""

from __future__ import annotations

import atexit
import multiprocessing
import os
import select
import signal
import sys
import threading
import time
from contextlib import contextmanager

GRACE_S = 1.5          # from the first signal to the watchdog's end of the process
STOP_S = 2.0           # what the README promises: GRACE_S and the kill of the children
EXIT_INTERRUPTED = 130
STOPS = (signal.SIGINT, signal.SIGTERM)

_SIGNALLED: list[int] = []
_state = {"deferred": False, "keeping": False, "said": False}


_QUIET: set = set()    # code of hdsim's Python called back from compiled code


def quiet(function):
    """Decorator: in ``function`` (Python the compiled loop calls back) a signal only records,
    even where not deferred: an exception there would be lost in the callback. It reads
    ``signals_since`` itself."""
    _QUIET.add(function.__code__)
    return function


def user_code(function, *args):
    """``function(*args)``, where a signal raises KeyboardInterrupt even if deferred or
    quiet: a Python controller's code, which may never return on its own."""
    return function(*args)


def _raises_in(frame) -> bool:
    """Whether a signal raises where the main thread is: the innermost of user_code (yes)
    and a quiet function (no) on its stack decides, else whether it is deferred."""
    while frame is not None:
        if frame.f_code is user_code.__code__:
            return True
        if frame.f_code in _QUIET:
            return False
        frame = frame.f_back
    return not _state["deferred"]


def interrupt(signum, frame) -> None:
    """The handler of SIGINT and SIGTERM: record, and raise KeyboardInterrupt where
    ``_raises_in`` says. The frame tells where the main thread is: no flag to set and clear
    around the user's code, which a signal at the wrong moment could leave set."""
    _SIGNALLED.append(signum)
    if _raises_in(frame):
        raise KeyboardInterrupt


def _recorded(signum, frame) -> None:
    """The handler while the process ends after a signal: record, raise nothing."""
    _SIGNALLED.append(signum)


def signals_since(start: int) -> bool:
    """Whether a signal came since ``count()`` was ``start``."""
    return len(_SIGNALLED) > start


def count() -> int:
    return len(_SIGNALLED)


def signalled() -> bool:
    """Whether SIGINT or SIGTERM came since ``install``. The KeyboardInterrupt it raised can
    be lost: raised inside a finalizer (a figure's, say), Python only prints it; code that
    runs long Python work between waits asks this after it."""
    return bool(_SIGNALLED)


class _Watchdog:
    """A daemon thread reading the signals' wakeup pipe (one per process)."""

    def __init__(self):
        self.read_fd, self.write_fd = os.pipe()
        os.set_blocking(self.write_fd, False)
        threading.Thread(target=self._watch, name="hdsim signal watchdog", daemon=True).start()

    def _stop_in(self, data: bytes) -> bool:
        return any(b in STOPS for b in data)

    def _watch(self) -> None:
        while not self._stop_in(os.read(self.read_fd, 512)):
            pass
        deadline = time.monotonic() + GRACE_S
        why = f"still busy {GRACE_S:g} s after the signal"
        while time.monotonic() < deadline or _state["keeping"]:
            if _state["keeping"]:
                deadline = time.monotonic() + GRACE_S
            ready, _, _ = select.select([self.read_fd], [], [], 0.05)
            if ready and self._stop_in(os.read(self.read_fd, 512)):
                why = "a second signal"                 # at once
                break
        if not _state["said"]:
            print(f"interrupted: {why}, stopped at once (the files written so far are whole; "
                  "the work under way is lost)", file=sys.stderr, flush=True)
        kill_children()
        os._exit(EXIT_INTERRUPTED)


_watchdog: list[_Watchdog] = []


def kill_children() -> None:
    """This process's multiprocessing children (a local dask cluster's workers, a compile's
    child) killed: after a signal, rather than closed, which waits for the work under way."""
    for child in multiprocessing.active_children():
        child.kill()


def install() -> int:
    """Handlers for SIGTERM and SIGINT (where SIGINT is not ignored, as in a background job
    of a non-interactive shell), the record cleared, the watchdog armed; returns the wakeup
    fd it replaced, for ``uninstall``."""
    _SIGNALLED.clear()
    _state["said"] = False
    signal.signal(signal.SIGTERM, interrupt)
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, interrupt)
    if not _watchdog:
        _watchdog.append(_Watchdog())
    return signal.set_wakeup_fd(_watchdog[0].write_fd, warn_on_full_buffer=False)


def uninstall(previous_fd: int) -> None:
    """Disarm the watchdog (a command that ended without a signal, called in a process that
    goes on: a test's); after a signal it stays armed, for a process stuck on its way out."""
    if not signalled():
        signal.set_wakeup_fd(previous_fd)


def said() -> None:
    """The command has said how it was interrupted: the watchdog ends a slow exit silently."""
    _state["said"] = True


THREADS_WAIT_S = 2.0   # what a finished command waits for threads still running at its end


def end_process(code: int) -> int:
    """``code``, or, if a signal stopped the command (code EXIT_INTERRUPTED), the end of the
    process: atexit's handlers (what libraries hold open is flushed), stdout and stderr
    flushed, then ``os._exit``. The interpreter's own teardown is skipped: its garbage
    collection of every module took 2.4-3.7 s of a compare's stop on a loaded machine, and
    the watchdog, a thread, no longer runs once it has begun, so nothing bounded it. So is
    it where threads other than daemons are still running THREADS_WAIT_S after the command
    (a Python controller's, which Python's exit would wait for for ever): said in one line.
    A signal while they are waited for ends the process at once."""
    if code != EXIT_INTERRUPTED or not signalled():
        try:
            left = _threads_left(THREADS_WAIT_S)
        except KeyboardInterrupt:
            left, code = [], EXIT_INTERRUPTED
            print("interrupted: while waiting for the threads still running", file=sys.stderr)
        if not left and code != EXIT_INTERRUPTED:
            return code
        if left:
            names = ", ".join(sorted({t.name for t in left}))
            print(f"note: {len(left)} thread(s) still running {THREADS_WAIT_S:g} s after the "
                  f"command ended ({names}; a Python controller's?) were not waited for",
                  file=sys.stderr)
    for s in (signal.SIGINT, signal.SIGTERM):     # the exit handlers run to their end: a
        if signal.getsignal(s) is interrupt:     # Ctrl-C raised in one printed a traceback;
            signal.signal(s, _recorded)         # the watchdog still ends a stuck exit
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):         # a closed pipe: nothing more to say there
            pass
    os._exit(code)


def _threads_left(wait_s: float) -> list[threading.Thread]:
    """The threads but daemons and this one still running after ``wait_s`` s of joining."""
    deadline = time.monotonic() + wait_s
    for thread in threading.enumerate():
        if thread is not threading.current_thread() and not thread.daemon:
            thread.join(max(0.0, deadline - time.monotonic()))
    return [t for t in threading.enumerate()
            if t is not threading.current_thread() and not t.daemon and t.is_alive()]


@contextmanager
def stop_on_signals():
    """Within the block SIGINT and SIGTERM only record (but in ``user_code``); yields the
    function that says whether one came since the block began (``simulate``'s ``stop``)."""
    start = count()
    previous = {s: signal.getsignal(s) for s in STOPS}
    for s, handler in previous.items():
        if handler is not signal.SIG_IGN:
            signal.signal(s, interrupt)
    was, _state["deferred"] = _state["deferred"], True
    try:
        yield lambda: signals_since(start)
    finally:
        _state["deferred"] = was
        for s, handler in previous.items():
            signal.signal(s, handler)


@contextmanager
def keeping():
    """Writing what was finished after a signal: the watchdog waits (a second signal still
    stops at once)."""
    was, _state["keeping"] = _state["keeping"], True
    try:
        yield
    finally:
        _state["keeping"] = was
