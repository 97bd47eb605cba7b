"""The `sweep` command group: run a sweep file, export one of its worlds, re-summarise results.

`fuzzapf sweep FILE` is short for `fuzzapf sweep run FILE`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Any

import typer
from typer.core import TyperGroup

from ..io_safety import write_atomic
from .common import (
    JsonOpt,
    UserError,
    app,
    err,
    out,
    output_file,
    plot_errors,
    print_json,
    user_errors,
    write_schema,
)


class _DefaultRun(TyperGroup):
    """`sweep FILE ...` runs FILE: anything that is not a subcommand goes to `run`."""

    def parse_args(self, ctx: typer.Context, args: list[str]) -> list[str]:
        if args and args[0] not in self.commands and args[0] not in ("-h", "--help"):
            args = ["run", *args]
        return super().parse_args(ctx, args)


sweep_app = typer.Typer(
    cls=_DefaultRun,
    help="Many drawn worlds per planner, paired: [bold]fuzzapf sweep FILE[/bold] runs a sweep "
    "file ([bold]sweep run[/bold]); [bold]sweep export[/bold] writes one of its worlds as a "
    "scenario; [bold]sweep report[/bold] re-summarises a results file.",
    rich_markup_mode="rich", no_args_is_help=True,
)
app.add_typer(sweep_app, name="sweep")

SweepArg = Annotated[str, typer.Argument(metavar="FILE", help="The sweep file (YAML).")]
ByOpt = Annotated[str | None, typer.Option(
    "--by", metavar="KEY", help="Also summarise per value of this column (a grid key such as "
    "planner.xi, kind, ...).")]


def _plan(path: str) -> Any:
    from ..sweep import DrawError, Plan

    try:
        return Plan.load(path)
    except DrawError as exc:
        raise UserError(f"{path}: {exc}") from None


def _doc(text: str) -> str:
    return "\n\n".join(" ".join(par.split()) for par in text.strip().split("\n\n"))


def _summary_json(rows: list[dict[str, Any]], planners: list[str] | None,
                  by: str | None) -> dict[str, Any]:
    from ..sweep import summarize, summarize_by

    s = summarize(rows, planners)
    if by is not None:
        if rows and by not in rows[0]:
            raise UserError(f"--by {by}: no such column (columns: {', '.join(rows[0])})")
        s["groups"] = summarize_by(rows, by, planners)
    return s


def _print_summary(s: dict[str, Any], title: str) -> None:
    from ..report import sweep_tables

    out.print(sweep_tables(s, title))
    for g in s.get("groups", []):
        point = g.get("grid_point")
        label = (f"grid {g['value']} ({', '.join(f'{k} = {v}' for k, v in point.items())})"
                 if point is not None else f"{g['by']} = {g['value']}")
        out.print(sweep_tables(g, label))


@sweep_app.command("run", help=_doc("""
    Run a sweep: every planner on the same drawn worlds, one results row per episode × grid
    point × planner, then the summary (success rates with 95 % Wilson intervals, failure
    rates, medians, and the paired exact McNemar test per planner pair).

    Results are written per batch, so an interrupted sweep (Ctrl-C, SIGTERM) keeps its rows;
    [bold]--resume[/bold] runs only the missing ones. [bold]--scheduler local[/bold] starts a
    Dask LocalCluster, [bold]--scheduler tcp://HOST:8786[/bold] uses a running one (the
    `dask` extra).

    Example: [bold]fuzzapf sweep clutter.yaml -o results.csv --workers 2[/bold]
    """))
def sweep_run(
    file: SweepArg,
    output: Annotated[str | None, typer.Option(
        "-o", "--out", metavar="RESULTS", help="results.csv or results.parquet (Parquet needs "
        "the `parquet` extra). Default: runs/<sweep name>.csv. Missing folders are created.")
    ] = None,
    workers: Annotated[int | None, typer.Option(
        "--workers", "-w", min=1, help="Worker processes. Default: the number of cores.")] = None,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", metavar="local|tcp://HOST:PORT",
        help="Run the batches on Dask: a LocalCluster, or the scheduler at this address.")
    ] = None,
    logs: Annotated[str, typer.Option(
        "--logs", metavar="none|failures|all",
        help="Write MCAP logs of no episodes, the failed ones, or all (next to the results, "
        "in <results>-logs/).")] = "none",
    resume: Annotated[bool, typer.Option(
        "--resume", help="Keep the rows already in the results file; run only the missing.")
    ] = False,
    by: ByOpt = None,
    engine: Annotated[str, typer.Option(
        "--engine", metavar="auto|lockstep|episode",
        help="auto: a batch's episodes advance together for planners whose runs are then "
        "their own (batch-invariant: every built-in planner), on their own otherwise; "
        "lockstep: together for every planner; episode: each on its own, as `run`.")] = "auto",
    as_json: JsonOpt = False,
) -> None:
    from ..report import SweepProgress, counted
    from ..scenario import file_stem
    from ..sweep import LOG_CHOICES, DrawError, TableError, run_sweep

    with user_errors():
        if engine not in ("auto", "lockstep", "episode"):
            raise UserError(f"--engine {engine}: choose auto, lockstep or episode")
        if logs not in LOG_CHOICES:
            raise UserError(f"--logs {logs}: choose one of {', '.join(LOG_CHOICES)}")
        if scheduler is not None and scheduler != "local" and "://" not in scheduler:
            raise UserError(f"--scheduler {scheduler}: give `local` or an address such as "
                            "tcp://HOST:8786")
        plan = _plan(file)
        target = output_file(output or Path("runs") / f"{file_stem(plan.name)}.csv")
        if target.suffix.lower() not in (".csv", ".parquet", ".pq"):
            raise UserError(f"{target}: results go to a .csv or .parquet file")
        log_dir = target.with_name(target.stem + "-logs") if logs != "none" else None
        n = workers or os.cpu_count() or 1
        try:
            with SweepProgress(err, plan.name) as bar:
                result = run_sweep(plan, target, workers=n, scheduler=scheduler,
                                   resume=resume, logs=logs, log_dir=log_dir, progress=bar,
                                   lockstep={"auto": None, "lockstep": True,
                                             "episode": False}[engine])
        except DrawError as exc:
            raise UserError(f"{file}: {exc}") from None
        except (TableError, RuntimeError) as exc:
            raise UserError(str(exc)) from None
        by = by or ("grid" if len(plan.spec.grid_points) > 1
                    else "kind" if len(plan.spec.kinds) > 1 else None)
        summary = _summary_json(result.rows, plan.spec.planners, by)
        if by == "grid":
            for g in summary["groups"]:
                g["grid_point"] = plan.spec.grid_points[int(g["value"])]
    summary.update(
        redrawn={**result.redrawn, "total": sum(result.redrawn.values())},
        wall_s=result.wall_s, results=str(target), rows=len(result.rows), ran=result.ran,
        interrupted=result.interrupted, logs=None if log_dir is None else str(log_dir))
    if as_json:
        print_json(summary)
    else:
        _print_summary(summary, plan.name)
        red = summary["redrawn"]
        out.print(f"{summary['episode_steps']:,} episode-steps in {result.wall_s:.1f} s; "
                  f"{counted(red['total'], 'world')} redrawn ({red['overlap']} overlapping, "
                  f"{red['goal_in_obstacle']} goal in an obstacle, {red['invalid']} invalid); "
                  f"results: {target}", markup=False)
    if result.interrupted:
        spec = plan.spec
        total = spec.episodes * len(spec.planners) * len(spec.grid_points)
        err.print(f"interrupted: {len(result.rows)} of {total} rows in {target}; run again "
                  "with --resume to finish", markup=False)
        raise typer.Exit(result.exit_code)


@sweep_app.command("export", help=_doc("""
    Write one world of a sweep as a scenario file: [bold]fuzzapf run[/bold] on it reproduces
    the sweep's row for that episode (outcome, steps and metrics).

    Example: [bold]fuzzapf sweep export clutter.yaml --episode 17 --planner fuzzy -o ep.yaml[/bold]
    """))
def sweep_export(
    file: SweepArg,
    episode: Annotated[int, typer.Option("--episode", "-e", min=0, help="Episode index.")],
    output: Annotated[str, typer.Option("-o", "--out", metavar="EP.yaml",
                                        help="The scenario file to write (missing folders "
                                        "are created).")],
    planner: Annotated[str | None, typer.Option(
        "--planner", "-p", help="planner.kind of the scenario. Default: the sweep's first.")
    ] = None,
    grid: Annotated[int, typer.Option("--grid", "-g", min=0,
                                      help="Grid point index (the `grid` column).")] = 0,
) -> None:
    import yaml

    from ..planners.registry import split_variant
    from ..sweep import DrawError

    with user_errors():
        plan = _plan(file)
        spec = plan.spec
        if episode >= spec.episodes:
            raise UserError(f"--episode {episode}: the sweep has episodes 0–{spec.episodes - 1}")
        if grid >= len(spec.grid_points):
            raise UserError(f"--grid {grid}: the sweep has grid points 0–"
                            f"{len(spec.grid_points) - 1}")
        name = planner or spec.planners[0]
        if name not in spec.planners:
            raise UserError(f"--planner {name}: the sweep runs {', '.join(spec.planners)}")
        try:
            scn = plan.scenario(plan.episode(episode), grid)
        except DrawError as exc:
            raise UserError(f"{file}: {exc}") from None
        target = output_file(output)
        data = scn.model_dump(mode="json")
        # an escape variant (fuzzy+wall_follow) is its planner with `planner.escape` set
        kind, strategy = split_variant(name)
        data["planner"]["kind"] = kind
        if strategy is not None:
            data["planner"]["escape"] = strategy
        text = (f"# episode {episode}, grid point {grid} of sweep {file} "
                f"(fuzzapf sweep export)\n")
        text += yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=100)
        write_atomic(target, text)
    err.print(f"wrote {target}", markup=False)


@sweep_app.command("report", help=_doc("""
    Summarise a results file again (CSV or Parquet): the same tables as the sweep printed,
    optionally per value of a column, and a figure: success rate with its interval against
    the --by column, and the distributions of time-to-goal and clearance per planner.

    Example: [bold]fuzzapf sweep report results.csv --by planner.xi --plot sweep.png[/bold]
    """))
def sweep_report(
    results: Annotated[str, typer.Argument(metavar="RESULTS", help="results.csv or .parquet")],
    by: ByOpt = None,
    plot: Annotated[str | None, typer.Option(
        "--plot", metavar="OUT.png", help="Also draw the figure (the `plot` extra).")] = None,
    as_json: JsonOpt = False,
) -> None:
    from ..sweep import TableError, read_table

    with user_errors():
        try:
            rows = read_table(Path(results))
        except TableError as exc:
            raise UserError(str(exc)) from None
        if not rows:
            raise UserError(f"{results}: has no rows")
        summary = _summary_json(rows, None, by)
        summary["results"] = results
        figure = None
        if plot is not None:
            target = output_file(plot)
            with plot_errors():
                from ..plot.sweep import sweep_figure

                figure = sweep_figure(rows, target, by=by, title=Path(results).name)
            summary["plot"] = str(figure)
    if as_json:
        print_json(summary)
    else:
        _print_summary(summary, results)
        if figure is not None:
            err.print(f"wrote {figure}", markup=False)


@sweep_app.command("schema", help=_doc("""
    Print the JSON Schema of a sweep file (for editors with a YAML language server).

    Example: [bold]fuzzapf sweep schema -o sweep.schema.json[/bold]
    """))
def sweep_schema(
    output: Annotated[str | None, typer.Option("-o", "--out", help="Write to this file instead "
                                               "of stdout (missing folders are created).")]
    = None,
) -> None:
    from ..sweep import SweepSpec

    write_schema(SweepSpec.model_json_schema(), output)
