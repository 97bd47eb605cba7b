"""Regenerate the README figures in docs/img/: `python docs/img/regenerate.py`.

Runs the bundled scenarios in-process (no logs needed) and draws them with
`fuzzapf_cli.plot`, the same code as `fuzzapf plot` and `fuzzapf fuzzy surface`. The output
is deterministic: rerunning without code changes rewrites identical files.
"""

from __future__ import annotations

from pathlib import Path

from fuzzapf_cli.engine import simulate
from fuzzapf_cli.plot import plot_fuzzy_surfaces, plot_runs
from fuzzapf_cli.scenario import load_scenario, resolve_scenario

HERE = Path(__file__).resolve().parent


def main() -> None:
    scn = load_scenario(resolve_scenario("fig4_goal_near_obstacle"))
    runs = [simulate(scn, p) for p in ("traditional", "fuzzy")]
    tb3 = load_scenario(resolve_scenario("turtlebot3_world"))
    map_runs = [simulate(tb3, p) for p in ("traditional", "fuzzy")]
    written = [
        plot_runs(runs, HERE / "fig4_traditional_vs_fuzzy.png"),
        plot_runs(map_runs, HERE / "turtlebot3_world.png", panels=("clearance",)),
        plot_fuzzy_surfaces(HERE / "fuzzy_surfaces.png"),
    ]
    for path in written:
        print(f"{path.relative_to(HERE.parent.parent)}  {path.stat().st_size // 1024} KiB")


if __name__ == "__main__":
    main()
