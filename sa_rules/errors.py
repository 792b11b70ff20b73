"""One error type for everything a user can get wrong, carrying its pieces as attributes."""

from __future__ import annotations

import difflib
from pathlib import Path


class SaRulesError(Exception):
    """A problem in a user's file or argument, rendered as one actionable line.

    ``file:line: field: message`` — each piece is optional, and kept as an attribute so that
    callers (``sa-rules check``, tests) can use them without parsing the text.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | Path | None = None,
        line: int | None = None,
        field: str | None = None,
    ) -> None:
        self.message = message
        self.file = str(file) if file is not None else None
        self.line = line
        self.field = field
        super().__init__(self.render())

    def render(self) -> str:
        where = ""
        if self.file:
            where = self.file + (f":{self.line}" if self.line else "") + ": "
        field = f"{self.field}: " if self.field else ""
        return f"{where}{field}{self.message}"


def did_you_mean(name: str, choices: list[str] | tuple[str, ...] | set[str]) -> str:
    """A ' (did you mean 'x'?)' suffix, or '' when nothing is close."""
    close = difflib.get_close_matches(name, sorted(choices), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


class UnreadableFile(SaRulesError):
    """The file could not be read at all (missing, a directory, binary, too large)."""
