"""The `fuzzy` command group: show, evaluate, draw and convert fuzzy systems — the paper's
two controllers (`eta`, `k_v_rep`, or a scenario's) or MATLAB `.fis` / fuzzylite `.fll` files."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from .common import (
    JsonOpt,
    UserError,
    app,
    err,
    load,
    out,
    output_file,
    plot_errors,
    print_json,
    unwrapped,
    user_errors,
)

if TYPE_CHECKING:
    from ..fuzzy import Controller

fuzzy_app = typer.Typer(
    help="Fuzzy systems: the paper's controllers or .fis/.fll files — show, evaluate, draw, "
         "convert.",
    rich_markup_mode="rich", no_args_is_help=True,
)
app.add_typer(fuzzy_app, name="fuzzy")

SystemFileArg = Annotated[str | None, typer.Argument(
    metavar="[FILE]", help="A .fis or .fll file. Default: the paper's two controllers.")]
ScenarioOpt = Annotated[str | None, typer.Option(
    "--scenario", "-s", metavar="SCENARIO",
    help="Use this scenario's planner.fuzzy section. Default: the paper's controllers.")]
InputOpt = Annotated[list[str] | None, typer.Option(
    "--input", "-i", metavar="NAME=VALUE",
    help="An input value (repeatable), e.g. --input service=3.")]
PAPER_KEYS = ("eta", "k_v_rep")


def _controllers(scenario: str | None) -> dict[str, Any]:
    from ..fuzzy import controllers_from_config, paper_controllers

    if scenario is None:
        return paper_controllers()
    return controllers_from_config(load(scenario).planner.fuzzy)


def _is_file(target: str) -> bool:
    return target not in PAPER_KEYS or Path(target).is_file()


def _from_file(path: str) -> Controller:
    from ..fuzzy import Controller
    from ..fuzzy.formats import read_system

    return Controller(read_system(path))


def _systems(file: str | None, scenario: str | None) -> dict[str, Controller]:
    """The systems `show` and `surface` draw: FILE's, else the (scenario's) paper controllers."""
    if file is None:
        return _controllers(scenario)
    name, ctl = _target(file, scenario)
    return {name: ctl}


def _target(target: str, scenario: str | None) -> tuple[str, Controller]:
    """(display name, controller) for `eta`, `k_v_rep` or a file."""
    if not _is_file(target):
        return target, _controllers(scenario)[target]
    if scenario is not None:
        raise UserError("--scenario selects the paper's controllers; it does not apply to a "
                        f"file ({target})")
    from ..fuzzy.formats import FORMATS

    if Path(target).suffix.lower() not in FORMATS:
        raise UserError(f"{target!r} is neither a controller ({', '.join(PAPER_KEYS)}) nor a "
                        f"fuzzy-system file ({', '.join(FORMATS)})")
    ctl = _from_file(target)
    return ctl.spec.name or Path(target).stem, ctl


def _pairs(items: list[str] | None, what: str = "--input") -> dict[str, float]:
    values: dict[str, float] = {}
    for item in items or []:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise UserError(f"{what} {item!r}: expected NAME=VALUE")
        try:
            v = float(text)
        except ValueError:
            raise UserError(f"{what} {item}: {text!r} is not a number") from None
        if not math.isfinite(v):
            raise UserError(f"inputs must be finite numbers: {what} {item}")
        values[name] = v
    return values


@fuzzy_app.command("show")
@unwrapped
def fuzzy_show(
    file: SystemFileArg = None,
    scenario: ScenarioOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Print fuzzy systems: every set with its membership function drawn, and the rules (the
    paper's Tables 1 and 2 by default). The JSON loads back as a system spec.

    Example: [bold]fuzzapf fuzzy show scenarios/fuzzy/eta.fis --json[/bold]
    """
    from ..report import fuzzy_report

    with user_errors():
        ctl = _systems(file, scenario)
    if as_json:
        print_json(next(iter(ctl.values())).to_dict() if file is not None
                   else {key: c.to_dict() for key, c in ctl.items()})
    else:
        out.print(fuzzy_report(ctl))


@fuzzy_app.command("eval")
@unwrapped
def fuzzy_eval(
    target: Annotated[str, typer.Argument(
        metavar="eta|k_v_rep|FILE", help="A paper controller, or a .fis/.fll file.")],
    inputs: InputOpt = None,
    d: Annotated[float | None, typer.Option("--d", help="Distance input d (m).")] = None,
    theta: Annotated[float | None, typer.Option(
        "--theta", help="Angle input θ (rad), heading to obstacle.")] = None,
    dv: Annotated[float | None, typer.Option("--dv", help="Velocity input ΔV in [-1, 1].")] = None,
    csv_in: Annotated[str | None, typer.Option(
        "--csv", metavar="IN.csv", help="Evaluate every row (a header row of input names).")
    ] = None,
    csv_out: Annotated[str | None, typer.Option(
        "--out", "-o", metavar="OUT.csv", help="With --csv: the inputs and one column per "
        "output (missing folders are created).")] = None,
    scenario: ScenarioOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Evaluate a fuzzy system at one point (or every row of a CSV file) and print the crisp
    outputs.

    eta takes --d and --theta; k_v_rep takes --dv and --theta; a file's inputs are given as
    --input NAME=VALUE. Inputs outside a universe are clipped to it (periodic ones wrap).

    Example: [bold]fuzzapf fuzzy eval eta --d 0.3 --theta 0.2[/bold];
    [bold]fuzzapf fuzzy eval tipper.fis --input service=3 --input food=8 --json[/bold];
    [bold]fuzzapf fuzzy eval tipper.fis --csv in.csv -o out.csv[/bold]
    """
    with user_errors():
        name, c = _target(target, scenario)
        if (csv_in is None) != (csv_out is None):
            raise UserError("--csv IN.csv and --out OUT.csv go together")
        if csv_in is not None:
            rows = _eval_csv(c, csv_in, output_file(csv_out or ""))
            err.print(f"wrote {csv_out} ({rows} rows)", markup=False)
            return
        given = {k: v for k, v in {"d": d, "theta": theta, "dv": dv}.items() if v is not None}
        bad = [f"--{n} {v}" for n, v in given.items() if not math.isfinite(v)]
        if bad:
            raise UserError(f"inputs must be finite numbers: {', '.join(bad)}")
        given.update(_pairs(inputs))
        names = c.input_names
        flag = (lambda n: f"--{n}") if not _is_file(target) else (lambda n: f"--input {n}=…")
        missing = [n for n in names if n not in given]
        if missing:
            raise UserError(f"{name} needs " + " and ".join(flag(n) for n in names)
                            + f" (missing: {', '.join(flag(n) for n in missing)})")
        extra = [n for n in given if n not in names]
        if extra:
            raise UserError(f"{name} does not take {', '.join(flag(n) for n in extra)} "
                            f"(its inputs: {', '.join(names)})")
        values = c.evaluate_named({n: given[n] for n in names})
        outputs = {k: float(v) for k, v in values.items()}
    if as_json:
        if not _is_file(target):
            print_json({"controller": target, "inputs": {n: given[n] for n in names},
                        "output": outputs[c.output_name]})
        else:
            print_json({"file": target, "inputs": {n: given[n] for n in names},
                        "outputs": {k: (v if math.isfinite(v) else None)
                                    for k, v in outputs.items()}})
    else:
        for k, v in outputs.items():
            out.print(f"{k} = {v:.6g}", markup=False)


def _eval_csv(c: Controller, path: str, target: Path) -> int:
    """Evaluate every row of `path`; write inputs and outputs to `target`. Returns rows."""
    import numpy as np

    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise UserError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: cannot read: {exc}") from None
    if not rows:
        raise UserError(f"{path}: empty; the first row must name the inputs")
    header = [h.strip() for h in rows[0]]
    names = c.input_names
    missing = [n for n in names if n not in header]
    if missing:
        raise UserError(f"{path}:1: the header has no column for {', '.join(missing)} (the "
                        f"system's inputs: {', '.join(names)})")
    extra = [h for h in header if h not in names]
    if extra:
        raise UserError(f"{path}:1: {', '.join(map(repr, extra))} is not an input of the "
                        f"system (its inputs: {', '.join(names)})")
    cols = [header.index(n) for n in names]
    body = [(i, r) for i, r in enumerate(rows[1:], start=2) if any(x.strip() for x in r)]
    data = np.empty((len(body), len(names)))
    for k, (line, r) in enumerate(body):
        if len(r) != len(header):
            raise UserError(f"{path}:{line}: {len(r)} values, the header has {len(header)}")
        for j, col in enumerate(cols):
            try:
                v = float(r[col])
            except ValueError:
                raise UserError(f"{path}:{line}: column {names[j]!r}: {r[col]!r} is not a "
                                "number") from None
            if not math.isfinite(v):
                raise UserError(f"{path}:{line}: column {names[j]!r}: {r[col]} is not finite")
            data[k, j] = v
    result = c.evaluate_named({n: data[:, j] for j, n in enumerate(names)})
    from ..io_safety import atomic_output

    # atomic like every output: a full disk or an interrupt keeps the previous file, and
    # the error names it; missing folders are created
    with atomic_output(target, "w") as fh:
        w = csv.writer(fh)
        w.writerow([*names, *result])
        for k in range(len(body)):
            w.writerow([*(repr(float(v)) for v in data[k]),
                        *(repr(float(result[o][k])) for o in result)])
    return len(body)


@fuzzy_app.command("surface")
@unwrapped
def fuzzy_surface(
    file: SystemFileArg = None,
    out_file: Annotated[str, typer.Option(
        "--out", "-o", metavar="OUT.png|svg|pdf",
        help="The figure to write (missing folders are created).")] = "fig3.png",
    inputs: Annotated[list[str] | None, typer.Option(
        "--input", "-i", metavar="NAME=VALUE",
        help="Hold an input beyond the first two at this value (default: its midpoint).")
    ] = None,
    scenario: ScenarioOpt = None,
) -> None:
    """Draw input–output surfaces (as the paper's Fig 3: each output over the first two
    inputs) and the membership functions of every variable. Needs the plot extra.

    Example: [bold]fuzzapf fuzzy surface -o fig3.png[/bold];
    [bold]fuzzapf fuzzy surface scenarios/fuzzy/eta.fis -o eta.png[/bold]
    """
    with user_errors(), plot_errors():
        from ..plot import plot_fuzzy_surfaces

        target = output_file(out_file)
        ctl = _systems(file, scenario)
        fixed = _pairs(inputs)
        known = {n for c in ctl.values() for n in c.input_names}
        unknown = sorted(set(fixed) - known)
        if unknown:
            raise UserError(f"--input {unknown[0]}: no such input ({', '.join(sorted(known))})")
        path = plot_fuzzy_surfaces(target, ctl, fixed=fixed)
    err.print(f"wrote {path}", markup=False)


@fuzzy_app.command("convert")
@unwrapped
def fuzzy_convert(
    source: Annotated[str, typer.Argument(
        metavar="A.fis|A.fll|eta|k_v_rep", help="The system to read (or a paper controller).")],
    dest: Annotated[str, typer.Argument(metavar="B.fis|B.fll", help="The file to write.")],
    scenario: ScenarioOpt = None,
) -> None:
    """Convert a fuzzy system between MATLAB .fis and fuzzylite .fll (or export one of the
    paper's controllers). Warns on stderr about what the target format cannot hold (e.g. a
    periodic input: kept as a comment the other tool ignores).

    Example: [bold]fuzzapf fuzzy convert tipper.fis tipper.fll[/bold];
    [bold]fuzzapf fuzzy convert eta eta.fis[/bold]
    """
    with user_errors():
        from ..fuzzy.formats import format_for, write_system

        format_for(dest)  # an unknown suffix fails before reading
        target = output_file(dest)
        name, c = _target(source, scenario)
        spec = c.spec if c.spec.name is not None else c.spec.model_copy(update={"name": name})
        if spec.resolution != c.resolution:
            spec = spec.model_copy(update={"resolution": c.resolution})
        warnings = write_system(spec, target)
    for w in warnings:
        err.print(f"warning: {w}", style="yellow", markup=False, soft_wrap=True)
    err.print(f"wrote {dest}", markup=False)
