"""Ctrl-C that is not lost: numba compiles the engines' kernels at import, inside ctypes callbacks
that print and ignore any exception, a KeyboardInterrupt included. The handler remembers the
interrupt, so the command can stop before any work starts (`check`)."""

from __future__ import annotations

import signal
import sys

_SEEN: list[bool] = []


def _on_sigint(signum, frame):
    _SEEN.append(True)
    raise KeyboardInterrupt


def _unraisable(unraisable) -> None:
    """A KeyboardInterrupt that a C callback could not raise is remembered, not printed."""
    if isinstance(unraisable.exc_value, KeyboardInterrupt):
        _SEEN.append(True)
        return
    sys.__unraisablehook__(unraisable)


def install() -> None:
    """Use the remembering SIGINT handler (in the main thread; elsewhere signals stay as they are)."""
    _SEEN.clear()
    sys.unraisablehook = _unraisable
    try:
        signal.signal(signal.SIGINT, _on_sigint)
    except ValueError:  # not the main thread
        pass


def check() -> None:
    """Raise KeyboardInterrupt if Ctrl-C came earlier, even if something swallowed it."""
    if _SEEN:
        raise KeyboardInterrupt
