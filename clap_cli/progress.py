"""Progress of the long commands (collect, export, evaluate, the trainings). On a terminal, a rich bar redrawn
in place; in a log file or a pipe, where such a bar shows nothing until the command ends, a plain line every
PLAIN_EVERY_S seconds and a last one at the end, as accelerate and LeRobot log:

    evaluate 184/276 success 41%, 13.2 ep/min, 0:13:56 elapsed
"""

from __future__ import annotations

import time

from rich.console import Console
from rich.markup import escape
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, ProgressColumn, TextColumn, TimeElapsedColumn,
                           TimeRemainingColumn)

PLAIN_EVERY_S = 30.0


class _PerMinute(ProgressColumn):
    def __init__(self, unit: str):
        super().__init__()
        self.unit = unit

    def render(self, task):
        return f"{task.speed * 60:.1f} {self.unit}/min" if task.speed else f"- {self.unit}/min"


def _clock(seconds: float) -> str:
    minutes, s = divmod(int(seconds), 60)
    return f"{minutes // 60}:{minutes % 60:02d}:{s:02d}"


class ProgressLine:
    """`with ProgressLine(console, "evaluate", per_minute="ep") as line: line.update(done, total, "success 40%")`;
    `per_minute` names the unit whose rate is shown (None: the status carries its own rate)."""

    def __init__(self, console: Console, title: str, per_minute: str | None = None):
        self.console, self.title, self.per_minute = console, title, per_minute
        self.completed, self.total, self.status = 0, None, ""
        self._bar = None

    def __enter__(self) -> "ProgressLine":
        self._start = self._last = time.monotonic()
        if self.console.is_terminal:
            columns = [TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                       TextColumn("{task.fields[status]}"), *([_PerMinute(self.per_minute)] if self.per_minute else []),
                       TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn()]
            self._bar = Progress(*columns, console=self.console)
            self._bar.__enter__()
            self._task = self._bar.add_task(escape(self.title), total=None, status="")
        return self

    def update(self, completed: int, total: int | None, status: str = "") -> None:
        self.completed, self.total, self.status = completed, total, status
        if self._bar is not None:
            self._bar.update(self._task, completed=completed, total=total, status=escape(status))
        elif time.monotonic() - self._last >= PLAIN_EVERY_S:
            self._print_line()

    def __exit__(self, kind, error, trace) -> None:
        if self._bar is not None:
            self._bar.__exit__(kind, error, trace)
        elif kind is None:
            self._print_line()

    def _print_line(self) -> None:
        elapsed = time.monotonic() - self._start
        rate = f", {60 * self.completed / elapsed:.1f} {self.per_minute}/min" if self.per_minute and elapsed > 0 else ""
        total = "?" if self.total is None else self.total
        status = f" {self.status}" if self.status else ""
        self.console.print(escape(f"{self.title} {self.completed}/{total}{status}{rate}, {_clock(elapsed)} elapsed"),
                           soft_wrap=True, highlight=False)
        self._last = time.monotonic()
