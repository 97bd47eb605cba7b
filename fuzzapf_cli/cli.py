"""The `fuzzapf` command line (typer). Thin: parse options, call the stages, print.

User errors (bad files, bad options) exit 2 with a located message; an unexpected internal
error exits 1 with a one-line message, and its traceback only with `--debug`.
"""

from __future__ import annotations

import difflib
import json
import math
import os
import sys
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from inspect import cleandoc
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console
from rich.text import Text

from . import __version__
from .engine import SimulationError
from .planners import planner_names
from .report import (
    StepProgress,
    check_verdict,
    compare_table,
    fuzzy_report,
    log_report,
    run_report,
    run_summary,
    trace_width,
    validation_table,
)
from .scenario import (
    Problem,
    Scenario,
    ScenarioError,
    bundled_scenarios,
    file_stem,
    load_scenario,
    resolve_scenario,
)

if TYPE_CHECKING:
    from .engine import Run

out = Console(highlight=False)
err = Console(stderr=True, highlight=False)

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
) -> None:
    _DEBUG["on"] = debug


def _command(fn: Callable[..., None]) -> Callable[..., None]:
    """`app.command()` with the docstring's paragraphs unwrapped for the help screen.

    typer's rich help keeps single line breaks, so a docstring wrapped at 100 columns would
    show ragged lines; here each paragraph becomes one line that rich wraps to the terminal.
    """
    doc = cleandoc(fn.__doc__ or "")
    fn.__doc__ = "\n\n".join(" ".join(par.split()) for par in doc.split("\n\n"))
    return app.command()(fn)


class UserError(Exception):
    """Bad input that is not a scenario file problem (a bad option value, a bad log)."""


@contextmanager
def _user_errors() -> Iterator[None]:
    """Turn user errors into a message on stderr and exit code 2."""
    try:
        yield
    except ScenarioError as exc:
        err.print(str(exc), style="red", markup=False, soft_wrap=True)
        raise typer.Exit(2) from None
    except UserError as exc:
        err.print(f"error: {exc}", style="red", markup=False, soft_wrap=True)
        raise typer.Exit(2) from None


def _load(ref: str) -> Scenario:
    return load_scenario(resolve_scenario(ref))


def _jsonable(obj: Any) -> Any:
    """json.dumps fallback: paths as strings, numpy scalars and arrays as Python values."""
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(f"{type(obj).__name__} is not JSON serializable")


def _print_json(obj: object) -> None:
    sys.stdout.write(json.dumps(obj, indent=2, allow_nan=False, default=_jsonable) + "\n")


# --------------------------------------------------------------------------- commands


@_command
def validate(
    files: Annotated[
        list[str],
        typer.Argument(metavar="FILE", help="Scenario files (or bundled scenario names)."),
    ],
    as_json: JsonOpt = False,
) -> None:
    """Check scenario files without simulating; report every problem with file:line:column.

    Every problem in a file is reported, not only the first: YAML syntax, unknown or
    misspelt keys, values out of range, impossible geometry. Exit code 0 when all files are
    valid, 2 when any is not.

    Example: [bold]fuzzapf validate scenarios/*.yaml[/bold]
    """
    results: list[tuple[str, Scenario | None, list[Problem]]] = []
    for ref in files:
        try:
            results.append((ref, _load(ref), []))
        except ScenarioError as exc:
            results.append((ref, None, exc.problems))
    if as_json:
        _print_json({
            "valid": all(s is not None for _, s, _ in results),
            "files": [
                {"path": path, "valid": scn is not None, "name": scn.name if scn else None,
                 "errors": [p.to_dict() for p in problems]}
                for path, scn, problems in results
            ],
        })
    else:
        out.print(validation_table(results), soft_wrap=True)
    if any(s is None for _, s, _ in results):
        raise typer.Exit(2)


@_command
def schema(
    output: Annotated[
        str | None, typer.Option("-o", "--out", help="Write to this file instead of stdout.")
    ] = None,
) -> None:
    """Print the JSON Schema of a scenario file, for editors with a YAML language server.

    Put [bold]# yaml-language-server: $schema=PATH/scenario.schema.json[/bold] on the first
    line of a scenario to get completion and checks while typing.

    Example: [bold]fuzzapf schema -o scenario.schema.json[/bold]
    """
    text = json.dumps(Scenario.model_json_schema(), indent=2) + "\n"
    if output is not None:
        with _user_errors():
            try:
                target = _output_file(output)
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_text(text, encoding="utf-8")
            except OSError as exc:
                raise UserError(f"cannot write {output}: {exc.strerror or exc}") from None
        err.print(f"wrote {output}", markup=False)
    else:
        sys.stdout.write(text)


@_command
def scenarios(as_json: JsonOpt = False) -> None:
    """List the bundled scenarios (the paper's experiments and failure cases).

    Each one is a YAML file shipped with the package: its name, obstacle count and what it
    shows. Run one by name, or copy its file (see --json for paths) as a starting point.

    Example: [bold]fuzzapf run fig5_narrow_channel[/bold]
    """
    rows = []
    with _user_errors():
        loaded = {name: (path, load_scenario(path)) for name, path in bundled_scenarios().items()}
    for name, (path, scn) in loaded.items():
        rows.append({"name": name, "description": scn.description, "path": str(path),
                     "obstacles": len(scn.obstacles), "expect": scn.expect.model_dump()})
    if as_json:
        _print_json({"scenarios": rows})
        return
    from rich.table import Table

    table = Table("name", "obstacles", "description", title="bundled scenarios")
    for r in rows:
        table.add_row(Text(r["name"], style="bold"), str(r["obstacles"]), Text(r["description"]))
    out.print(table)


PlannerOpt = Annotated[
    str | None,
    typer.Option("--planner", "-p", metavar="NAME",
                 help=f"Planner to use: {' | '.join(planner_names())}. "
                 "Default: the scenario's planner.kind."),
]
NoLogOpt = Annotated[bool, typer.Option("--no-log", help="Do not write an MCAP log.")]

DEFAULT_SCENARIO = "fig6_moving"
_VS = {"vs", "vs.", "versus"}


def _check_planner(name: str) -> str:
    """`name` if it is a registered planner, else a UserError listing the choices."""
    known = planner_names()
    if name in known:
        return name
    hint = ""
    if name in bundled_scenarios() or name.endswith((".yaml", ".yml")):
        hint = f" ({name!r} looks like a scenario: pass it with --scenario)"
    else:
        close = difflib.get_close_matches(name, known, n=1)
        if close:
            hint = f" (did you mean {close[0]!r}?)"
    raise UserError(f"unknown planner {name!r}{hint}; choose one of: {', '.join(known)}")


def _log_path(scn: Scenario, planner: str) -> Path:
    """Default log location: runs/<scenario>-<planner>.mcap under the current directory."""
    return Path("runs") / f"{file_stem(scn.name)}-{file_stem(planner)}.mcap"


def _simulate(scn: Scenario, planner: str | None, source: str,
              progress: Callable[[int, int], None] | None = None) -> Run:
    """Run the engine; a scenario that cannot be simulated is a user error naming `source`."""
    from .engine import simulate

    with warnings.catch_warnings():
        # overflow shows up as a SimulationError with a message; numpy's warnings are noise
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            return simulate(scn, planner, progress=progress)
        except SimulationError as exc:
            raise UserError(f"{source}: {exc}") from None


def _output_file(raw: str | Path) -> Path:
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


def _write_log(run_: Run, path: Path) -> str:
    """Write the run's MCAP log to `path` (parents created); return the path as shown."""
    from .log import write_run

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_run(run_, path)
    except OSError as exc:
        raise UserError(f"cannot write the log to {path}: {exc.strerror or exc}") from None
    return str(path)


@_command
def run(
    scenario: Annotated[
        str, typer.Argument(metavar="SCENARIO",
                            help="Scenario file or bundled name (see `fuzzapf scenarios`).")
    ] = DEFAULT_SCENARIO,
    planner: PlannerOpt = None,
    out_path: Annotated[
        str | None,
        typer.Option("--out", "-o", metavar="LOG.mcap",
                     help="Where to write the MCAP log. Default: runs/<scenario>-<planner>.mcap."),
    ] = None,
    no_log: NoLogOpt = False,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON summary on stdout (nothing else).")
    ] = False,
    check: Annotated[
        bool, typer.Option("--check", help="Exit 1 if the outcome differs from the "
                           "scenario's expect entry for this planner.")
    ] = False,
) -> None:
    """Simulate one scenario with one planner and report the outcome.

    Prints the scenario, the metrics, the outcome (reached, stuck, timeout or collision) and
    a sparkline trace of the resultant force, the clearance and, for the fuzzy planner, the
    fuzzy repulsion gain η; writes the whole run to an MCAP log for Foxglove or
    [bold]fuzzapf inspect[/bold]. Without a SCENARIO it runs fig6_moving, the paper's Fig. 6.
    With [bold]--check[/bold] the exit code tells whether the scenario's expect block held.

    Example: [bold]fuzzapf run fig4_goal_near_obstacle --planner traditional --check[/bold]
    """
    with _user_errors():
        if planner is not None:
            _check_planner(planner)
        if no_log and out_path is not None:
            raise UserError("--out and --no-log contradict each other; pass one of them")
        target = None if out_path is None else _output_file(out_path)
        scn = _load(scenario)
        with StepProgress(err, f"{scn.name} · {planner or scn.planner.kind}") as bar:
            result = _simulate(scn, planner, str(resolve_scenario(scenario)), bar)
        log = None if no_log else _write_log(result, target or _log_path(scn, result.planner))
    summary = run_summary(result, log)
    info = err if as_json else out
    if as_json:
        _print_json(summary)
        if log is not None:
            err.print(f"log: {log}", markup=False)
    else:
        out.print(run_report(result, log, trace_width(out.width)))
    if check:
        passed, verdict = check_verdict(summary)
        info.print(verdict)
        if not passed:
            raise typer.Exit(1)


@_command
def compare(
    planners: Annotated[
        list[str],
        typer.Argument(metavar="PLANNER",
                       help=f"Planners to compare ({', '.join(planner_names())}); "
                       "'vs' between names is optional."),
    ],
    scenario: Annotated[
        list[str] | None,
        typer.Option("--scenario", "-s", metavar="SCENARIO",
                     help="Scenario file or bundled name; repeat for several. "
                     "Default: every bundled scenario."),
    ] = None,
    no_log: NoLogOpt = False,
    as_json: Annotated[
        bool, typer.Option("--json", help='Print {"results": \\[summary, ...]} on stdout.')
    ] = False,
    plot_dir: Annotated[
        Path | None,
        typer.Option("--plot", metavar="DIR", file_okay=False,
                     help="Also write one overlay figure per scenario, DIR/<scenario>.png "
                     "(needs the plot extra)."),
    ] = None,
) -> None:
    """Run scenarios with several planners and show them side by side.

    One row per scenario × planner with the outcome, steps, time, path length, clearance,
    oscillations and heading change; the best value of each metric per scenario is bold
    green. Each run writes its log to runs/<scenario>-<planner>.mcap unless
    [bold]--no-log[/bold]; [bold]--json[/bold] gives the same summaries as
    [bold]run --json[/bold].

    Example: [bold]fuzzapf compare traditional vs fuzzy -s fig6_moving[/bold]
    """
    with _user_errors():
        names = list(dict.fromkeys(
            _check_planner(p) for p in planners if p.lower() not in _VS))
        if not names:
            raise UserError("name at least one planner, e.g. `fuzzapf compare traditional "
                            "vs fuzzy`")
        refs = list(dict.fromkeys(scenario)) if scenario else list(bundled_scenarios())
        if not refs:
            raise UserError("no scenarios: pass --scenario FILE (no bundled scenarios found)")
        # the same file named twice (by name and by path) runs once
        by_path = {resolve_scenario(ref).resolve(): ref for ref in reversed(refs)}
        refs = [ref for ref in refs if by_path[resolve_scenario(ref).resolve()] == ref]
        scns = [_load(ref) for ref in refs]
        if plot_dir is not None:  # before simulating: a bad folder must not cost the runs
            try:
                plot_dir.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise UserError(f"--plot {plot_dir}: cannot make this folder: "
                                f"{exc.strerror or exc}") from None
            if not os.access(plot_dir, os.W_OK):
                raise UserError(f"--plot {plot_dir}: this folder is not writable")
        seen: dict[str, str] = {}
        for ref, scn in zip(refs, scns, strict=True):
            stem = file_stem(scn.name)
            if stem in seen:
                raise UserError(f"{seen[stem]} and {ref} would write the same files "
                                f"(scenario names {stem!r}); give one of them another `name:`")
            seen[stem] = ref
        summaries: list[dict[str, object]] = []
        by_scn: dict[str, list[Run]] = {}
        jobs = [(ref, scn, name) for ref, scn in zip(refs, scns, strict=True)
                for name in names]
        with StepProgress(err, "compare", total=len(jobs)) as bar:
            for ref, scn, name in jobs:
                if len(scns) > 1:
                    bar.describe(f"{scn.name} · {name}")
                result = _simulate(scn, name, str(resolve_scenario(ref)))
                log = None if no_log else _write_log(result, _log_path(scn, name))
                summaries.append(run_summary(result, log))
                if plot_dir is not None:
                    by_scn.setdefault(scn.name or "scenario", []).append(result)
                bar.advance()
        figures = _plot_compare(by_scn, plot_dir) if plot_dir is not None else []
    logs = [str(s["log"]) for s in summaries if s["log"] is not None]
    where = (f"{len(logs)} log(s) written under {Path(logs[0]).parent}/" if logs
             else "no logs written (--no-log)")
    if as_json:
        _print_json({"results": summaries})
        if logs:
            err.print(where, markup=False)
    else:
        out.print(compare_table(summaries))
        out.print(where, style="dim", markup=False)
    for fig in figures:
        err.print(f"wrote {fig}", markup=False)


@_command
def inspect(
    log_file: Annotated[Path, typer.Argument(metavar="LOG.mcap", help="An MCAP log from "
                                             "`fuzzapf run` or `fuzzapf compare`.")],
    as_json: JsonOpt = False,
) -> None:
    """Summarize an MCAP log: scenario, planner, outcome, metrics and its topics.

    Reads only the log's summary, metadata and final message, so it is quick on long runs.
    A missing, truncated or non-MCAP file exits with code 2.

    Example: [bold]fuzzapf inspect runs/fig6_moving-fuzzy.mcap[/bold]
    """
    from .log import LogError, summarize_log

    with _user_errors():
        try:
            info = summarize_log(log_file)
        except LogError as exc:
            msg = str(exc)
            raise UserError(msg if str(log_file) in msg else f"{log_file}: {msg}") from None
    if as_json:
        _print_json(info)
    else:
        out.print(log_report(info))


@contextmanager
def _plot_errors() -> Iterator[None]:
    """Plot, log and missing-extra problems are user errors (exit 2)."""
    from .log import LogError
    from .plot import PlotDependencyError, PlotError

    try:
        yield
    except (PlotError, PlotDependencyError, LogError) as exc:
        raise UserError(str(exc)) from None
    except OSError as exc:
        raise UserError(f"cannot write {exc.filename or 'the output'}: "
                        f"{exc.strerror or exc}") from None


def _plot_compare(by_scn: dict[str, list[Run]], plot_dir: Path) -> list[Path]:
    with _plot_errors():
        from .plot import PlotRun, plot_compare_dir

        runs = {name: [PlotRun.from_run(r) for r in rs] for name, rs in by_scn.items()}
        return plot_compare_dir(runs, plot_dir)


@_command
def plot(
    logs: Annotated[list[Path], typer.Argument(metavar="LOG.mcap...",
                                               help="One log, or several to overlay.")],
    out_file: Annotated[
        str, typer.Option("--out", "-o", metavar="OUT.png|svg|pdf|gif",
                          help="Output file; its suffix picks a figure or an animation.")
    ],
    field: Annotated[bool, typer.Option(
        "--field", help="Draw the planner's potential field and force arrows.")] = False,
    at: Annotated[float | None, typer.Option(
        "--at", metavar="T", help="With --field: the time (s) whose obstacles and robot "
        "are frozen. Default: the first step.")] = None,
    panels: Annotated[str | None, typer.Option(
        "--panels", metavar="forces,gains,clearance|none",
        help="Panels under the path, comma-separated; 'none' for the path alone.")] = None,
    stride: Annotated[int, typer.Option(
        "--stride", min=1, help="GIF: draw every N-th step.")] = 1,
) -> None:
    """Draw a run like the paper's Figs 4–6: path, obstacles, goal, forces, gains, clearance.

    PNG/SVG/PDF give the path figure (obstacles with their dashed influence range, tracks of
    moving bodies, □ start/end, ✕ collisions) with panels of |F| , η and K'_v, and clearance
    over time; several logs are overlaid with a legend. GIF gives an animation. Needs the
    plot extra: pip install 'fuzzapf\\[plot]'.

    Example: [bold]fuzzapf plot runs/fig4_goal_near_obstacle-fuzzy.mcap -o fig4.png[/bold]
    """
    with _user_errors(), _plot_errors():
        from .plot import PANELS, load_for_plot, plot_runs

        if at is not None and not math.isfinite(at):
            raise UserError(f"--at must be a finite time in seconds, got {at}")

        names = PANELS if panels is None else tuple(
            p.strip() for p in panels.split(",") if p.strip() and p.strip() != "none")
        target = _output_file(out_file)  # before reading the logs
        path = plot_runs([load_for_plot(p) for p in logs], target, panels=names,
                         field=field, at=at, stride=stride)
    err.print(f"wrote {path}", markup=False)


fuzzy_app = typer.Typer(
    help="The fuzzy controllers: sets, rule tables, single evaluations, surfaces.",
    rich_markup_mode="rich", no_args_is_help=True,
)
app.add_typer(fuzzy_app, name="fuzzy")

ScenarioOpt = Annotated[str | None, typer.Option(
    "--scenario", "-s", metavar="SCENARIO",
    help="Use this scenario's planner.fuzzy section. Default: the paper's controllers.")]


def _controllers(scenario: str | None) -> dict[str, Any]:
    from .fuzzy import controllers_from_config, paper_controllers

    if scenario is None:
        return paper_controllers()
    return controllers_from_config(_load(scenario).planner.fuzzy)


@fuzzy_app.command("show")
def fuzzy_show(scenario: ScenarioOpt = None, as_json: JsonOpt = False) -> None:
    """Print both controllers: every set with its membership function drawn, and the rule
    tables (the paper's Tables 1 and 2 by default).

    Example: [bold]fuzzapf fuzzy show --json[/bold]
    """
    with _user_errors():
        ctl = _controllers(scenario)
    if as_json:
        _print_json({key: c.to_dict() for key, c in ctl.items()})
    else:
        out.print(fuzzy_report(ctl))


@fuzzy_app.command("eval")
def fuzzy_eval(
    controller: Annotated[str, typer.Argument(metavar="eta|k_v_rep",
                                              help="Which controller to evaluate.")],
    d: Annotated[float | None, typer.Option("--d", help="Distance input d (m).")] = None,
    theta: Annotated[float | None, typer.Option(
        "--theta", help="Angle input θ (rad), heading to obstacle.")] = None,
    dv: Annotated[float | None, typer.Option("--dv", help="Velocity input ΔV in [-1, 1].")] = None,
    scenario: ScenarioOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Evaluate one controller at one point and print the crisp output.

    eta takes --d and --theta; k_v_rep takes --dv and --theta. Inputs outside a universe are
    clipped to it (θ wraps).

    Example: [bold]fuzzapf fuzzy eval eta --d 0.3 --theta 0.2[/bold]
    """
    given = {"d": d, "theta": theta, "dv": dv}
    with _user_errors():
        ctl = _controllers(scenario)
        if controller not in ctl:
            raise UserError(f"unknown controller {controller!r}; choose one of: "
                            f"{', '.join(ctl)}")
        c = ctl[controller]
        names = c.input_names
        bad = [f"--{n} {v}" for n, v in given.items() if v is not None and not math.isfinite(v)]
        if bad:
            raise UserError(f"inputs must be finite numbers: {', '.join(bad)}")
        missing = [n for n in names if given.get(n) is None]
        if missing:
            raise UserError(f"{controller} needs " + " and ".join(f"--{n}" for n in names)
                            + f" (missing: {', '.join('--' + n for n in missing)})")
        extra = [n for n, v in given.items() if v is not None and n not in names]
        if extra:
            raise UserError(f"{controller} does not take {', '.join('--' + n for n in extra)}")
        value = float(c.evaluate(given[names[0]], given[names[1]]))
    if as_json:
        _print_json({"controller": controller, "inputs": {n: given[n] for n in names},
                     "output": value})
    else:
        out.print(f"{c.output_name} = {value:.6g}", markup=False)


@fuzzy_app.command("surface")
def fuzzy_surface(
    out_file: Annotated[str, typer.Option("--out", "-o", metavar="OUT.png|svg|pdf")] = "fig3.png",
    scenario: ScenarioOpt = None,
) -> None:
    """Draw both controllers' input–output surfaces (as the paper's Fig 3) and the membership
    functions of every variable. Needs the plot extra.

    Example: [bold]fuzzapf fuzzy surface -o fig3.png[/bold]
    """
    with _user_errors(), _plot_errors():
        from .plot import plot_fuzzy_surfaces

        path = plot_fuzzy_surfaces(_output_file(out_file), _controllers(scenario))
    err.print(f"wrote {path}", markup=False)


# --------------------------------------------------------------------------- entry point


def main() -> None:
    """Console-script entry point: run the app, map internal errors to exit 1.

    `--debug` may stand anywhere on the command line (not only before the command).
    """
    args = sys.argv[1:]
    head = args[: args.index("--")] if "--" in args else args
    if "--debug" in head:  # the root option, wherever it was typed (before a `--`)
        args = ["--debug", *(a for a in head if a != "--debug"), *args[len(head):]]
    try:
        app(args=args, prog_name="fuzzapf")
    except Exception as exc:
        if _DEBUG["on"] or "--debug" in args:
            raise
        err.print(f"internal error: {type(exc).__name__}: {exc} (rerun with --debug for the "
                  "traceback)", style="red", markup=False)
        sys.exit(1)


if __name__ == "__main__":
    main()
