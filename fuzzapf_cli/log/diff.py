"""Comparing two runs step by step within a tolerance: `fuzzapf diff` and the golden tests.

One comparison for both, so a user's golden logs and the project's own golden records agree
on what "the same run" means: every Record field, every common step, `|b - a| <= atol +
rtol·|a|` (numpy's isclose; NaN equals NaN), then the step counts and the outcome. The first
difference reported is the earliest step at which any field differs, with its topic in the
log and the element (e.g. `theta[1]`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..engine import Record
from .topics import FIELD_TOPICS

RTOL = 1e-9  # defaults: bit-for-bit runs pass, a changed model does not
ATOL = 1e-12  # for values that are 0 in one run and ~1e-17 in another


@dataclass(frozen=True)
class Divergence:
    """The earliest step at which a field differs beyond the tolerance."""

    step: int
    t: float
    topic: str
    field: str  # "theta[1]", "robot[0]", "t"
    a: float
    b: float

    def describe(self, a_name: str = "A", b_name: str = "B") -> str:
        rel = abs(self.b - self.a) / max(abs(self.a), 1e-300)
        return (f"first difference at step {self.step} (t = {self.t:g} s), topic "
                f"{self.topic}, field {self.field}: {a_name} {self.a!r}, {b_name} {self.b!r} "
                f"(relative difference {rel:.3g})")


def first_divergence(a: Mapping[str, np.ndarray], b: Mapping[str, np.ndarray], *,
                     rtol: float = RTOL, atol: float = ATOL) -> Divergence | str | None:
    """None if the steps both records have agree within tolerance; else the earliest
    difference, or a text when a field's shape per step differs (another obstacle count)."""
    n = min(len(a["t"]), len(b["t"]))
    first: tuple[int, str, tuple[int, ...]] | None = None
    for name in Record.FIELDS:
        if name not in a or name not in b:
            continue
        x, y = np.asarray(a[name])[:n], np.asarray(b[name])[:n]
        if x.shape[1:] != y.shape[1:]:
            return f"field {name} has shape {y.shape[1:]} per step in B, {x.shape[1:]} in A"
        bad = ~np.isclose(y, x, rtol=rtol, atol=atol, equal_nan=True)
        if bad.any():
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            if first is None or idx[0] < first[0]:
                first = (idx[0], name, idx)
    if first is None:
        return None
    step, name, idx = first
    sub = "".join(f"[{i}]" for i in idx[1:])
    return Divergence(step=step, t=float(np.asarray(b["t"])[step]),
                      topic=FIELD_TOPICS.get(name, ("?",))[0], field=f"{name}{sub}",
                      a=float(np.asarray(a[name])[idx]), b=float(np.asarray(b[name])[idx]))


@dataclass
class RunDiff:
    """How two runs differ: `same` when every check passed."""

    steps: tuple[int, int]
    outcome: tuple[str, str]
    first: Divergence | None = None
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def same(self) -> bool:
        return not self.problems

    def to_dict(self) -> dict[str, Any]:
        return {"same": self.same, "steps": list(self.steps), "outcome": list(self.outcome),
                "first": asdict(self.first) if self.first else None,
                "problems": self.problems, "notes": self.notes}


def compare_runs(a: Mapping[str, np.ndarray], b: Mapping[str, np.ndarray],
                 outcome: tuple[str, str], *, rtol: float = RTOL, atol: float = ATOL,
                 names: tuple[str, str] = ("A", "B")) -> RunDiff:
    """Compare two runs' records (field -> per-step array) and outcomes."""
    na, nb = len(a["t"]) - 1, len(b["t"]) - 1
    diff = RunDiff(steps=(na, nb), outcome=outcome)
    found = first_divergence(a, b, rtol=rtol, atol=atol)
    if isinstance(found, str):
        diff.problems.append(found)
    elif found is not None:
        diff.first = found
        diff.problems.append(found.describe(*names))
    if na != nb:
        diff.problems.append(f"step counts differ: {names[0]} {na} steps ({outcome[0]}), "
                             f"{names[1]} {nb} ({outcome[1]})")
    elif outcome[0] != outcome[1]:
        diff.problems.append(f"outcome: {names[0]} {outcome[0]}, {names[1]} {outcome[1]}")
    return diff


def diff_logs(a: str | Path, b: str | Path, *, rtol: float = RTOL, atol: float = ATOL
              ) -> RunDiff:
    """Compare two fuzzapf logs (LogError if either cannot be read as one)."""
    from .reader import LogSource, read_log

    la, lb = read_log(a), read_log(b)
    sa, sb = la.source, lb.source
    assert isinstance(sa, LogSource) and isinstance(sb, LogSource)
    diff = compare_runs(la.record.arrays(), lb.record.arrays(),  # type: ignore[union-attr]
                        (la.metrics.outcome, lb.metrics.outcome), rtol=rtol, atol=atol)
    # from the logs' metadata, never their parsed scenarios: a log whose scenario no longer
    # validates still compares
    for what, x, y in (("scenario", sa.scenario_name, sb.scenario_name),
                       ("planner", la.planner, lb.planner)):
        if x != y:
            diff.notes.append(f"{what}: A {x!r}, B {y!r}")
    if sa.scenario_yaml != sb.scenario_yaml:
        diff.notes.append("the logged scenarios differ (settings or defaults changed)")
    if sa.tool_version != sb.tool_version:
        diff.notes.append(f"written by fuzzapf {sa.tool_version} and {sb.tool_version}")
    return diff
