"""Fuzzy-system files: importers and exporters to and from the engine's own
:class:`~fuzzapf_cli.fuzzy.spec.FuzzySystem`, found by file suffix.

A format is one module that registers a :class:`Format` (``.fis``: MATLAB Fuzzy Logic
Toolbox; ``.fll``: fuzzylite); nothing else knows its syntax. Reading a bad file or one that
uses a feature the engine does not have raises :class:`FuzzyFileError`, located
(``file:line: message``) and naming the feature.

Periodicity is fuzzapf's extension: both formats carry it as a comment line
(``% fuzzapf: period=P`` / ``# fuzzapf: period=P``) inside the input's section, which the other
tools ignore; writing a periodic input therefore warns that MATLAB or fuzzylite will clip the
input rather than wrap it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ...errors import FuzzapfError, fmt_loc
from ...registry import Registry
from ..membership import SHAPES
from ..spec import FuzzySystem

_SHORT = ("gauss", "tri", "trap")


class FuzzyFileError(FuzzapfError, ValueError):
    """A fuzzy-system file is wrong or uses an unsupported feature: ``file:line: message``."""

    located = True

    def __init__(self, path: str, line: int | None, message: str) -> None:
        self.path, self.line, self.message = path, line, message
        where = f"{path}:{line}" if line is not None else path
        super().__init__(f"{where}: {message}")


@dataclass(frozen=True)
class Format:
    name: str
    suffix: str  #: with the dot, lower case
    #: (text, path) -> (system data for FuzzySystem, {spec loc prefix: file line})
    parse: Callable[[str, str], tuple[dict[str, Any], dict[tuple[Any, ...], int]]]
    #: system -> (text, warnings)
    dump: Callable[[FuzzySystem], tuple[str, list[str]]]


#: file suffix -> its format
FORMATS: Registry[Format] = Registry("fuzzy-system file type")


def register(fmt: Format) -> Format:
    return FORMATS.add(fmt.suffix, fmt)


def format_for(path: str | Path) -> Format:
    suffix = Path(path).suffix.lower()
    fmt = FORMATS.get(suffix)
    if fmt is None:
        known = ", ".join(f"{s} ({f.name})" for s, f in FORMATS.items())
        raise FuzzyFileError(str(path), None, f"unknown fuzzy-system file type "
                             f"{suffix or '(no suffix)'!r}; known: {known}")
    return fmt


def loads(text: str, path: str, fmt: Format) -> FuzzySystem:
    """Parse `text` (of file `path`) in format `fmt` into a validated system."""
    data, lines = fmt.parse(text, path)
    try:
        return FuzzySystem.model_validate(data)
    except ValidationError as exc:
        from ...errors import Located

        err = exc.errors()[0]
        loc = tuple(err["loc"])
        ctx = (err.get("ctx") or {}).get("error")
        msg = err["msg"].removeprefix("Value error, ")
        if isinstance(ctx, Located) and ctx.problems:
            rel, msg = ctx.problems[0]
            loc = loc + tuple(rel)
        # drop the union tags pydantic puts after a set's index (…, "sets", 1, "trimf", …)
        loc = tuple(p for i, p in enumerate(loc)
                    if not (i >= 2 and loc[i - 2] == "sets" and isinstance(loc[i - 1], int)
                            and isinstance(p, str) and (p in SHAPES or p in _SHORT)))
        line = next((lines[loc[:i]] for i in range(len(loc), -1, -1) if loc[:i] in lines), None)
        field = fmt_loc(loc)
        raise FuzzyFileError(path, line, f"{field}: {msg}" if field else msg) from None


def read_system(path: str | Path) -> FuzzySystem:
    """Read a .fis or .fll file. Raises FuzzyFileError (located) on any problem."""
    fmt = format_for(path)
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise FuzzyFileError(str(p), None, "no such file") from None
    except UnicodeDecodeError:
        try:  # MATLAB on Windows writes the system code page
            text = p.read_bytes().decode("latin-1")
        except OSError as exc:
            raise FuzzyFileError(str(p), None, f"cannot read: {exc}") from None
    except OSError as exc:
        raise FuzzyFileError(str(p), None, f"cannot read: {exc.strerror or exc}") from None
    return loads(text, str(p), fmt)


def dumps(system: FuzzySystem, suffix: str) -> tuple[str, list[str]]:
    """The text of `system` in the format of `suffix` (".fis", ".fll") and the warnings about
    what that format cannot hold."""
    return format_for(f"x{suffix}").dump(system)


def write_system(system: FuzzySystem, path: str | Path) -> list[str]:
    """Write `system` to `path` in the format its suffix names; returns the warnings."""
    text, warnings = format_for(path).dump(system)
    Path(path).write_text(text, encoding="utf-8")
    return warnings


def number(x: float) -> str:
    """A float written so that it reads back exactly (integers without a fraction)."""
    x = float(x)
    if x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


# registering the formats (import for the side effect; the order is the help's)
from . import fis, fll  # noqa: E402, F401
