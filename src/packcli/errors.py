"""The library's own exceptions. The CLI turns each into one line on stderr and exit status 2
(input) or 1 (everything else); nothing below the CLI prints or exits."""

from __future__ import annotations


class PackcliError(Exception):
    """Base of every error packcli raises on purpose."""

    exit_code = 1


class InputError(PackcliError):
    """Bad user input: a case file, a measurement file, a model name or an option value.

    Carries the file and the field so the message can point at the exact place to fix.
    """

    exit_code = 2

    def __init__(self, message: str, *, file: str | None = None, field: str | None = None):
        self.file = str(file) if file is not None else None
        self.field = field
        self.detail = message
        where = ": ".join(p for p in (self.file, field) if p)
        super().__init__(one_line(f"{where}: {message}" if where else message))


def is_control(c: str) -> bool:
    """C0 and C1 control characters, DEL, and the Unicode line and paragraph separators: none may
    appear in a name, and none is printed raw (U+009B is a terminal's CSI)."""
    import unicodedata

    return unicodedata.category(c) in ("Cc", "Zl", "Zp") and c != "\t"


def one_line(text: str) -> str:
    """Escape control characters so an error message is always exactly one printable line,
    whatever a bad input file put into the names it quotes."""
    return "".join(c.encode("unicode_escape").decode() if is_control(c) else c for c in text)


def excerpt(text: str, limit: int = 40) -> str:
    """A short, escaped quotation of what an input file holds (a header, a cell): an error names
    the place to fix, it never prints a file's content beyond this."""
    s = str(text)
    quoted = repr(s[:limit])
    return quoted[:-1] + "..." + quoted[-1] if len(s) > limit else quoted


class SetupError(PackcliError):
    """The environment cannot run what was asked (e.g. the LIGGGHTS binary is missing)."""


class CalculationFailed(PackcliError):
    """An external calculation ran but did not produce a usable result."""


class ReadError(PackcliError):
    """A dump or log could not be read: truncated, garbled or missing. Given to a command as its
    input (``packcli analyse``) that is bad input, exit status 2; inside a run it becomes the
    run's ``truncated_dump`` status instead."""

    exit_code = 2
