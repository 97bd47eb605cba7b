"""The figures' input: engine runs (`engine.Run`), simulated or read back from a log."""

from __future__ import annotations

from pathlib import Path

from ..engine import Run


def load_for_plot(path: str | Path) -> Run:
    """Read an MCAP log written by `fuzzapf run` for the figures: `log.read_log`'s run, its
    scenario parsed now from the YAML stored in the log (so radii, influence ranges and
    planner settings are exactly those of the run, and a logged scenario that no longer
    validates is reported while the logs are read, as a located error)."""
    from ..log import read_log  # the log package pulls in mcap; only needed when reading a file

    run = read_log(path)  # LogError (a ValueError) on a missing or damaged file
    run.scenario  # noqa: B018  (parsed and kept: Run.scenario)
    return run


def run_name(run: Run) -> str:
    """The run's name in titles and messages: its scenario's, else its log file's stem."""
    return run.scenario.name or (run.source.path.stem if run.source else "scenario")


def end_time(run: Run) -> float:
    """The time of the run's last recorded step (s)."""
    rec = run.record
    return float(rec.t[-1]) if rec is not None and len(rec) else 0.0
