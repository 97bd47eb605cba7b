"""The `fuzzapf` command line (typer). Thin: parse options, call the stages, print.

User errors (bad files, bad options) exit 2 with a located message; an unexpected internal
error exits 1 with a one-line message, and its traceback only with `--debug`.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Annotated

import typer
from rich.console import Console

from . import __version__
from .report import scenario_summary, validation_table
from .scenario import (
    Problem,
    Scenario,
    ScenarioError,
    bundled_scenarios,
    load_scenario,
    resolve_scenario,
)

out = Console(highlight=False)
err = Console(stderr=True, highlight=False)

app = typer.Typer(
    name="fuzzapf",
    help=(
        "Simulate mobile-robot path planning with artificial potential fields: the traditional"
        " (Khatib) method, the improved repulsion with a goal-distance factor and velocity"
        " terms, and the dynamic fuzzy APF that tunes the repulsion gains per obstacle.\n\n"
        "Start with [bold]fuzzapf scenarios[/bold] to list the bundled paper experiments,"
        " then [bold]fuzzapf run fig4_goal_near_obstacle[/bold]."
    ),
    rich_markup_mode="rich",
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
        err.print(f"error: {exc}", style="red", markup=False)
        raise typer.Exit(2) from None


def _load(ref: str) -> Scenario:
    return load_scenario(resolve_scenario(ref))


def _print_json(obj: object) -> None:
    sys.stdout.write(json.dumps(obj, indent=2, allow_nan=False) + "\n")


# --------------------------------------------------------------------------- commands


@app.command()
def validate(
    files: Annotated[
        list[str], typer.Argument(help="Scenario files (or bundled scenario names).")
    ],
    as_json: JsonOpt = False,
) -> None:
    """Check scenario files without simulating; report every problem with file:line:column.

    Exit code 0 when all files are valid, 2 when any is not.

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


@app.command()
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
    if output:
        with open(output, "w", encoding="utf-8") as fh:
            fh.write(text)
        err.print(f"wrote {output}")
    else:
        sys.stdout.write(text)


@app.command()
def scenarios(as_json: JsonOpt = False) -> None:
    """List the bundled scenarios (the paper's experiments and failure cases).

    Run one by name: [bold]fuzzapf run fig5_narrow_channel[/bold]
    """
    rows = []
    for name, path in bundled_scenarios().items():
        scn = load_scenario(path)
        rows.append({"name": name, "description": scn.description, "path": str(path),
                     "obstacles": len(scn.obstacles), "expect": scn.expect.model_dump()})
    if as_json:
        _print_json({"scenarios": rows})
        return
    from rich.table import Table

    table = Table("name", "obstacles", "description", title="bundled scenarios")
    for r in rows:
        table.add_row(f"[bold]{r['name']}[/bold]", str(r["obstacles"]), r["description"])
    out.print(table)


@app.command()
def run(
    scenario: Annotated[
        str, typer.Argument(help="Scenario file or bundled name.")
    ] = "fig4_goal_near_obstacle",
    as_json: JsonOpt = False,
) -> None:
    """Simulate one scenario with one planner and report the outcome.

    Example: [bold]fuzzapf run scenarios/fig4_goal_near_obstacle.yaml[/bold]
    """
    with _user_errors():
        scn = _load(scenario)
    if as_json:
        _print_json({"scenario": scn.name, "validated": True, "simulated": False})
        return
    out.print(scenario_summary(scn))
    out.print("[yellow]The simulation engine is not built yet: this scenario was validated, "
              "not simulated.[/yellow]")


# --------------------------------------------------------------------------- entry point


def main() -> None:
    """Console-script entry point: run the app, map internal errors to exit 1."""
    try:
        app()
    except Exception as exc:
        if _DEBUG["on"] or "--debug" in sys.argv:
            raise
        err.print(f"internal error: {type(exc).__name__}: {exc} (rerun with --debug for the "
                  "traceback)", style="red", markup=False)
        sys.exit(1)


if __name__ == "__main__":
    main()
