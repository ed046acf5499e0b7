"""The bench progress display: a redrawn bar with an ETA on a terminal, plain lines with the ETA otherwise."""

from __future__ import annotations

import io

from adaptpnp_cli.progress import Progress, clock_text


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_plain_lines_get_the_eta_and_no_control_characters() -> None:
    lines: list[str] = []
    clock = Clock()
    stream = io.StringIO()
    p = Progress(4, "trials", echo=lines.append, stream=stream, clock=clock).start()
    clock.t += 10
    p.advance("[1/4] box ok")
    clock.t += 10
    p.advance("[2/4] box ok")
    clock.t += 20
    p.advance("[3/4] book ok")
    p.advance("[4/4] book ok")
    p.close()
    assert lines == ["[1/4] box ok  ETA 0:30", "[2/4] box ok  ETA 0:20", "[3/4] book ok  ETA 0:13", "[4/4] book ok"]
    assert stream.getvalue() == ""


def test_terminal_bar_is_redrawn_below_the_lines() -> None:
    lines: list[str] = []
    clock = Clock()
    tty = Tty()
    p = Progress(2, "trials", echo=lines.append, stream=tty, clock=clock, width=10).start()
    assert "[..........] 0/2" in tty.getvalue() and "ETA -" in tty.getvalue()
    clock.t += 5
    p.advance("first")
    assert lines == ["first"]  # no ETA in the line: the bar has it
    assert tty.getvalue().endswith("trials [#####.....] 1/2  50%  elapsed 0:05  ETA 0:05")
    assert "\r\x1b[2K" in tty.getvalue()
    p.advance("second")
    p.close()
    assert tty.getvalue().endswith("2/2 100%  elapsed 0:05  ETA 0:00\n")


def test_clock_text() -> None:
    assert clock_text(0) == "0:00" and clock_text(61.4) == "1:01" and clock_text(3725) == "1:02:05"
