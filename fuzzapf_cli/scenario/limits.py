"""Resource limits of a scenario file: size, YAML expansion, nesting, obstacles, memory.

A scenario is data a user may have been sent. Without limits a 9-level alias bomb expands to
gigabytes, 5,000 nested `[` exhaust the parser's recursion, and a 50 MB file with 800,000
obstacles is accepted after minutes. Each limit gives a located message that names the limit
and how to raise it. The defaults (README "Limits and errors") are far above any scenario
the paper or the bundled files need; each can be raised with an environment variable, and
obstacles also with `--max-obstacles` on the commands that load scenarios.
"""

from __future__ import annotations

import dataclasses
import os
import re
from dataclasses import dataclass

from ..errors import FuzzapfError

MiB = 1024 * 1024

# Bytes per simulated step held by a run: the engine's Record (8-byte floats: 14 per step
# plus 12 per obstacle, with up to 2x slack as its buffers grow by doubling) and the log
# writer's per-step texts (about 300 bytes). Measured: 716 B/step at 1 obstacle, 100k steps.
STEP_BYTES_FIXED = 16 * 14 + 300
STEP_BYTES_PER_OBSTACLE = 16 * 12


def _physical_memory() -> int:
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # not POSIX: assume a small machine
        return 8 * 1024 * MiB


@dataclass(frozen=True)
class Limits:
    """The limits one load applies. `Limits.from_env()` reads the overrides."""

    max_file_bytes: int = 16 * MiB
    max_nodes: int = 2_000_000  # YAML nodes after alias expansion
    max_aliases: int = 10_000  # uses of `*anchor`
    max_depth: int = 64  # nesting of mappings and lists
    max_obstacles: int = 10_000
    max_memory_bytes: int = dataclasses.field(default_factory=lambda: _physical_memory() // 2)
    # the run is streamed (`fuzzapf run`): it holds a chunk of steps, not all of them, so
    # max_steps × bodies is not checked against memory
    streamed: bool = False

    @classmethod
    def from_env(cls, **overrides: int | bool | None) -> Limits:
        """Defaults, then FUZZAPF_MAX_* environment variables, then non-None `overrides`."""
        values: dict[str, int | bool] = {}
        for f in dataclasses.fields(cls):
            if f.name not in ENV:
                continue
            raw = os.environ.get(ENV[f.name])
            if raw:
                values[f.name] = parse_size(raw, ENV[f.name])
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)

    def step_bytes(self, obstacles: int) -> int:
        return STEP_BYTES_FIXED + STEP_BYTES_PER_OBSTACLE * obstacles


ENV = {
    "max_file_bytes": "FUZZAPF_MAX_FILE_BYTES",
    "max_nodes": "FUZZAPF_MAX_YAML_NODES",
    "max_aliases": "FUZZAPF_MAX_YAML_ALIASES",
    "max_depth": "FUZZAPF_MAX_YAML_DEPTH",
    "max_obstacles": "FUZZAPF_MAX_OBSTACLES",
    "max_memory_bytes": "FUZZAPF_MAX_MEMORY",
}

_SIZE = re.compile(r"^\s*([0-9]+)\s*([kKmMgGtT]?)i?[bB]?\s*$")
_SCALE = {"": 1, "k": 1024, "m": MiB, "g": 1024 * MiB, "t": 1024 * 1024 * MiB}


class LimitSettingError(FuzzapfError, ValueError):
    """A FUZZAPF_MAX_* variable that is not a size."""


def parse_size(text: str, what: str) -> int:
    """`123`, `64k`, `512M`, `4G`, `2GiB` -> a positive int (binary multiples)."""
    m = _SIZE.match(text)
    if not m or int(m.group(1)) <= 0:
        raise LimitSettingError(f"{what}={text!r}: expected a positive whole number, "
                                "optionally with k, M, G (e.g. 4G)")
    return int(m.group(1)) * _SCALE[m.group(2).lower()]


def fmt_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} GiB"  # pragma: no cover
