"""The typer app, its root options and what every command shares: consoles, JSON output,
user errors (exit 2), output files.
"""

from __future__ import annotations

import json
import os
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from inspect import cleandoc
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console
from typer.core import TyperGroup, TyperOption

from .. import __version__
from ..errors import FuzzapfError, exit_code
from ..io_safety import Interrupted, checkpoint, interrupts

if TYPE_CHECKING:
    from ..scenario import Scenario

# Piped or redirected output keeps long lines (paths, the `--check` verdict) whole instead
# of breaking them at 80 columns: rich wraps text only for a terminal.
out = Console(highlight=False, soft_wrap=not sys.stdout.isatty())
err = Console(stderr=True, highlight=False, soft_wrap=not sys.stderr.isatty())


def _no_flag_type(self: TyperOption, ctx: typer.Context) -> str | None:
    """Boolean flags take no value, so the help shows no `<bool>` type for them."""
    return None if self.is_flag else _option_type(self, ctx)


_option_type = TyperOption.display_type_rich
TyperOption.display_type_rich = _no_flag_type  # type: ignore[method-assign]


def _help_option(self: TyperGroup, ctx: Any) -> Any:
    """The help option, unset meaning False: typer coerces every option value that is not
    already a bool through a pydantic TypeAdapter, and an unset help flag is None, so the
    group's help option of `fuzzapf COMMAND --help` imported pydantic (90 ms) for nothing."""
    opt = _get_help_option(self, ctx)
    if opt is not None and opt.default is None:
        opt.default = False
    return opt


_get_help_option = TyperGroup.get_help_option
TyperGroup.get_help_option = _help_option  # type: ignore[method-assign]

app = typer.Typer(
    name="fuzzapf",
    help=(
        "Simulate mobile-robot path planning with artificial potential fields: the traditional"
        " (Khatib) method, the improved repulsion with a goal-distance factor and velocity"
        " terms, and the dynamic fuzzy APF that tunes the repulsion gains per obstacle.\n\n"
        "Start with [bold]fuzzapf scenarios[/bold] to list the bundled paper experiments,"
        " then [bold]fuzzapf run[/bold] (the paper's Fig. 6) or [bold]fuzzapf compare"
        " traditional vs fuzzy[/bold]."
    ),
    rich_markup_mode="rich",
    no_args_is_help=True,
    context_settings={"help_option_names": ["-h", "--help"]},
    pretty_exceptions_enable=False,
    add_completion=False,
)

_DEBUG = {"on": False}

JsonOpt = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON on stdout.")]


def _version(value: bool) -> None:
    if value:
        out.print(f"fuzzapf {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    debug: Annotated[
        bool, typer.Option("--debug", help="Show full tracebacks of internal errors.")
    ] = False,
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print version.")
    ] = False,
    quiet: Annotated[
        bool, typer.Option("--quiet", help="No progress bars or notes on stderr (wrote …, "
                           "log: …); errors are still shown. May stand after the command.")
    ] = False,
) -> None:
    _DEBUG["on"] = debug
    err.quiet = quiet  # errors go through loud(), which prints them anyway


@contextmanager
def loud() -> Iterator[None]:
    """Errors and interrupts are printed even under --quiet."""
    quiet, err.quiet = err.quiet, False
    try:
        yield
    finally:
        err.quiet = quiet


def unwrapped(fn: Callable[..., None]) -> Callable[..., None]:
    """`fn` with its docstring's paragraphs unwrapped for the help screen.

    typer's rich help keeps single line breaks, so a docstring wrapped at 100 columns would
    show ragged lines; here each paragraph becomes one line that rich wraps to the terminal.
    """
    doc = cleandoc(fn.__doc__ or "")
    fn.__doc__ = "\n\n".join(" ".join(par.split()) for par in doc.split("\n\n"))
    return fn


def command(fn: Callable[..., None]) -> Callable[..., None]:
    """`app.command()` with the docstring's paragraphs unwrapped (`unwrapped`)."""
    return app.command()(unwrapped(fn))


class UserError(FuzzapfError):
    """Bad input that is not a scenario file problem (a bad option value, a bad log)."""


def report_error(exc: FuzzapfError) -> int:
    """Print a user error on stderr (a scenario problem is already located); its exit code."""
    text = str(exc) if exc.located else f"error: {exc}"
    with loud():
        err.print(text, style="red", markup=False, soft_wrap=True)
    return exit_code(exc)


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn user errors (every FuzzapfError) into a message on stderr and their exit code."""
    try:
        yield
    except FuzzapfError as exc:
        raise typer.Exit(report_error(exc)) from None


class Where:
    """What a long command is doing now, for the one-line interrupt message."""

    def __init__(self) -> None:
        self.at: str | None = None
        self._step_text: Callable[[int], str] | None = None
        self._max_steps = 0

    def steps(self, dt: float, inner: Callable[[int, int], None] | None = None,
              label: str | None = None) -> Callable[[int, int], None]:
        """A simulation `progress=` callback that remembers the step (and calls `inner`)."""
        tail = f", {label}" if label else ""

        def text(step: int) -> str:
            return f"t = {step * dt:g} s (step {step} of {self._max_steps}{tail})"

        def track(step: int, max_steps: int) -> None:
            checkpoint()  # an interrupt a library swallowed
            self._step_text, self._max_steps = text, max_steps
            self.at = text(step)
            if inner is not None:
                inner(step, max_steps)
        return track

    def at_step(self, step: int) -> None:
        """Say the command stopped at `step`: a signal can land between a step's record and
        its progress call, so the run so far may be one step past the last one reported."""
        if self._step_text is not None:
            self.at = self._step_text(step)


@contextmanager
def interruptible(where: Where | None = None) -> Iterator[None]:
    """SIGINT or SIGTERM inside: one line `interrupted at t = … (SIGTERM)` on stderr and
    exit 128 + the signal (130, 143). Atomic writers (io_safety) have removed their temporary
    files on the way out, and the previous file at each target is intact."""
    try:
        with interrupts():  # also turns an error an interrupt caused into `Interrupted`
            yield
    except KeyboardInterrupt as exc:
        intr = exc if isinstance(exc, Interrupted) else Interrupted(signal.SIGINT)
        if intr.at is None and where is not None:
            intr.at = where.at
        with loud():
            err.print(intr.message(), style="red", markup=False, soft_wrap=True)
        raise typer.Exit(exit_code(intr)) from None


MaxObstaclesOpt = Annotated[int | None, typer.Option(
    "--max-obstacles", metavar="N", min=1,
    help="Refuse scenarios with more obstacles than this (default 10000, or "
    "FUZZAPF_MAX_OBSTACLES; README 'Limits and errors').")]


def load(ref: str, max_obstacles: int | None = None, *, streamed: bool = False) -> Scenario:
    """A scenario by file, bundled name or `-` (standard input), within the limits
    (`streamed`: for a run streamed to its log, without the memory estimate)."""
    from ..scenario import Limits, load_scenario, resolve_scenario

    limits = Limits.from_env(max_obstacles=max_obstacles, streamed=streamed)
    return load_scenario(ref if ref == "-" else resolve_scenario(ref), limits=limits)


def _jsonable(obj: Any) -> Any:
    """json.dumps fallback: paths as strings, numpy scalars and arrays as Python values."""
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(f"{type(obj).__name__} is not JSON serializable")


def print_json(obj: object) -> None:
    sys.stdout.write(json.dumps(obj, indent=2, allow_nan=False, default=_jsonable) + "\n")


def output_file(raw: str | Path) -> Path:
    """Check an output path before any work: a file name, not a folder, a device or a FIFO;
    a symlink is followed (the atomic log rename would replace the link itself)."""
    text = str(raw)
    if not text:
        raise UserError("the output path is empty")
    if text.endswith(("/", os.sep)):
        raise UserError(f"{text}: ends with '/', so names a folder; give a file name")
    path = Path(text)
    try:
        if path.is_symlink():
            path = Path(os.path.realpath(path))
            if path.is_symlink():
                raise UserError(f"{text}: a symlink that leads nowhere (a loop)")
        if path.exists() and not path.is_file():
            kind = "a folder" if path.is_dir() else "not a regular file"
            raise UserError(f"{text}: is {kind}; give a file name")
        for parent in path.parents:
            if parent.exists():
                if not parent.is_dir():
                    raise UserError(f"{text}: {parent} is a file, not a folder")
                break
    except OSError as exc:  # e.g. a parent folder we may not look into
        raise UserError(f"cannot write {text}: {exc.strerror or exc}") from None
    return path


@contextmanager
def plot_errors() -> Iterator[None]:
    """A figure that cannot be written is a user error, like plot, log and missing-extra
    problems (FuzzapfErrors all)."""
    try:
        yield
    except FuzzapfError:  # io_safety.OutputError already names the file
        raise
    except OSError as exc:
        raise UserError(f"cannot write {exc.filename or 'the output'}: "
                        f"{exc.strerror or exc}") from None


def write_schema(schema: dict[str, Any], output: str | None) -> None:
    """A JSON Schema (`schema`, `sweep schema`) on stdout, or atomically to `output`."""
    from ..io_safety import write_atomic

    text = json.dumps(schema, indent=2) + "\n"
    if output is None:
        sys.stdout.write(text)
        return
    with user_errors():
        write_atomic(output_file(output), text)
    err.print(f"wrote {output}", markup=False)
