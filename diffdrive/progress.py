"""Progress of long work on a terminal: one line on stderr, rewritten at most every 0.5 s, and
nothing at all when stderr is not a terminal (logs and pipes stay clean).

A `Progress` is a callable ``(done, total, steps=None) -> None`` that only stores its arguments, so
that a run loop can call it on every control tick at the cost of one Python call; a background
thread formats and prints the line. Engines call it with the simulated time::

    def run(p, path, *, duration_s, ..., progress=None):
        ...
        for k in range(n_ticks + 1):
            ...
            if progress is not None:
                progress(k * dt_tick, duration_s, steps=sim.steps)

and the command wraps the run::

    with Progress("straight / mujoco") as progress:
        result = run(..., progress=progress)

Until the loop reports, the line shows the wall time only (the work is alive).
"""

from __future__ import annotations

import sys
import threading
import time

INTERVAL_S = 0.5  # s: at most this often a new line


class Progress:
    """``with Progress(label) as progress: ... progress(done, total, steps)``; `unit` names what
    `done` and `total` count (simulated seconds by default). `enabled`: default, stderr is a
    terminal."""

    def __init__(self, label: str, unit: str = "s simulated", stream=None, enabled: bool | None = None,
                 interval_s: float = INTERVAL_S) -> None:
        self.label, self.unit, self.interval_s = label, unit, interval_s
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = _is_terminal(self.stream) if enabled is None else enabled
        self.done: float | None = None
        self.total: float | None = None
        self.steps: int | None = None
        self._t0 = time.monotonic()
        self._last: tuple[float, float, int | None] | None = None  # wall, done, steps of the last line
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._width = 0

    def __call__(self, done: float, total: float, steps: int | None = None) -> None:
        self.done, self.total, self.steps = done, total, steps

    def line(self, now: float | None = None) -> str:
        """The progress line as it would be printed now."""
        now = time.monotonic() if now is None else now
        wall = now - self._t0
        if self.done is None or not self.total:
            return f"{self.label}: running, {wall:.0f} s wall"
        text = f"{self.label}: {self.done:.4g} of {self.total:.4g} {self.unit} ({100 * self.done / self.total:.0f} %)"
        if self._last is not None and now > self._last[0]:
            dt = now - self._last[0]
            if self.steps is not None and self._last[2] is not None:
                text += f", {(self.steps - self._last[2]) / dt:,.0f} steps/s"
            elif self.unit.startswith("s"):
                text += f", {(self.done - self._last[1]) / dt:.3g}x real time"
        return text + f", {wall:.0f} s wall"

    def show(self) -> None:
        now = time.monotonic()
        text = self.line(now)
        self._last = (now, self.done or 0.0, self.steps)
        pad = max(0, self._width - len(text))
        self._width = len(text)
        self.stream.write("\r" + text + " " * pad)
        self.stream.flush()

    def _loop(self) -> None:
        while not self._stop.wait(self.interval_s):
            self.show()

    def __enter__(self) -> Progress:
        if self.enabled:
            self._thread = threading.Thread(target=self._loop, name="diffdrive-progress", daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            if self._width:  # leave the terminal line empty for what follows
                self.stream.write("\r" + " " * self._width + "\r")
                self.stream.flush()


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
