"""Finishing a recording on SIGINT and SIGTERM in a plain (non-rclpy) loop.

A signal handler must not write the file itself (it may interrupt a write half-way). Instead,
:class:`StopRequest` turns SIGINT and SIGTERM into a flag the loop polls; the loop then leaves
its ``with`` block and the writer's ``finish()`` writes the summary and index::

    with StopRequest() as stop, RunRecorder(...) as recorder:
        for step in steps:
            if stop.requested:
                break
            ...

A second SIGINT while stopping raises KeyboardInterrupt as usual. rclpy nodes do not need this:
rclpy's own handlers shut the context down, spinning returns, and the node finishes its
recorder in ``destroy_node``.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Sequence
from types import FrameType, TracebackType
from typing import Any


class StopRequest:
    """Context manager: while active, the given signals request a stop instead of killing."""

    def __init__(self, signals: Sequence[int] = (signal.SIGINT, signal.SIGTERM)):
        self.signals = tuple(signals)
        self.signum: int | None = None
        self._event = threading.Event()
        self._previous: dict[int, Any] = {}

    @property
    def requested(self) -> bool:
        return self._event.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until a stop is requested or ``timeout`` s pass; True if requested."""
        return self._event.wait(timeout)

    def request(self, signum: int | None = None) -> None:
        self.signum = signum
        self._event.set()

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        if self._event.is_set() and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.request(signum)

    def __enter__(self) -> StopRequest:
        if threading.current_thread() is threading.main_thread():
            for sig in self.signals:
                self._previous[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)
        self._previous.clear()
