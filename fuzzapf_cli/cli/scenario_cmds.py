"""Commands about scenario files: `validate`, `schema`, `scenarios`."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Annotated

import typer

from ..errors import EXIT_USER
from ..io_safety import write_atomic

if TYPE_CHECKING:
    from ..scenario import Problem, Scenario
from .common import (
    JsonOpt,
    MaxObstaclesOpt,
    UserError,
    command,
    err,
    load,
    out,
    output_file,
    print_json,
    user_errors,
    write_schema,
)


@command
def validate(
    files: Annotated[
        list[str],
        typer.Argument(metavar="FILE", help="Scenario files (or bundled scenario names)."),
    ],
    as_json: JsonOpt = False,
    max_obstacles: MaxObstaclesOpt = None,
) -> None:
    """Check scenario files without simulating; report every problem with file:line:column.

    Every problem in a file is reported, not only the first: YAML syntax, unknown or
    misspelt keys, values out of range, impossible geometry. Exit code 0 when all files are
    valid, 2 when any is not.

    Example: [bold]fuzzapf validate scenarios/*.yaml[/bold]
    """
    from ..report import validation_table
    from ..scenario import ScenarioError

    results: list[tuple[str, Scenario | None, list[Problem]]] = []
    with user_errors():  # a bad FUZZAPF_MAX_* setting
        for ref in files:
            try:
                results.append((ref, load(ref, max_obstacles), []))
            except ScenarioError as exc:
                results.append((ref, None, exc.problems))
    if as_json:
        print_json({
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
        raise typer.Exit(EXIT_USER)


@command
def schema(
    output: Annotated[
        str | None, typer.Option("-o", "--out", help="Write to this file instead of stdout "
                                 "(missing folders are created).")
    ] = None,
) -> None:
    """Print the JSON Schema of a scenario file, for editors with a YAML language server.

    Put [bold]# yaml-language-server: $schema=PATH/scenario.schema.json[/bold] on the first
    line of a scenario to get completion and checks while typing.

    Example: [bold]fuzzapf schema -o scenario.schema.json[/bold]
    """
    from ..scenario import Scenario

    write_schema(Scenario.model_json_schema(), output)


@command
def scenarios(as_json: JsonOpt = False) -> None:
    """List the bundled scenarios (the paper's experiments and failure cases).

    Each one is a YAML file shipped with the package: its name, obstacle count and what it
    shows. Run one by name, or copy its file (see --json for paths) as a starting point.

    Example: [bold]fuzzapf run fig5_narrow_channel[/bold]
    """
    from ..scenario import bundled_scenarios, load_scenario

    rows = []
    with user_errors():
        loaded = {name: (path, load_scenario(path)) for name, path in bundled_scenarios().items()}
    for name, (path, scn) in loaded.items():
        rows.append({"name": name, "description": scn.description, "path": str(path),
                     "obstacles": len(scn.obstacles), "expect": scn.expect.outcomes()})
    if as_json:
        print_json({"scenarios": rows})
        return
    from rich.table import Table
    from rich.text import Text

    table = Table("name", "obstacles", "description", title="bundled scenarios")
    for r in rows:
        table.add_row(Text(r["name"], style="bold"), str(r["obstacles"]), Text(r["description"]))
    out.print(table)


@command
def init(
    file: Annotated[str, typer.Argument(
        metavar="[FILE]", help="Where to write the scenario (missing folders are created); '-' for "
        "standard output.")
    ] = "scenario.yaml",
    force: Annotated[bool, typer.Option("--force", help="Overwrite FILE if it exists.")
                     ] = False,
) -> None:
    """Write a commented starter scenario that validates: robot, goal, a still and a moving
    obstacle, the planner, and every section explained.

    Missing folders in FILE's path are created; an existing FILE is kept unless
    [bold]--force[/bold].

    Example: [bold]fuzzapf init my_world.yaml && fuzzapf run my_world.yaml[/bold]
    """
    from importlib import resources

    text = (resources.files("fuzzapf_cli") / "data" / "starter.yaml").read_text("utf-8")
    if file == "-":
        sys.stdout.write(text)
        return
    with user_errors():
        target = output_file(file)
        if target.exists() and not force:
            raise UserError(f"{file} exists; pass --force to overwrite it")
        write_atomic(target, text)
    err.print(f"wrote {file}; next: fuzzapf validate {file} && fuzzapf run {file}",
              markup=False)
