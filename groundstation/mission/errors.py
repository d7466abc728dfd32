"""Errors raised while reading or writing mission files."""

from __future__ import annotations


class MissionFileError(ValueError):
    """A mission file (QGC WPL 110 or QGC .plan) is malformed or invalid.

    Attributes:
        source: name of the file or string being parsed (for messages only).
        line: where the problem is: a 1-based line number for text files, or a
            JSON path such as ``mission.items[3].params[4]`` for .plan files.
            ``None`` when the problem is not tied to a place (e.g. empty file).
        field: the name of the offending field (``LAT``, ``FRAME``, ``command`` ...)
            or ``None`` when the whole line / object is at fault.
        reason: the human-readable description, without the location prefix.

    ``str(err)`` reads like ``plan.txt:4: field LAT: 'abc' is not a number``.
    """

    def __init__(
        self,
        reason: str,
        *,
        source: str = "<string>",
        line: int | str | None = None,
        field: str | None = None,
    ) -> None:
        self.reason = reason
        self.source = source
        self.line = line
        self.field = field
        super().__init__(self._format())

    def _format(self) -> str:
        where = self.source if self.line is None else f"{self.source}:{self.line}"
        if self.field is not None:
            return f"{where}: field {self.field}: {self.reason}"
        return f"{where}: {self.reason}"

    def __reduce__(self):  # keep keyword-only arguments picklable
        return (_rebuild, (self.reason, self.source, self.line, self.field))


def _rebuild(reason, source, line, field) -> MissionFileError:
    return MissionFileError(reason, source=source, line=line, field=field)
