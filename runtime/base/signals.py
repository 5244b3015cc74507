"""Ctrl-C and SIGTERM for the commands: a run stops the same way for both, a save is never cut.

Two context managers, for the main thread of a command (elsewhere they do
nothing, as Python only delivers signals there):

- :func:`stop_on_signals` gives SIGTERM the meaning of Ctrl-C and records
  which came first, for the exit status 128 + signal (130, 143) that shells
  expect (143 whenever a SIGTERM came).  Where the first one acts depends
  on the phase:

  * before the run (loading, compiling): it raises KeyboardInterrupt (for
    SIGTERM :class:`Terminated`, a KeyboardInterrupt) at once;
  * during the run (:meth:`Received.running`): it is only recorded, and the
    progress object the integrator calls between steps raises it there.  A
    KeyboardInterrupt raised at an arbitrary point can land inside an import
    or a library's cleanup, where it turns into another exception and loses
    the run; raised from the progress call it always reaches the
    integrator's handler, which keeps every sample so far (status
    "interrupted");
  * after the run, while the command saves it (:meth:`Received.hold` until
    :meth:`Received.release`), a first signal waits for the save;
  * every signal after the first is only recorded: the command is already
    stopping (it saves the run so far and ends, drawing no figures), so
    pressing Ctrl-C again and again cannot lose the run or change the exit
    status on the way out.

- :func:`signals_deferred`: inside it SIGINT and SIGTERM are only recorded;
  when it ends the first one is delivered again.  For a save after a run
  that was not interrupted.  (The files themselves are written atomically,
  so even SIGKILL leaves the old file or the new one.)

- :func:`ctrl_c_between_steps`: the same phases for ``simulate()`` called
  from Python (a notebook, a campaign run in process), where Ctrl-C is
  Python's own KeyboardInterrupt: it is raised between steps only, so it
  never lands after the integrator's loop, in its tail or in the
  accounting, where the run would be lost with nothing to show for it.

A stop signal that is ignored when they start stays ignored.  That is how a
shell starts ``command &`` in a script (no job control): SIGINT ignored, as
the terminal's Ctrl-C reaches every process of the foreground group and the
shell shields the background commands from it on purpose.  Python itself
keeps such a SIGINT ignored, so every mmgen command behaves the same (the
campaign and tune commands rely on Python's handler); SIGTERM (``kill``)
stops such a command as usual.
"""
from __future__ import annotations

import signal
import sys
import threading
from contextlib import contextmanager
from typing import Iterator

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C raises KeyboardInterrupt."""


def _interrupt(signum: int) -> KeyboardInterrupt:
    return Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


class Received:
    """The stop signals seen inside :func:`stop_on_signals`: the first (None: none), those held after it."""

    def __init__(self):
        self.signal: int | None = None
        self.held: list[int] = []
        self.seen: set[int] = set()
        self.phase = "setup"             # setup -> running -> holding -> released
        self._raised_in_run = False

    def exit_status(self, default: int = 128 + signal.SIGINT) -> int:
        """128 + the signal's number, the shell's convention for "stopped by a signal".

        SIGTERM wins over SIGINT whenever both came: a supervisor asked the
        command to end, and when both are pending at once Python runs the
        handlers in signal-number order, so "first" cannot be told anyway.
        """
        from mmgen.exits import stopped_by

        if signal.SIGTERM in self.seen:
            return stopped_by(signal.SIGTERM)
        return stopped_by(self.signal) if self.signal is not None else default

    def handle(self, signum: int) -> None:
        self.seen.add(signum)
        if self.signal is not None:
            self.held.append(signum)      # the command is already stopping: nothing more to interrupt
            return
        self.signal = signum
        if self.phase in ("running", "holding"):
            return                        # raised by the next progress call, or the save ends first
        raise _interrupt(signum)

    def running(self, progress=None):
        """A progress object for the integrator: passes positions on to ``progress`` (an object
        with ``.update(t)``, a callable or None) and raises the stop signal there."""
        self.phase = "running"
        received = self

        class Progress:
            def update(self, value):
                if progress is not None:
                    progress.update(value) if hasattr(progress, "update") else progress(value)
                if received.signal is not None and not received._raised_in_run:
                    received._raised_in_run = True
                    raise _interrupt(received.signal)

        return Progress()

    def hold(self) -> None:
        """After the run: a first signal waits until :meth:`release`."""
        self.phase = "holding"

    def release(self) -> None:
        """Stop holding (the run is saved); from now on a first signal raises at once."""
        self.phase = "released"


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _handled() -> list[int]:
    """The stop signals to take over: those not ignored by whoever started the command (module docstring)."""
    return [s for s in STOP_SIGNALS if signal.getsignal(s) is not signal.SIG_IGN]


def _take_over(signals, record) -> dict:
    """Send each of ``signals`` to ``record(signum)``; returns the handlers replaced, for :func:`_restore`."""
    return {s: signal.signal(s, lambda signum, frame: record(signum)) for s in signals}


def _restore(previous: dict) -> None:
    for s, handler in previous.items():
        signal.signal(s, handler)


def _ignore_from_now(signals) -> None:
    """Leave ``signals`` ignored, and drop CPython's report of one caught on the way.

    A signal caught by the C handler just before the handler changes to
    SIG_IGN finds SIG_IGN when its turn comes, and CPython reports it through
    ``sys.unraisablehook`` as "OSError: Signal 2 ignored due to race
    condition", with a traceback, on the way out of a command stopped cleanly
    (the suite's storm of Ctrl-C hit it in one of four full runs).  Ignoring it
    is what the command wants, so that report, and only it, is dropped.
    Blocking the signals meanwhile would not do: the mask is per thread, and
    another thread catches them.  Nor would a Python no-op handler instead of
    SIG_IGN: at exit the interpreter resets its handlers to the default, and
    the next Ctrl-C kills it.
    """
    reports = {f"Signal {int(s)} ignored due to race condition" for s in signals}
    previous_hook = sys.unraisablehook

    def hook(unraisable):
        if not (isinstance(unraisable.exc_value, OSError) and str(unraisable.exc_value) in reports):
            previous_hook(unraisable)

    sys.unraisablehook = hook
    for s in signals:
        signal.signal(s, signal.SIG_IGN)


@contextmanager
def stop_on_signals(ignore_after: bool = False) -> Iterator[Received]:
    """SIGINT and SIGTERM stop the command as described above; yields the :class:`Received` record.

    ``ignore_after``: once a signal was received, leave both ignored instead of
    restoring the previous handlers (a command that is returning its exit
    status should not be killed on its way out by the next Ctrl-C).
    """
    received = Received()
    if not _main_thread():
        yield received
        return
    previous = _take_over(_handled(), received.handle)
    try:
        yield received
    finally:
        if ignore_after and received.signal is not None:
            _ignore_from_now(list(previous))
        else:
            _restore(previous)


@contextmanager
def ctrl_c_between_steps() -> Iterator[Received | None]:
    """Python's Ctrl-C phased like :func:`stop_on_signals`'s, for the time of one ``simulate()`` call.

    Yields a :class:`Received` (SIGINT only: SIGTERM keeps its meaning), or
    None where another handler is in charge (a command's, or SIGINT
    ignored) or off the main thread: then it does nothing.
    """
    if not _main_thread() or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield None
        return
    received = Received()
    previous = _take_over([signal.SIGINT], received.handle)
    try:
        yield received
    finally:
        _restore(previous)


@contextmanager
def signals_deferred() -> Iterator[list]:
    """SIGINT and SIGTERM are held until the block ends, then the first is delivered again.

    Yields the list of signals held so far.
    """
    pending: list[int] = []
    if not _main_thread():
        yield pending
        return
    previous = _take_over(_handled(), pending.append)
    try:
        yield pending
    finally:
        _restore(previous)
        if pending:
            signal.raise_signal(pending[0])
