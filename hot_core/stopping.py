"""Clean stops on SIGINT and SIGTERM for long-running commands and the ROS nodes.

    stop = stop_on_signals()       # in the main thread, before the work starts
    while not stop.is_set(): ...   # finish what is in hand, close stores, exit 0

A handler only sets an event: no exception lands in the middle of a publish or
a store write, so nothing prints a traceback and every store is closed. A
second signal while stopping ends the process at once (exit 130 for SIGINT, 143
for SIGTERM), as a user pressing Ctrl-C twice expects.
"""
from __future__ import annotations

import os
import signal
import threading

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def stop_on_signals(signals=STOP_SIGNALS, on_stop=None) -> threading.Event:
    """Install handlers that set (and return) an Event; on_stop(signum) is called once, first."""
    event = threading.Event()

    def handler(signum, frame):
        if event.is_set():
            os._exit(128 + signum)
        event.set()
        if on_stop is not None:
            on_stop(signum)

    for s in signals:
        signal.signal(s, handler)
    return event
