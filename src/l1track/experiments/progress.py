"""One progress bar for long runs: a rich bar on stderr over a count of items, or nothing.

``reproduce`` (flights) and ``l1track sweep`` (chunks) both use :class:`ProgressBar`, so there is
one implementation of the bar. Disabled, it imports nothing and every method does nothing.

Example:
    >>> with ProgressBar(enabled=False, total=3, description="flights") as bar:
    ...     bar.advance(1)
    ...     bar.update(completed=3, total=3)
"""

from __future__ import annotations

from types import TracebackType
from typing import Any

__all__ = ["ProgressBar"]


class ProgressBar:
    """A rich progress bar on stderr: description, bar, done/total, a unit, and a time column.

    Args:
        enabled: draw the bar (False: a bar that does nothing; rich is not imported).
        total: number of items, or None while unknown.
        description: text left of the bar (changed by :meth:`stage`).
        unit: text right of done/total ("chunks"), or "" for none.
        show_remaining: show the estimated time remaining (default: the elapsed time).
    """

    def __init__(
        self,
        *,
        enabled: bool,
        total: int | None,
        description: str,
        unit: str = "",
        show_remaining: bool = False,
    ) -> None:
        self._bar: Any = None
        self._task: Any = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        columns: list[Any] = ["[progress.description]{task.description}", BarColumn()]
        columns.append(MofNCompleteColumn())
        if unit:
            columns.append(unit)
        columns.append(TimeRemainingColumn() if show_remaining else TimeElapsedColumn())
        self._bar = Progress(*columns, console=Console(stderr=True), transient=False)
        self._bar.start()
        self._task = self._bar.add_task(description, total=total)

    def stage(self, text: str) -> None:
        """Change the description (the stage of the run)."""
        if self._bar is not None:
            self._bar.update(self._task, description=text)

    def advance(self, k: int) -> None:
        """Mark ``k`` more items done."""
        if self._bar is not None:
            self._bar.advance(self._task, k)

    def grow(self, k: int) -> None:
        """Add ``k`` items to the total."""
        if self._bar is not None:
            total = self._bar.tasks[0].total or 0
            self._bar.update(self._task, total=total + k)

    def update(self, *, completed: int, total: int | None) -> None:
        """Set the items done and the total."""
        if self._bar is not None:
            self._bar.update(self._task, completed=completed, total=total)

    def close(self) -> None:
        """Stop drawing (the last state stays on screen)."""
        if self._bar is not None:
            self._bar.stop()
            self._bar = None

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
