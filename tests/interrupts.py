"""A SIGTERM delivered while a campaign's first finished run is being synced to disk (tests of interruption)."""

import os
import signal
import time


def sigterm_after_first_sync(monkeypatch):
    """Make the first `os.fsync` send this process a SIGTERM once it has synced, and wait for the handler; returns
    the real `os.fsync`, to put back with `monkeypatch.setattr(os, "fsync", real)`."""
    real, calls = os.fsync, []

    def synced_then_killed(fd):
        real(fd)
        calls.append(fd)
        if len(calls) == 1:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.5)  # the handler runs before this returns, unless it is held

    monkeypatch.setattr(os, "fsync", synced_then_killed)
    return real
