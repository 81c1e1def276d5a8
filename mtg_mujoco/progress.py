"""Progress of a command's jobs on stderr, with the time left.

On a terminal one line is redrawn a few times a second: a bar per method (or one bar for a
study's many runs), the time taken and the time left. Elsewhere (a log, CI) plain lines are
written as each job passes a quarter of its way, or, for many runs, each tenth of them. With
`quiet`, nothing. The time left is the time taken so far times what is left over what is done.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence

MANY = 4  # more jobs than this: one bar for all of them
WIDTH = 12  # characters of a bar
REDRAW = 0.25  # s between redraws on a terminal


def clock(seconds: float) -> str:
    """A duration as 42 s, 3 min 05 s or 1 h 02 min."""
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


def bar(f: float) -> str:
    n = int(round(WIDTH * min(max(f, 0.0), 1.0)))
    return "[" + "#" * n + "-" * (WIDTH - n) + "]"


class Progress:
    """Called with every job's fraction done (run_jobs' `progress`); `labels`: the jobs' names
    (set later by a study, which knows them only when it has planned its runs)."""

    def __init__(self, labels: Sequence[str] = (), stream=None, quiet: bool = False):
        self.labels, self.stream, self.quiet = list(labels), stream or sys.stderr, quiet
        self.tty = self.stream.isatty()
        self.start = time.perf_counter()
        self.said: set = set()  # the milestones written (plain lines)
        self._drawn = -1.0

    def left(self, fractions: Sequence[float]) -> str:
        """The time left, from the mean fraction done ('?' until 2% is); a job's own when its
        fraction alone is given."""
        f = sum(fractions) / max(len(fractions), 1)
        if f < 0.02:
            return "?"
        return clock((time.perf_counter() - self.start) * (1 - f) / f)

    def __call__(self, fractions: Sequence[float]) -> None:
        if self.quiet or not len(fractions):
            return
        fractions = [min(max(float(f), 0.0), 1.0) for f in fractions]
        if self.tty:
            self._draw(fractions)
        elif len(fractions) > MANY:
            self._lines_many(fractions)
        else:
            self._lines(fractions)
        self.stream.flush()

    def _draw(self, fractions: list[float]) -> None:
        now = time.perf_counter()
        if now - self._drawn < REDRAW and not all(f >= 1 for f in fractions):
            return
        self._drawn = now
        taken = clock(now - self.start)
        if len(fractions) > MANY:
            done = sum(f >= 1 for f in fractions)
            parts = [f"{done}/{len(fractions)} runs {bar(sum(fractions) / len(fractions))}"]
        else:
            labels = self.labels or [f"job {i}" for i in range(len(fractions))]
            parts = [f"{lab} {bar(f)} {100 * f:3.0f}%" for lab, f in zip(labels, fractions)]
        self.stream.write("\r" + " | ".join(parts) + f"  {taken}, ~{self.left(fractions)} "
                          "left\x1b[K")

    def _lines(self, fractions: list[float]) -> None:
        taken = clock(time.perf_counter() - self.start)
        for i, f in enumerate(fractions):
            label = self.labels[i] if i < len(self.labels) else f"job {i}"
            quarter = int(4 * f + 1e-9)  # 0..4
            if quarter and (i, quarter) not in self.said:
                self.said |= {(i, q) for q in range(1, quarter + 1)}
                if quarter < 4:  # its own time left (the jobs run side by side)
                    self.stream.write(f"{label}: {25 * quarter}% ({taken}, "
                                      f"~{self.left([f])} left)\n")
                else:
                    self.stream.write(f"{label}: done ({taken})\n")

    def _lines_many(self, fractions: list[float]) -> None:
        n = sum(f >= 1 for f in fractions)
        tenth = 10 * n // len(fractions)
        if n and tenth not in self.said:
            self.said.add(tenth)
            taken = clock(time.perf_counter() - self.start)
            self.stream.write(f"{n}/{len(fractions)} runs done ({taken}, "
                              f"~{self.left(fractions)} left)\n")

    def end(self) -> None:
        if self.tty and not self.quiet and self._drawn >= 0:
            self.stream.write("\n")
            self.stream.flush()
