"""A test that must fail instead of hanging (reading a FIFO, a device, a lock held elsewhere)."""
from __future__ import annotations

import signal
import threading
from contextlib import contextmanager


@contextmanager
def deadline(seconds: int = 20):
    """TimeoutError when the block runs longer than ``seconds``: SIGALRM, so the main thread only."""
    def expire(*_):
        raise TimeoutError(f"took longer than {seconds} s")
    assert threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
