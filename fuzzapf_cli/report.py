"""Terminal rendering with rich: scenario summaries, validation results, run reports.

Pure presentation: functions here take already-computed objects (scenarios, runs, log
summaries) and return rich renderables, JSON-ready dicts or strings; they never simulate or
read files. The one stateful helper, `StepProgress`, draws a transient progress bar on a
console it is given (stderr in the CLI).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from types import TracebackType
from typing import TYPE_CHECKING, Any, Literal, Self

import numpy as np
from rich import box
from rich.console import Console, Group, RenderableType
from rich.markup import escape
from rich.panel import Panel
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
)
from rich.table import Table
from rich.text import Text

from .scenario import Problem, Scenario, planner_kind
from .spill import Column

if TYPE_CHECKING:
    from .engine import Record, Run
    from .planners import Planner


def _vec(v: tuple[float, float]) -> str:
    return f"({v[0]:g}, {v[1]:g})"


def _planner_settings(scn: Scenario, planner: str) -> str:
    """The settings the planner reads: its own parameter sections (`Planner.parameters`:
    orca, dwa) as key=value, else the APF gains."""
    from pydantic import BaseModel

    from .planners import declared

    p = scn.planner
    names = declared(planner).parameters
    sections = [getattr(p, n) for n in names if isinstance(getattr(p, n, None), BaseModel)]
    if sections and len(sections) == len(names):
        return "  ".join(" ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                                  for k, v in sec.model_dump().items()) for sec in sections)
    return f"ξ={p.xi:g} η={p.eta:g} n={p.n:g} K_v={p.k_v:g} K'_v={p.k_v_rep:g}"


def scenario_summary(scn: Scenario, planner: str | None = None) -> Panel:
    """A panel describing the scenario's bodies and planner settings.

    `planner` is the planner actually used when it differs from the scenario's `planner.kind`
    (`--planner` given); the panel then says so.
    """
    p = scn.planner
    kind = p.kind if planner in (None, p.kind) else f"{planner} (scenario says {p.kind})"
    head = Table.grid(padding=(0, 2))
    head.add_column(style="bold")
    head.add_column()
    head.add_row("robot", f"start {_vec(scn.robot.start)}  v {_vec(scn.robot.velocity)}  "
                 f"r {scn.robot.radius:g}")
    head.add_row("goal", f"{_vec(scn.goal.position)}  v {_vec(scn.goal.velocity)}  "
                 f"tolerance {scn.goal.tolerance:g}")
    head.add_row("planner", f"{kind}  {_planner_settings(scn, planner or p.kind)}")
    head.add_row("sim", f"dt {scn.sim.dt:g} s, at most {scn.sim.max_steps} steps, "
                 f"1 unit = {scn.units.meters_per_unit:g} m")
    obs = Table(title=f"{len(scn.obstacles)} obstacle(s)", show_edge=False, expand=False)
    for col in ("#", "name", "position", "velocity", "body", "influence ρ0"):
        obs.add_column(col)
    for i, ob in enumerate(scn.obstacles):
        moving = _vec(ob.velocity) + (f" +{len(ob.velocity_schedule)} changes"
                                      if ob.velocity_schedule else "")
        obs.add_row(str(i), escape(ob.name or ""), _vec(ob.position), moving,
                    ob.shape().describe(), f"{ob.influence:g}")
    title = f"[bold]{escape(scn.name)}[/bold]"
    body: list = [head]
    if scn.description:
        body.insert(0, Text(scn.description, style="italic"))
    if scn.obstacles:
        body.append(obs)
    return Panel(Group(*body), title=title, title_align="left")


def validation_table(results: list[tuple[str, Scenario | None, list[Problem]]]) -> Group:
    """One line per file: a check mark and the scenario name, or its located problems."""
    lines: list[Text] = []
    for path, scn, problems in results:
        if scn is not None:
            lines.append(Text.assemble(("✓ ", "green bold"), (path, "bold"),
                                       f"  {scn.name}: {len(scn.obstacles)} obstacle(s)"))
        else:
            lines.append(Text.assemble(("✗ ", "red bold"), (path, "bold"),
                                       f"  {len(problems)} problem(s)"))
            lines.extend(Text("    " + p.format(), style="red") for p in problems)
    return Group(*lines)


# --------------------------------------------------------------------------- run summaries

OUTCOME_STYLE = {"reached": "green", "stuck": "yellow", "timeout": "yellow", "collision": "red"}

#: The `run --json` fields scripts rely on (README, "Commands"), in order; extras follow.
CONTRACT_FIELDS = ("scenario", "planner", "outcome", "steps", "sim_time", "path_length",
                   "min_clearance", "collisions", "oscillations", "log")


def expected_outcome(scn: Scenario, planner: str) -> str | None:
    """The scenario's `expect` entry for `planner`, or None when it sets none."""
    value = getattr(scn.expect, planner_kind(planner), None)
    return None if value is None else str(value)


def run_summary(run: Run, log: str | None) -> dict[str, Any]:
    """The JSON summary of one run (`run --json`, and each item of `compare --json`).

    The contract fields first (CONTRACT_FIELDS), then time_to_goal, mean_force,
    heading_smoothness, reason, att_dominance (fraction of steps with U_att > ΣU_rep; None for
    a planner without potentials) and `expected` (the scenario's expectation for this
    planner).
    """
    m = run.metrics.to_dict()
    summary: dict[str, Any] = {
        "scenario": run.scenario.name,
        "planner": run.planner,
        "outcome": m["outcome"],
        "steps": m["steps"],
        "sim_time": m["sim_time"],
        "path_length": m["path_length"],
        "min_clearance": m["min_clearance"],
        "collisions": m["collisions"],
        "oscillations": m["oscillations"],
        "log": log,
    }
    for key in ("time_to_goal", "mean_force", "heading_smoothness", "reason", "att_dominance"):
        summary[key] = m[key]
    summary["expected"] = expected_outcome(run.scenario, run.planner)
    return summary


def check_verdict(summary: Mapping[str, Any]) -> tuple[bool, Text]:
    """(passed, message) for `run --check`: passed is False only on a set, unmet expectation."""
    want, got, who = summary["expected"], summary["outcome"], summary["planner"]
    where = f"{summary['scenario']}: expect.{who}"
    if want is None:
        return True, Text(f"check: {where} is not set; nothing to check (outcome {got})",
                          style="dim")
    if want == got:
        return True, Text.assemble(("✓ check passed: ", "green bold"),
                                   f"{where} = {want}, outcome {got}")
    return False, Text.assemble(("✗ check failed: ", "red bold"),
                                f"{where} = {want}, but the outcome was {got}")


# --------------------------------------------------------------------------- sparklines

SPARK_CHARS = "▁▂▃▄▅▆▇█"

Reduce = Literal["mean", "min", "max"]
_REDUCERS: dict[str, Callable[..., Any]] = {"mean": np.mean, "min": np.min, "max": np.max}


def resample(values: Sequence[float] | np.ndarray | Column, width: int,
             reduce: Reduce = "mean") -> np.ndarray:
    """`values` squeezed into at most `width` buckets of consecutive samples.

    Each bucket is reduced with `reduce` (mean, min or max) over its finite samples; a bucket
    with none is NaN. Series no longer than `width` are returned unchanged (as floats).
    `values` may be a `spill.Column` (a streamed run's series), read a bucket at a time.
    """
    if width < 1:
        raise ValueError(f"width must be >= 1, got {width}")
    a = values if isinstance(values, Column) else np.asarray(values, dtype=float).ravel()
    n = len(a)
    if n <= width:
        return a[0:n].copy()
    fn = _REDUCERS[reduce]
    out = np.empty(width)
    each, extra = divmod(n, width)  # np.array_split's buckets: the first `extra` one longer
    lo = 0
    for i in range(width):
        hi = lo + each + (i < extra)
        chunk = a[lo:hi]
        finite = chunk[np.isfinite(chunk)]
        out[i] = fn(finite) if finite.size else math.nan
        lo = hi
    return out


def sparkline(values: Sequence[float] | np.ndarray, width: int = 60, *,
              reduce: Reduce = "mean", lo: float | None = None,
              hi: float | None = None) -> str:
    """A one-line unicode chart (▁ lowest … █ highest) of `values`, at most `width` columns.

    Longer series are resampled (see `resample`). The scale runs from `lo` to `hi` (default:
    the finite minimum and maximum); values outside are clipped, non-finite ones drawn as a
    space. A constant series is drawn at the bottom. Empty input gives "".
    """
    a = resample(values, width, reduce)
    finite = a[np.isfinite(a)]
    if finite.size == 0:
        return " " * a.size
    lo = float(finite.min()) if lo is None else lo
    hi = float(finite.max()) if hi is None else hi
    span = hi - lo
    top = len(SPARK_CHARS) - 1
    chars = []
    for v in a:
        if not math.isfinite(v):
            chars.append(" ")
        elif span <= 0:
            chars.append(SPARK_CHARS[0])
        else:
            level = round((min(max(v, lo), hi) - lo) / span * top)
            chars.append(SPARK_CHARS[level])
    return "".join(chars)


def _num(v: float | None, unit: str = "", digits: int = 4) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool | int | np.integer):
        return f"{v}{unit}"
    if not math.isfinite(v):
        return str(v)
    return f"{v:.{digits}g}{unit}"


TRACE_MARGIN = 34  # columns the trace needs besides the sparkline (label, range, padding)


def trace_width(console_width: int, preferred: int = 60) -> int:
    """Sparkline width that fits a console `console_width` columns wide (at least 10)."""
    return max(10, min(preferred, console_width - TRACE_MARGIN))


def _trace_rows(rec: Record, cls: type[Planner]) -> list[tuple[str, np.ndarray, Reduce, str]]:
    """(label, per-step series, reduce, unit) of the trace of a run of the planner class
    `cls` (`planners.declared`), from a record or a chunk of it (every series is per step,
    so chunks give the whole run's series piece by piece)."""
    vel = None if cls.records_forces() else rec.channel("velocity")
    rows: list[tuple[str, np.ndarray, Reduce, str]] = [
        ("|F_total|", np.hypot(rec.f_total[:, 0], rec.f_total[:, 1]), "max", "")
        if vel is None else ("|v| commanded", np.hypot(vel[:, 0], vel[:, 1]), "max", " m/s")]
    if rec.clearance.size:
        rows.append(("min clearance", rec.clearance.min(axis=1), "min", " u"))
    for ch in cls.channels:
        series = rec.channel(ch.name)
        if ch.trace is None or series is None or not series.size:
            continue
        if ch.per == "obstacle":
            series = getattr(np, ch.trace)(series, axis=1)
        rows.append((f"{ch.trace} {ch.label or ch.name}", series, ch.trace,
                     f" {ch.unit}" if ch.unit else ""))
    return rows


class Traces:
    """The trace of a streamed run (`simulate(..., sink=)`), fed its record chunk by chunk:
    the per-step series in `spill.Column`s (on disk past a size), so `trace` draws the same
    sparklines as from the whole record."""

    def __init__(self, planner: str) -> None:
        from .planners import declared

        self.declared = declared(planner)
        self.rows: list[tuple[str, Column, Reduce, str]] | None = None
        self.ranges: list[tuple[float, float]] = []  # finite min, max of each series
        self.t_end = 0.0

    def __call__(self, rec: Record) -> None:
        rows = _trace_rows(rec, self.declared)
        if self.rows is None:
            self.rows = [(label, Column(), reduce, unit) for label, _, reduce, unit in rows]
            self.ranges = [(math.inf, -math.inf)] * len(rows)
        for j, ((_, col, _, _), (_, series, _, _)) in enumerate(
                zip(self.rows, rows, strict=True)):
            col.add(np.array(series, dtype=float))
            finite = series[np.isfinite(series)]
            if finite.size:
                lo, hi = self.ranges[j]
                self.ranges[j] = (min(lo, float(finite.min())), max(hi, float(finite.max())))
        if len(rec):
            self.t_end = float(rec.t[-1])

    def close(self) -> None:
        for _, col, _, _ in self.rows or ():
            col.close()


def trace(run: Run, width: int = 60, traces: Traces | None = None) -> Table:
    """Sparklines over the run: |F_total| (peak per column; for a planner that commands a
    velocity, that speed), the minimum clearance (lowest per column) and the channels the
    planner marks for the trace (the fuzzy planner: its mean η over obstacles). A streamed
    run (no record) draws from its `traces`."""
    rows: list[tuple[str, np.ndarray | Column, Reduce, str]]
    if traces is None:
        if run.record is None:
            raise ValueError("a streamed run's trace needs its Traces")
        from .log import recorded_planner

        rows = list(_trace_rows(run.record, recorded_planner(run)))
        n = len(run.record)
        t_end = float(run.record.t[-1]) if n else 0.0
        ranges = []
        for _, series, _, _ in rows:
            finite = series[np.isfinite(series)]  # type: ignore[index]
            ranges.append((float(finite.min()), float(finite.max())) if finite.size
                          else (math.inf, -math.inf))
    else:
        rows = list(traces.rows or [])
        n = len(rows[0][1]) if rows else 0
        t_end, ranges = traces.t_end, traces.ranges
    per = max(1, math.ceil(n / width))
    table = Table(title="trace", title_justify="left", show_edge=False, box=None,
                  show_header=False, padding=(0, 1),
                  caption=(f"t = 0 … {t_end:g} s, {n} samples"
                           + (f", ≈{per} per column" if per > 1 else "")),
                  caption_justify="left")
    table.add_column(style="bold", no_wrap=True, min_width=13)
    table.add_column(no_wrap=True, style="cyan", min_width=min(width, n))
    table.add_column(no_wrap=True, style="dim")
    for (label, series, reduce, unit), (lo, hi) in zip(rows, ranges, strict=True):
        rng = (f"{_short(lo)} … {_short(hi)}{unit}" if lo <= hi else "no data")
        table.add_row(label, sparkline(series, width, reduce=reduce), rng)
    return table


# --------------------------------------------------------------------------- tables

#: (metric key, label, unit) for the metrics table, in display order.
METRIC_ROWS = (
    ("steps", "steps", ""),
    ("sim_time", "simulated time", " s"),
    ("time_to_goal", "time to goal", " s"),
    ("path_length", "path length", " units"),
    ("min_clearance", "min clearance", " units"),
    ("collisions", "collisions", ""),
    ("oscillations", "oscillations", ""),
    ("mean_force", "mean |F|", ""),
    ("heading_smoothness", "heading change Σ|Δψ|", " rad"),
    ("att_dominance", "U_att > ΣU_rep (fraction of steps)", ""),
)


def _short(v: float | None) -> str:
    """At most 5 characters for table cells: 4 significant digits, 3 decimals below 1."""
    if v is None:
        return "–"
    if isinstance(v, bool | int | np.integer) or not math.isfinite(v):
        return str(v)
    if abs(v) >= 1000:
        return f"{v:.0f}"
    return f"{v:.4g}" if abs(v) >= 1 else f"{v:.3f}"


def outcome_text(outcome: str | None, reason: str | None = None) -> Text:
    """The outcome in its colour (reached green, stuck/timeout yellow, collision red)."""
    name = outcome or "unknown"
    text = Text(name, style=f"bold {OUTCOME_STYLE.get(name, 'magenta')}")
    if reason:
        text.append(f" — {reason}", style="default")
    return text


def metrics_table(metrics: Mapping[str, Any], title: str = "metrics") -> Table:
    """Metric / value rows for any mapping with Metrics' keys (missing keys are skipped)."""
    table = Table(title=title, title_justify="left", show_header=False, expand=False)
    table.add_column(style="bold")
    table.add_column(justify="right")
    for key, label, unit in METRIC_ROWS:
        if key in metrics:
            table.add_row(label, _num(metrics[key], unit if metrics[key] is not None else ""))
    return table


def run_report(run: Run, log: str | None, width: int = 60,
               traces: Traces | None = None) -> Group:
    """The whole `run` report: scenario header, metrics, coloured outcome, trace, log line
    (the trace of a streamed run from its `traces`)."""
    m = run.metrics
    parts: list[RenderableType] = [
        scenario_summary(run.scenario, run.planner),
        metrics_table(m.to_dict()),
        Text.assemble(("outcome: ", "bold"), outcome_text(m.outcome, m.reason)),
        Text(""),
        trace(run, width, traces),
        Text(""),
    ]
    if log is not None:
        parts.append(Text.assemble(("log: ", "bold"), log))
        parts.append(Text(f"     open it in Foxglove, or: fuzzapf inspect {log}", style="dim"))
    else:
        parts.append(Text("log: not written (--no-log)", style="dim"))
    return Group(*parts)


# (summary key, column header, best rule, among reached only)
_COMPARE_COLUMNS: tuple[tuple[str, str, Literal["min", "max"] | None, bool], ...] = (
    ("steps", "steps", "min", True),
    ("sim_time", "time", "min", True),
    ("path_length", "path", "min", True),
    ("min_clearance", "clear.", "max", False),
    ("oscillations", "osc.", "min", False),
    ("heading_smoothness", "Σ|Δψ|", "min", True),
)


def best_values(rows: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """Per metric, the best value among `rows` (one scenario's runs).

    Shortest steps/time/path and least heading change among the runs that reached the goal;
    largest clearance and fewest oscillations among all runs. Metrics with no candidate are
    left out.
    """
    best: dict[str, float] = {}
    for key, _, rule, reached_only in _COMPARE_COLUMNS:
        if rule is None:
            continue
        vals = [r[key] for r in rows
                if r.get(key) is not None and (not reached_only or r["outcome"] == "reached")]
        if vals:
            best[key] = min(vals) if rule == "min" else max(vals)
    return best


def compare_table(summaries: Iterable[Mapping[str, Any]]) -> Group:
    """One row per scenario × planner, grouped under each scenario's name; the best value of
    each metric per scenario in bold green (see `best_values`). Takes `run_summary` dicts in
    the order given. An `expect` column appears when any scenario sets expectations.

    One small table per scenario (column widths shared, header once), so long scenario
    names do not cost a column and the table fits an 80-column terminal.
    """
    rows = list(summaries)
    by_scn: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        by_scn.setdefault(str(r["scenario"]), []).append(r)
    with_expect = any(r.get("expected") is not None for r in rows)
    headers = ["  planner", "outcome"] + (["expect"] if with_expect else [])
    headers += [header for _, header, _, _ in _COMPARE_COLUMNS]

    groups: list[tuple[str, list[list[Text]]]] = []
    for scn_name, group in by_scn.items():
        best = best_values(group)
        lines: list[list[Text]] = []
        for r in group:
            cells = [Text("  " + str(r["planner"])), outcome_text(r["outcome"])]
            if with_expect:
                want = r.get("expected")
                cells.append(Text("") if want is None else Text("✓", style="green")
                             if want == r["outcome"] else Text(f"✗ {want}", style="red"))
            for key, _, _, reached_only in _COMPARE_COLUMNS:
                v = r.get(key)
                is_best = (key in best and v == best[key]
                           and (not reached_only or r["outcome"] == "reached"))
                cells.append(Text(_short(v), style="bold green" if is_best else ""))
            lines.append(cells)
        groups.append((scn_name, lines))
    widths = [max([len(h)] + [c.cell_len for _, lines in groups for row in lines
                              for c in row[i:i + 1]]) for i, h in enumerate(headers)]
    n_left = 3 if with_expect else 2

    def table(title: str | None, header: bool) -> Table:
        t = Table(title=title, title_justify="left", title_style="bold", box=box.SIMPLE_HEAD,
                  show_header=header, show_edge=False, pad_edge=False, padding=(0, 1, 0, 0))
        for i, (h, w) in enumerate(zip(headers, widths, strict=True)):
            t.add_column(h, width=w, no_wrap=True, justify="left" if i < n_left else "right")
        return t

    planners = list(dict.fromkeys(str(r["planner"]) for r in rows))
    title = f"{' vs '.join(planners)} on {len(groups)} scenario(s)"
    parts: list[RenderableType] = [Text(title, style="bold"), table(None, True)]
    for scn_name, lines in groups:
        t = table(escape(scn_name), False)
        for cells in lines:
            t.add_row(*cells)
        parts.append(t)
    parts.append(Text("bold green: best per scenario (steps, time, path, Σ|Δψ|: among the runs "
                      "that reached); time in s, path and clearance in units, Σ|Δψ| in rad",
                      style="dim"))
    return Group(*parts)


# --------------------------------------------------------------------------- logs


def _time_s(value: Any) -> str:
    """A log time (seconds of simulated time, as `summarize_log` gives it)."""
    if isinstance(value, int | float | np.number) and not isinstance(value, bool):
        return f"{float(value):g} s"
    return "–" if value is None else str(value)


def log_report(info: Mapping[str, Any]) -> Group:
    """`fuzzapf inspect`: the `log.summarize_log` dict as a header, metrics and topics."""
    head = Table.grid(padding=(0, 2))
    head.add_column(style="bold")
    head.add_column()
    head.add_row("scenario", escape(str(info.get("scenario") or "–")))
    head.add_row("planner", escape(str(info.get("planner") or "–")))
    metrics = info.get("metrics") or {}
    head.add_row("outcome", outcome_text(info.get("outcome"), metrics.get("reason")))
    head.add_row("sim clock", f"{_time_s(info.get('start_time'))} … "
                 f"{_time_s(info.get('end_time'))}")
    if info.get("fuzzapf_log", True):
        head.add_row("written by", escape(f"fuzzapf {info.get('tool_version') or '?'}"))
    else:
        head.add_row("written by", Text(f"{info.get('library') or 'another tool'} — not a "
                                        "fuzzapf log", style="yellow"))
    topics = Table("topic", "messages", "schema", title="topics", title_justify="left")
    topics.columns[1].justify = "right"
    for name, t in sorted((info.get("topics") or {}).items()):
        topics.add_row(Text(name), str(t.get("messages", "?")), Text(str(t.get("schema") or "–")))
    parts: list[RenderableType] = [
        Panel(head, title=f"[bold]{escape(str(info.get('path', 'log')))}[/bold]",
              title_align="left")]
    if metrics:
        parts.append(metrics_table(metrics))
    parts.append(topics)
    return Group(*parts)


# --------------------------------------------------------------------------- progress

LONG_RUN_STEPS = 300  # a run's bar appears once it passes this many steps


class StepProgress:
    """A transient progress bar on `console`, drawn only when it is a terminal.

    As a run's `progress=` callback (`bar(step, max_steps)`) it stays invisible until the run
    passes `after` steps, so short runs print nothing. `advance()` / `describe()` drive it as a
    job counter (compare). Use it as a context manager so the bar is always removed.
    """

    def __init__(self, console: Console, label: str, *, total: int | None = None,
                 after: int = LONG_RUN_STEPS) -> None:
        self.console, self.label, self.total, self.after = console, label, total, after
        self._bar: Progress | None = None
        self._task: TaskID | None = None
        self.enabled = console.is_terminal and not console.is_dumb_terminal

    speed_estimate_period = 30.0  # seconds of history behind a rate (rich's default)
    refresh_per_second = 10.0  # redraws (rich's default)

    def _columns(self) -> tuple[Any, ...]:
        return (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                TimeElapsedColumn())

    def _start(self, total: int | None, completed: int = 0) -> None:
        self._bar = Progress(
            *self._columns(), console=self.console, transient=True, redirect_stdout=False,
            redirect_stderr=False, speed_estimate_period=self.speed_estimate_period,
            refresh_per_second=self.refresh_per_second)
        self._bar.start()
        self._task = self._bar.add_task(escape(self.label), total=total, completed=completed)

    def __call__(self, step: int, max_steps: int) -> None:
        if not self.enabled:
            return
        if self._bar is None:
            if step < self.after:
                return
            self._start(max_steps)
        if step % 10 == 0 and self._bar is not None and self._task is not None:
            self._bar.update(self._task, completed=step)

    def describe(self, text: str) -> None:
        """Show what is running now (starts the bar when it has a total)."""
        if not self.enabled:
            return
        if self._bar is None:
            self._start(self.total)
        if self._bar is not None and self._task is not None:
            self._bar.update(self._task, description=escape(text))

    def advance(self, n: int = 1) -> None:
        if self._bar is not None and self._task is not None:
            self._bar.update(self._task, advance=n)

    @property
    def shown(self) -> bool:
        return self._bar is not None

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


# --------------------------------------------------------------------------- fuzzy controllers


def _set_params(s: Mapping[str, Any]) -> str:
    if s["mf"] == "gauss":
        return f"gauss  mean {s['mean']:.4g}  σ {s['sigma']:.4g}"
    values = s["points"] if "points" in s else s["params"]
    return f"{s['mf']}  " + " ".join(f"{p:.4g}" for p in values)


def _variable_table(var: Mapping[str, Any], mu: np.ndarray | None, width: int,
                    role: str) -> Table:
    """One row per set: name, parameters and (unless a Sugeno term) its membership drawn
    over the universe."""
    lo, hi = var["universe"]
    period = " (periodic)" if var.get("period") else ""
    title = Text.assemble(f"{role} ", (var["name"], "bold"), f" ∈ [{lo:.4g}, {hi:.4g}]{period}")
    table = Table(title=title, box=box.SIMPLE, title_justify="left", pad_edge=False)
    table.add_column("set", style="bold")
    table.add_column("membership function" if mu is not None else "term")
    if mu is not None:
        table.add_column(f"μ over the universe, {lo:.3g} … {hi:.3g}", no_wrap=True)
    for j, s in enumerate(var["sets"]):
        cells = [Text(s["name"]), _set_params(s)]
        if mu is not None:
            cells.append(sparkline(mu[:, j], width, lo=0.0, hi=1.0))
        table.add_row(*cells)
    return table


def _rule_table(d: Mapping[str, Any]) -> Table:
    if d["rules"] and isinstance(d["rules"][0], dict):
        return _rule_list(d)
    in1, in2 = d["inputs"]
    table = Table(title=Text(f"rules: {d['output']['name']} for ({in1['name']} rows, "
                             f"{in2['name']} columns)"), box=box.SIMPLE_HEAVY,
                  title_justify="left")
    table.add_column(Text(f"{in1['name']} \\ {in2['name']}"), style="bold")
    for s in in2["sets"]:
        table.add_column(Text(s["name"]), justify="center")
    styles = {0: "dim", 1: "", 2: "yellow", 3: "bold red"}
    out_names = [s["name"] for s in d["output"]["sets"]]
    for s, row in zip(in1["sets"], d["rules"], strict=True):
        cells = [Text(c, style=styles.get(out_names.index(c), "")) for c in row]
        table.add_row(Text(s["name"]), *cells)
    return table


def _rule_list(d: Mapping[str, Any]) -> Table:
    table = Table(title=Text(f"rules ({len(d['rules'])})"), box=box.SIMPLE_HEAVY,
                  title_justify="left")
    for col in ("#", "if", "then", "weight"):
        table.add_column(col, justify="right" if col in ("#", "weight") else "left")
    for i, r in enumerate(d["rules"], start=1):
        conn = f" {r.get('connective', 'and')} "
        cond = conn.join(f"{k} is not {v['not']}" if isinstance(v, dict) else f"{k} is {v}"
                         for k, v in r["if"].items())
        then = ", ".join(f"{k} is {v}" for k, v in r["then"].items())
        table.add_row(str(i), Text(cond), Text(then), f"{r.get('weight', 1.0):g}")
    return table


def fuzzy_report(controllers: Mapping[str, Any], width: int = 40) -> Group:
    """Sets (with their membership functions drawn as sparklines) and rule tables."""
    parts: list[RenderableType] = []
    for key, ctl in controllers.items():
        d = ctl.to_dict()
        outs = [d["output"]] if "output" in d else d["outputs"]
        sampled = (f"{d['defuzzification']} over {d['resolution']} samples"
                   if d.get("type", "mamdani") == "mamdani" else d["defuzzification"])
        parts.append(Text(f"controller {key}: ({', '.join(v['name'] for v in d['inputs'])}) → "
                          f"{', '.join(v['name'] for v in outs)}   {d.get('type', 'mamdani')}, "
                          f"{d['and']} AND, {d.get('or', 'max')} OR, {d['implication']} "
                          f"implication, {d['aggregation']} aggregation, {sampled}",
                          style="bold cyan"))
        for i, var in enumerate(d["inputs"]):
            x = np.linspace(*var["universe"], width)
            parts.append(_variable_table(var, ctl.membership(i, x), width, f"input {i + 1}"))
        for o, var in enumerate(outs):
            y = np.linspace(*var["universe"], width)
            mu = ctl.output_membership(y, output=o) if d.get("type") != "sugeno" else None
            role = "output" if len(outs) == 1 else f"output {o + 1}"
            parts.append(_variable_table(var, mu, width, role))
        parts.append(_rule_table(d))
    return Group(*parts)


# --------------------------------------------------------------------------- sweeps


def _pct(v: float | None) -> str:
    return "–" if v is None else f"{100 * v:.1f}%"


def _p_value(p: float) -> str:
    if p == 0.0:  # below the smallest double: the exact value underflows
        return "< 1e-300"
    return f"{p:.3g}" if p >= 1e-4 else f"{p:.1e}"


def counted(n: int, word: str) -> str:
    """`n word`, the word in the plural unless n is 1 (1 world, 2 worlds, 0 worlds)."""
    return f"{n} {word}{'' if n == 1 else 's'}"


def sweep_tables(summary: Mapping[str, Any], title: str | None = None) -> Group:
    """A sweep's summary (`sweep.stats.summarize`): per planner the success rate with its
    Wilson interval and the failure rates; the medians (IQR) over the worlds every planner
    reached; per planner pair the discordant worlds and the exact McNemar p-value."""
    def table(*headers: str) -> Table:
        t = Table(box=box.SIMPLE_HEAD, pad_edge=False)
        for i, h in enumerate(headers):
            t.add_column(h, justify="left" if i == 0 else "right")
        return t

    rates = table("planner", "success", "95% Wilson", "collision", "stuck", "timeout")
    medians = table("planner", "time to goal", "IQR", "path length", "IQR")
    for name, s in summary["planners"].items():
        lo, hi = s["wilson95"]
        rates.add_row(escape(name), _pct(s["success_rate"]), f"{_pct(lo)}–{_pct(hi)}",
                      _pct(s["collisions_rate"]), _pct(s["stuck_rate"]),
                      _pct(s["timeout_rate"]))
        medians.add_row(escape(name), _num(s["median_time_to_goal"]),
                        _num(s["iqr_time_to_goal"], digits=3), _num(s["median_path_length"]),
                        _num(s["iqr_path_length"], digits=3))
    head = Text(f"{title}: " if title else "", style="bold")
    head.append(f"{counted(summary['worlds'], 'world')} "
                f"({counted(summary['episodes'], 'episode')})", style="")
    every = "the planner" if len(summary["planners"]) == 1 else "every planner"
    reached = counted(summary["all_reached"], "world")
    parts: list[RenderableType] = [head, rates,
                                   Text(f"medians over the {reached} {every} reached",
                                        style="dim"), medians]
    if summary["pairs"]:
        pt = table("A", "B", "A only", "B only", "McNemar p")
        for p in summary["pairs"]:
            pt.add_row(escape(p["a"]), escape(p["b"]), str(p["a_only"]), str(p["b_only"]),
                       _p_value(p["p_value"]))
        parts += [Text("paired on the same worlds (A only: A reached where B did not), exact "
                       "McNemar test", style="dim"), pt]
    return Group(*parts)


class RateColumn(TextColumn):
    """Finished episodes per second of a progress task."""

    def __init__(self) -> None:
        super().__init__("")

    def render(self, task: Any) -> Text:
        speed = task.finished_speed or task.speed
        return Text("–/s" if speed is None else f"{speed:,.0f} episodes/s")


class SweepProgress(StepProgress):
    """A sweep's progress bar on `console` (stderr): episodes done, episodes/s and the ETA
    (`bar(done, total)`); drawn only on a terminal, removed when the context ends."""

    speed_estimate_period = 10.0
    # it moves once a batch: redrawn 10 times a second it cost the parent ~2 % of a core,
    # which the workers on the other cores lack
    refresh_per_second = 2.0

    def __init__(self, console: Console, label: str) -> None:
        super().__init__(console, label, after=0)

    def _columns(self) -> tuple[Any, ...]:
        from rich.progress import TimeRemainingColumn

        return (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                RateColumn(), TextColumn("ETA"), TimeRemainingColumn())

    def __call__(self, done: int, total: int) -> None:  # type: ignore[override]
        if not self.enabled:
            return
        if self._bar is None:
            self._start(total, done)
        elif self._task is not None:
            self._bar.update(self._task, completed=done)
