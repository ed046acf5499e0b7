"""A progress display for long runs (``adaptpnp bench``, ``bench-twin``): a bar with an ETA on a terminal,
plain lines otherwise.

On a terminal (the bar's stream, stderr, is a TTY) each finished item's line is printed as usual and a bar
``[#####.....]  5/16  31%  elapsed 0:42  ETA 1:32`` is redrawn below it. Elsewhere (CI logs, pipes) no
control characters are written: each line gets ``ETA m:ss`` appended. The ETA is the mean time per item so
far times the items left.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO


def clock_text(seconds: float) -> str:
    """``m:ss`` (``h:mm:ss`` past an hour)."""
    s = round(max(0.0, seconds))
    h, rest = divmod(s, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    """Counts ``total`` items; :meth:`advance` prints an item's line and updates the bar or the ETA."""

    def __init__(
        self,
        total: int,
        label: str = "",
        *,
        echo: Callable[[str], None] = print,
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
        width: int = 30,
    ) -> None:
        self.total = max(0, total)
        self.label = label
        self.echo = echo
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.clock = clock
        self.width = width
        self.done = 0
        self.started = clock()
        self._drawn = False

    def eta_s(self) -> float | None:
        """Seconds left at the pace so far (None before the first item)."""
        if self.done == 0:
            return None
        return (self.clock() - self.started) / self.done * max(0, self.total - self.done)

    def bar(self) -> str:
        """The bar line (without control characters)."""
        frac = self.done / self.total if self.total else 1.0
        filled = round(frac * self.width)
        eta = self.eta_s()
        return (
            f"{self.label + ' ' if self.label else ''}[{'#' * filled}{'.' * (self.width - filled)}] "
            f"{self.done}/{self.total} {frac:4.0%}  elapsed {clock_text(self.clock() - self.started)}  "
            f"ETA {'-' if eta is None else clock_text(eta)}"
        )

    def _clear(self) -> None:
        if self.tty and self._drawn:
            self.stream.write("\r\x1b[2K")
            self.stream.flush()
            self._drawn = False

    def _draw(self) -> None:
        if self.tty:
            self.stream.write("\r\x1b[2K" + self.bar())
            self.stream.flush()
            self._drawn = True

    def start(self) -> Progress:
        """Show the empty bar (on a terminal)."""
        self._draw()
        return self

    def note(self, line: str) -> None:
        """Print a line that is not an item (the bar stays below it)."""
        self._clear()
        self.echo(line)
        self._draw()

    def advance(self, line: str | None = None, n: int = 1) -> None:
        """``n`` more items done; print ``line`` (with the ETA appended off a terminal)."""
        self.done = min(self.total, self.done + n) if self.total else self.done + n
        self._clear()
        if line is not None:
            if self.tty:
                self.echo(line)
            else:
                eta = self.eta_s()
                self.echo(f"{line}  ETA {clock_text(eta)}" if eta is not None and self.done < self.total else line)
        self._draw()

    def close(self) -> None:
        """Leave the final bar on its own line (on a terminal)."""
        if self.tty and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False
