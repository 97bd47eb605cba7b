"""Shared fixtures: a scenario-file writer and a CLI runner."""

from __future__ import annotations

import os
import textwrap
from collections.abc import Callable
from pathlib import Path

import matplotlib
import pytest
from hypothesis import settings
from typer.testing import CliRunner

from fuzzapf_cli.cli import app

matplotlib.use("Agg")

# A CI run must not fail on examples no earlier run drew: by default every property test replays
# the same examples (derandomized, no database, no deadline on a loaded machine).
# FUZZAPF_HYPOTHESIS=explore draws fresh ones and keeps failures in .hypothesis/ for hunting.
settings.register_profile("fuzzapf-ci", derandomize=True, database=None, deadline=None,
                          print_blob=True)
settings.register_profile("explore", deadline=None, print_blob=True)
settings.load_profile(os.environ.get("FUZZAPF_HYPOTHESIS", "fuzzapf-ci"))

@pytest.fixture
def write_scenario(tmp_path: Path) -> Callable[[str, str], Path]:
    """Write dedented YAML text to tmp_path/NAME.yaml and return the path."""

    def write(text: str, name: str = "scn") -> Path:
        p = tmp_path / f"{name}.yaml"
        p.write_text(textwrap.dedent(text), encoding="utf-8")
        return p

    return write


@pytest.fixture
def cli() -> Callable[..., object]:
    """Invoke the typer app in-process; returns click's Result (exit_code, stdout, stderr)."""
    runner = CliRunner()

    def invoke(*args: str) -> object:
        return runner.invoke(app, [str(a) for a in args], catch_exceptions=False)

    return invoke
