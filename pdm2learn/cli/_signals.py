"""Ctrl-C with worker processes: the command stops, the workers stay quiet.

A Ctrl-C on a terminal sends SIGINT to every process of the foreground group,
so joblib's worker processes get it too; one still importing its modules
prints a traceback of its own before the command's one-line "interrupted".
A blocked signal stays blocked across ``fork`` and ``exec``, so workers started
while the main thread blocks SIGINT never see it. The command still does: the
kernel hands a process-wide signal to a thread that does not block it (here a
thread that only waits), and Python runs its handler, KeyboardInterrupt, in
the main thread, as soon as that thread runs Python code again (joblib waits
for results in short sleeps).
"""

import contextlib
import signal
import threading

__all__ = ["workers_ignore_ctrl_c"]


@contextlib.contextmanager
def workers_ignore_ctrl_c():
    """Within the block, processes started by this thread do not get SIGINT."""
    if not hasattr(signal, "pthread_sigmask"):  # not POSIX: nothing to do
        yield
        return
    # Starting multiprocessing's resource tracker (joblib's workers need it)
    # unblocks SIGINT on Python < 3.13 (SIG_UNBLOCK, not a restore): start it
    # before the block, so it cannot undo it later.
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    done = threading.Event()
    receiver = threading.Thread(target=done.wait, name="pdm2-ctrl-c", daemon=True)
    receiver.start()  # before the block, so this thread keeps SIGINT unblocked
    before = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before)
        done.set()
