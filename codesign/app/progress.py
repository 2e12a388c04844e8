"""Progress of the long commands on stderr: the one place the application draws it (tqdm).

The contract, for every command:

- **stderr is a terminal**: a bar (tqdm) that redraws in place; a command of known length
  (trials, Monte Carlo samples, studies) counts, a staged one (evaluate, bench) names the stage
  it is in. Messages that must stay (a failed trial) are written above the bar.
- **stderr is not a terminal** (a pipe, a file, a test capturing it): nothing, except where a
  command asks for lines (``lines=True``): the search's one line per trial, kept as it was so
  that logs and tests read it, and a staged command's one line per stage (``transfer-gap``, whose
  evaluations take minutes).
- **quiet**: nothing at all while ``logging.getLogger("codesign").getEffectiveLevel()`` is above
  ``logging.WARNING`` (the CLI's ``-q``/``--quiet`` sets it to ``ERROR``). :func:`enabled` says
  which; it is read when a :class:`Progress` is made.

The layers below ``app/`` never import this module: they take an optional callback (``progress``
in :func:`codesign.search.optimize.optimize` and :func:`codesign.score.evaluate.evaluate`) that
the CLI fills with a :class:`Progress` method.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable
from types import TracebackType
from typing import IO, Any, Self

from tqdm import tqdm

from codesign.search.optimize import TrialProgress

__all__ = ["Progress", "SearchProgress"]


def enabled() -> bool:
    """Whether progress may be shown: the ``codesign`` logger is not quieter than WARNING."""
    return logging.getLogger("codesign").getEffectiveLevel() <= logging.WARNING


def _is_terminal(stream: IO[str]) -> bool:
    """Whether ``stream`` is a terminal (a closed or odd stream is not)."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


class Progress:
    """Progress of one command on ``stream`` (default: ``sys.stderr`` when made).

    ``total`` counts steps (``None``: a staged command; :meth:`stage` names the stage). On a
    terminal it is a tqdm bar; elsewhere :meth:`line` writes its line only with ``lines=True``
    and everything else writes nothing. Use it as a context manager (the bar is closed on exit).
    """

    def __init__(
        self,
        desc: str,
        total: int | None = None,
        *,
        unit: str = "step",
        lines: bool = False,
        stream: IO[str] | None = None,
    ) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.desc = desc
        self.on = on = enabled()
        self.lines = lines and on
        self.bar: Any = None
        if on and _is_terminal(self.stream):
            fmt = None if total is not None else "{desc} [{elapsed}]"
            self.bar = tqdm(
                total=total, desc=desc, unit=unit, file=self.stream, dynamic_ncols=True, bar_format=fmt
            )

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def advance(self, n: int = 1, note: str | None = None) -> None:
        """``n`` more steps done; ``note`` (e.g. the last sample's scores) beside the bar."""
        if self.bar is not None:
            if note is not None:
                self.bar.set_postfix_str(note, refresh=False)
            self.bar.update(n)

    def stage(self, name: str) -> None:
        """The command now runs stage ``name`` (a staged command; ``total`` counts stages when
        given); where stderr is not a terminal, with ``lines``, the line ``desc: name``."""
        if self.bar is not None:
            if self.bar.total is not None and self.bar.n < self.bar.total and self.bar.desc != self.desc:
                self.bar.update(1)  # the previous stage is done
            self.bar.set_description_str(f"{self.desc}: {name}")
        else:
            self.line(f"{self.desc}: {name}")

    def goto(self, done: int, note: str | None = None) -> None:
        """``done`` steps are done in all (a resumed search starts past zero)."""
        if self.bar is not None:
            if note is not None:
                self.bar.set_postfix_str(note, refresh=False)
            self.bar.update(done - self.bar.n)

    def line(self, text: str) -> None:
        """The one line of a step where stderr is not a terminal and ``lines`` is on."""
        if self.bar is None and self.lines:
            print(text, file=self.stream, flush=True)

    def message(self, text: str) -> None:
        """A message that stays: above the bar on a terminal, a line elsewhere with ``lines``."""
        if self.bar is not None:
            self.bar.write(text, file=self.stream)
        else:
            self.line(text)


class SearchProgress(Progress):
    """The progress of a search (``codesign optimize``, ``sweep``): a bar over the study's
    budget on a terminal (a failed trial's reason above it), else the one line per trial.
    :attr:`callback` is what :func:`codesign.search.optimize.optimize` takes."""

    def __init__(self, desc: str, total: int, *, stream: IO[str] | None = None) -> None:
        super().__init__(desc, total, unit="trial", lines=True, stream=stream)

    @property
    def callback(self) -> Callable[[TrialProgress], None] | None:
        """:meth:`report`, or ``None`` when quiet (worker processes then print nothing either)."""
        return self.report if self.on else None

    def counted(self, done: int) -> None:
        """The budget the stored trials use (``optimize``'s ``counted``): the bar shows it (a
        rerun of a finished study is full, not at zero); no line where stderr is not a terminal.
        Before any trial ran here, the stored ones are the bar's start, not counted in its rate."""
        if self.bar is not None and self.bar.n == self.bar.initial == 0:
            self.bar.n = self.bar.initial = self.bar.last_print_n = done
            self.bar.refresh()
        else:
            self.goto(done)

    def report(self, p: TrialProgress) -> None:
        if self.bar is None:
            self.line(str(p))
            return
        self.goto(p.done, p.note())
        if p.failure is not None:
            self.message(f"trial {p.number} failed: {p.failure}")
