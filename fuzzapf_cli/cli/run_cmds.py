"""Commands that simulate: `run` and `compare`."""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ..errors import EXIT_CHECK_FAILED

if TYPE_CHECKING:
    from ..engine import Record, RecordSink, Run
    from ..log import LogSink
    from ..scenario import Scenario

from .common import (
    MaxObstaclesOpt,
    UserError,
    Where,
    command,
    err,
    interruptible,
    load,
    loud,
    out,
    output_file,
    plot_errors,
    print_json,
    user_errors,
)

PlannerOpt = Annotated[
    str | None,
    typer.Option("--planner", "-p", metavar="NAME",
                 help="Planner to use by its registered name, e.g. fuzzy (an unknown name "
                 "lists them all), optionally with a reading of the paper: fuzzy@paper, "
                 "fuzzy@robust (default: the scenario's planner.reading). Default: the "
                 "scenario's planner.kind."),
]
NoLogOpt = Annotated[bool, typer.Option("--no-log", help="Do not write an MCAP log.")]

DEFAULT_SCENARIO = "fig6_moving"
_VS = {"vs", "vs.", "versus"}


def _check_planner(spec: str) -> str:
    """`spec` if it names a registered planner or escape variant (PLANNER+STRATEGY),
    optionally with a reading (`fuzzy@robust`), else a UserError with the registry's message
    (`unknown_planner`: the one wording of planner.kind, `expect:` keys and sweeps)."""
    from ..planners.registry import unknown_planner
    from ..scenario import bundled_scenarios, split_planner

    try:
        name, _ = split_planner(spec)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    problem = unknown_planner(name)
    if problem is None:
        return spec
    if name in bundled_scenarios() or name.endswith((".yaml", ".yml")):
        problem += f" ({name!r} looks like a scenario: pass it with --scenario)"
    raise UserError(problem)


def _source(ref: str) -> str:
    """How a scenario reference is named in messages."""
    from ..scenario import resolve_scenario

    return "<stdin>" if ref == "-" else str(resolve_scenario(ref))


def _log_path(scn: Scenario, planner: str) -> Path:
    """Default log location: runs/<scenario>-<planner>.mcap under the current directory."""
    from ..scenario import file_stem

    return Path("runs") / f"{file_stem(scn.name)}-{file_stem(planner)}.mcap"


def _simulate(scn: Scenario, planner: str | None, source: str,
              progress: Callable[[int, int], None] | None = None,
              sinks: Callable[[str], list[RecordSink]] | None = None) -> Run:
    """Run the engine; a scenario that cannot be simulated is a user error naming `source`.

    `planner` may carry a reading (`fuzzy@robust`): the run then uses that reading's keys
    (`with_reading`) and is named after the whole spec, so its log and row stay apart.
    With `sinks` the run is streamed (`simulate(..., sink=)`) to the sinks it returns for
    the run's name; the run then comes back without its record."""
    from ..engine import SimulationError, simulate
    from ..planners import make_planner
    from ..scenario import split_planner, with_reading

    name, reading = split_planner(planner) if planner else (None, None)
    scn = with_reading(scn, reading)
    with warnings.catch_warnings():
        # overflow shows up as a SimulationError with a message; numpy's warnings are noise
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            instance = make_planner(scn.planner, name)
            label = instance.name if reading is None else f"{instance.name}@{reading}"
            to = None if sinks is None else sinks(label)

            def sink(chunk: Record) -> None:
                for s in to:  # type: ignore[union-attr]
                    s(chunk)

            result = simulate(scn, instance, progress=progress,
                              sink=None if to is None else sink)
        except SimulationError as exc:
            raise UserError(f"{source}: {exc}") from None
        except KeyboardInterrupt as exc:  # the run so far, named like the whole run
            part = getattr(exc, "partial_run", None)
            if part is not None:
                part.planner = label
            raise
    result.planner = label
    return result


def _same_file(a: Path, b: Path) -> bool:
    return os.path.abspath(a) == os.path.abspath(b) or (
        a.exists() and b.exists() and os.path.samefile(a, b))


def _keep_partial(exc: KeyboardInterrupt, sink: LogSink | None, path: Path | None,
                  where: Where) -> None:
    """`--keep-partial`: the interrupted run so far (`simulate`'s `exc.partial_run`) as a
    log at `path`, before the interrupt ends the command. A second interrupt while it is
    written leaves no file (atomic)."""
    run = getattr(exc, "partial_run", None)
    if path is None or sink is None or run is None:
        return
    where.at = f"writing the partial run {path}"
    sink.write(run, path)
    where.at_step(run.metrics.steps)
    with loud():
        err.print(f"partial run ({run.metrics.steps} steps, outcome interrupted): {path}",
                  markup=False, soft_wrap=True)


def _write_log(run_: Run, path: Path) -> str:
    """Write the run's MCAP log to `path` (parents created); return the path as shown."""
    from ..log import write_run

    write_run(run_, path)  # atomic; an OutputError names the file
    return str(path)


@command
def run(
    scenario: Annotated[
        str, typer.Argument(metavar="SCENARIO",
                            help="Scenario file or bundled name (see `fuzzapf scenarios`).")
    ] = DEFAULT_SCENARIO,
    planner: PlannerOpt = None,
    out_path: Annotated[
        str | None,
        typer.Option("--out", "-o", metavar="LOG.mcap",
                     help="Where to write the MCAP log (missing folders are created). "
                     "Default: runs/<scenario>-<planner>.mcap."),
    ] = None,
    no_log: NoLogOpt = False,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON summary on stdout (nothing else).")
    ] = False,
    max_obstacles: MaxObstaclesOpt = None,
    check: Annotated[
        bool, typer.Option("--check", help="Exit 1 if the outcome differs from the "
                           "scenario's expect entry for this planner.")
    ] = False,
    keep_partial: Annotated[
        str | None,
        typer.Option("--keep-partial", metavar="PARTIAL.mcap",
                     help="If SIGINT or SIGTERM interrupts the simulation, write the run so "
                     "far as a log at this path, its outcome `interrupted` (the log at --out "
                     "stays as it was; missing folders are created). Also with --no-log."),
    ] = None,
) -> None:
    """Simulate one scenario with one planner and report the outcome.

    Prints the scenario, the metrics, the outcome (reached, stuck, timeout or collision) and
    a sparkline trace of the resultant force, the clearance and, for the fuzzy planner, the
    fuzzy repulsion gain η; writes the whole run to an MCAP log for Foxglove or
    [bold]fuzzapf inspect[/bold]. Without a SCENARIO it runs fig6_moving, the paper's Fig. 6.
    With [bold]--check[/bold] the exit code tells whether the scenario's expect block held.

    The run is streamed to its log (a fixed number of steps in memory, however long it
    is); with [bold]--keep-partial[/bold] an interrupted run leaves the steps so far as a
    log of its own.

    Example: [bold]fuzzapf run fig4_goal_near_obstacle --planner traditional --check[/bold]
    """
    from ..log import LogSink
    from ..report import StepProgress, Traces, check_verdict, run_report, run_summary, trace_width

    where = Where()
    traces: Traces | None = None
    sink: LogSink | None = None
    with user_errors(), interruptible(where):
        if planner is not None:
            _check_planner(planner)
        if no_log and out_path is not None:
            raise UserError("--out and --no-log contradict each other; pass one of them")
        target = None if out_path is None else output_file(out_path)
        partial = None if keep_partial is None else output_file(keep_partial)
        scn = load(scenario, max_obstacles, streamed=True)
        if partial is not None and _same_file(partial, target or _log_path(
                scn, planner or scn.planner.kind)):
            raise UserError(f"--keep-partial {keep_partial}: the same file as the log; "
                            "give the partial run a path of its own")

        def sinks(label: str) -> list[RecordSink]:
            # streamed: the record goes to the log's spool and the trace, never held whole
            nonlocal traces, sink
            traces = Traces(label)
            if no_log and partial is None:
                return [traces]
            path = target or _log_path(scn, label)
            sink = LogSink(None if no_log else path,
                           folder=(path if partial is None else partial).parent)
            return [sink, traces]

        try:
            try:
                with StepProgress(err, f"{scn.name} · {planner or scn.planner.kind}") as bar:
                    result = _simulate(scn, planner, _source(scenario),
                                       where.steps(scn.sim.dt, bar), sinks)
            except KeyboardInterrupt as exc:
                _keep_partial(exc, sink, partial, where)
                raise
            log = None
            if sink is not None and sink.path is not None:
                where.at = f"writing the log {sink.path}"
                log = str(sink.write(result))  # atomic; an OutputError names the file
        finally:
            if sink is not None:
                sink.close()
    summary = run_summary(result, log)
    info = err if as_json else out
    if as_json:
        print_json(summary)
        if log is not None:
            err.print(f"log: {log}", markup=False)
    else:
        out.print(run_report(result, log, trace_width(out.width), traces))
    if traces is not None:
        traces.close()
    if check:
        passed, verdict = check_verdict(summary)
        info.print(verdict)
        if not passed:
            raise typer.Exit(EXIT_CHECK_FAILED)


@command
def compare(
    planners: Annotated[
        list[str],
        typer.Argument(metavar="PLANNER",
                       help="Planners to compare, by registered name (e.g. traditional "
                       "fuzzy), each optionally with a reading of the paper (fuzzy@paper, "
                       "fuzzy@robust); 'vs' between names is optional."),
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
    max_obstacles: MaxObstaclesOpt = None,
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

    A planner name may carry a reading of the paper, so the two readings run side by side:
    [bold]fuzzapf compare fuzzy@paper vs fuzzy@robust[/bold] (the reading's keys replace the
    file's own; docs/model.md, "Readings").

    Example: [bold]fuzzapf compare traditional vs fuzzy -s fig6_moving[/bold]
    """
    from ..log import LogSink
    from ..report import StepProgress, compare_table, run_summary
    from ..scenario import bundled_scenarios, file_stem, resolve_scenario

    where = Where()
    with user_errors(), interruptible(where):
        names = list(dict.fromkeys(
            _check_planner(p) for p in planners if p.lower() not in _VS))
        if not names:
            raise UserError("name at least one planner, e.g. `fuzzapf compare traditional "
                            "vs fuzzy`")
        refs = list(dict.fromkeys(scenario)) if scenario else list(bundled_scenarios())
        if not refs:
            raise UserError("no scenarios: pass --scenario FILE (no bundled scenarios found)")
        # the same file named twice (by name and by path) runs once
        def key(ref: str) -> object:
            return ref if ref == "-" else resolve_scenario(ref).resolve()

        by_path = {key(ref): ref for ref in reversed(refs)}
        refs = [ref for ref in refs if by_path[key(ref)] == ref]
        scns = [load(ref, max_obstacles) for ref in refs]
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
                path = _log_path(scn, name)
                # streamed to its log unless the overlay figures need the records
                sink = None if no_log or plot_dir is not None else LogSink(path)
                try:
                    result = _simulate(
                        scn, name, _source(ref),
                        where.steps(scn.sim.dt, label=f"{scn.name} · {name}"),
                        None if sink is None else (lambda _label, s=sink: [s]))
                    where.at = f"writing the log {path}"
                    log = (None if no_log else str(sink.write(result)) if sink is not None
                           else _write_log(result, path))
                finally:
                    if sink is not None:
                        sink.close()
                summaries.append(run_summary(result, log))
                if plot_dir is not None:
                    by_scn.setdefault(scn.name or "scenario", []).append(result)
                bar.advance()
        figures = _plot_compare(by_scn, plot_dir) if plot_dir is not None else []
    logs = [str(s["log"]) for s in summaries if s["log"] is not None]
    where = (f"{len(logs)} log(s) written under {Path(logs[0]).parent}/" if logs
             else "no logs written (--no-log)")
    if as_json:
        print_json({"results": summaries})
        if logs:
            err.print(where, markup=False)
    else:
        out.print(compare_table(summaries))
        out.print(where, style="dim", markup=False)
    for fig in figures:
        err.print(f"wrote {fig}", markup=False)


def _plot_compare(by_scn: dict[str, list[Run]], plot_dir: Path) -> list[Path]:
    with plot_errors():
        from ..plot import plot_compare_dir

        return plot_compare_dir(by_scn, plot_dir)
