"""Signals: SIGTERM like Ctrl-C, and a signal during a save held until the file is whole (issue 9, item 2)."""
from __future__ import annotations

import signal

import pytest

from mmgen.runtime.base.signals import Terminated, signals_deferred, stop_on_signals


# ------------------------------------------------------------ item 2: signals
# signal.raise_signal delivers to this thread and runs the Python handler
# before it returns, so each line below sees the signal's effect at once (os.kill
# to the own pid may be taken by another thread of the process and handled
# later, which a sleep after it only guessed at).

def test_signals_deferred_holds_a_signal_until_the_block_ends(sigint_default):
    done = []
    with pytest.raises(KeyboardInterrupt):
        with signals_deferred() as pending:
            signal.raise_signal(signal.SIGINT)
            signal.raise_signal(signal.SIGTERM)
            done.append("saved")
            assert pending == [signal.SIGINT, signal.SIGTERM]
    assert done == ["saved"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_stop_on_signals_raises_terminated_for_sigterm_and_records_the_rest(sigint_default):
    with stop_on_signals() as received:
        with pytest.raises(Terminated):               # before the run: at once
            signal.raise_signal(signal.SIGTERM)
        signal.raise_signal(signal.SIGINT)          # recorded: the command is already stopping
        assert received.signal == signal.SIGTERM and received.held == [signal.SIGINT]
        received.release()
        assert received.exit_status() == 143
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


def test_during_the_run_the_signal_is_raised_by_the_progress_call_only(sigint_default):
    seen = []
    with stop_on_signals() as received:
        progress = received.running(seen.append)
        progress.update(1.0)
        signal.raise_signal(signal.SIGTERM)         # recorded, not raised here
        signal.raise_signal(signal.SIGINT)
        with pytest.raises(Terminated):
            progress.update(2.0)
        progress.update(3.0)                        # raised once: the integrator is stopping
        received.hold()
        received.release()
    assert seen == [1.0, 2.0, 3.0] and received.exit_status() == 143 and received.held == [signal.SIGINT]


def test_a_first_signal_during_the_save_waits_for_it_and_one_after_the_save_raises(sigint_default):
    with stop_on_signals() as received:
        received.running()
        received.hold()
        signal.raise_signal(signal.SIGINT)          # the save goes on
        received.release()
        assert received.signal == signal.SIGINT and received.exit_status() == 130
    with stop_on_signals() as received:
        received.running()
        received.hold()
        received.release()
        with pytest.raises(KeyboardInterrupt):      # drawing figures: stops at once
            signal.raise_signal(signal.SIGINT)


def test_a_sigterm_decides_the_exit_status_even_after_a_ctrl_c(sigint_default):
    with stop_on_signals() as received:
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
        assert received.exit_status() == 130
        signal.raise_signal(signal.SIGTERM)          # recorded: a supervisor asked the command to end
        assert received.exit_status() == 143
