"""Terminal rendering with rich: scenario summaries, validation results, run reports.

Pure presentation: functions here take already-computed objects and return rich renderables;
they never simulate or read files.
"""

from __future__ import annotations

from rich.console import Group
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from .scenario import Problem, Scenario


def _vec(v: tuple[float, float]) -> str:
    return f"({v[0]:g}, {v[1]:g})"


def scenario_summary(scn: Scenario) -> Panel:
    """A panel describing the scenario's bodies and planner settings."""
    p = scn.planner
    head = Table.grid(padding=(0, 2))
    head.add_column(style="bold")
    head.add_column()
    head.add_row("robot", f"start {_vec(scn.robot.start)}  v {_vec(scn.robot.velocity)}  "
                 f"r {scn.robot.radius:g}")
    head.add_row("goal", f"{_vec(scn.goal.position)}  v {_vec(scn.goal.velocity)}  "
                 f"tolerance {scn.goal.tolerance:g}")
    head.add_row("planner", f"{p.kind}  ξ={p.xi:g} η={p.eta:g} n={p.n:g} K_v={p.k_v:g} "
                 f"K'_v={p.k_v_rep:g}")
    head.add_row("sim", f"dt {scn.sim.dt:g} s, at most {scn.sim.max_steps} steps, "
                 f"1 unit = {scn.units.meters_per_unit:g} m")
    obs = Table(title=f"{len(scn.obstacles)} obstacle(s)", show_edge=False, expand=False)
    for col in ("#", "name", "position", "velocity", "radius", "influence ρ0"):
        obs.add_column(col)
    for i, ob in enumerate(scn.obstacles):
        moving = _vec(ob.velocity) + (f" +{len(ob.velocity_schedule)} changes"
                                      if ob.velocity_schedule else "")
        obs.add_row(str(i), ob.name or "", _vec(ob.position), moving, f"{ob.radius:g}",
                    f"{ob.influence:g}")
    title = f"[bold]{scn.name}[/bold]"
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
