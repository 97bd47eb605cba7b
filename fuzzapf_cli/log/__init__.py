"""MCAP run logs: write a `Run` so Foxglove shows it without any setup, read it back.

Layout (all channels: message encoding `json`, schema encoding `jsonschema`; the README
section "Run logs (MCAP) and Foxglove" shows how to open it in Foxglove):

| topic         | schema                   | when                                         |
|---------------|--------------------------|----------------------------------------------|
| `/scene`      | foxglove.SceneUpdate     | every step: robot, goal, obstacles (body and |
|               |                          | translucent influence disc), force arrows    |
| `/tf`         | foxglove.FrameTransform  | every step: `world` → `robot` (heading)      |
| `/robot/pose` | foxglove.PoseInFrame     | every step                                   |
| `/robot/path` | foxglove.PosesInFrame    | decimated: about 50 messages and the last    |
| `/state`      | fuzzapf.State            | every step: t, positions, velocities, ...    |
| `/forces`     | fuzzapf.Forces           | every step: att, rep[], rep_sum, total,      |
|               |                          | total_norm (|F_total|),                      |
|               |                          | u_att, u_rep_sum (potentials, if any); orca  |
|               |                          | and dwa: total (their commanded velocity)    |
| `/fuzzy`      | fuzzapf.Fuzzy            | every step: eta[], k_v_rep[], d[], theta[],  |
|               |                          | dv[] (only t for orca and dwa)               |
| `/planner`    | fuzzapf.Planner          | every step, only for planners with channels  |
|               |                          | of their own (orca, dwa): what they decide   |
| `/summary`    | fuzzapf.Summary          | once, at the last step: the metrics          |

plus a metadata record `fuzzapf` (scenario, planner, tool version, outcome, layout
parameters, what the planner declares: `planner_declares`), a metadata record `scenario`
and an attachment `scenario.yaml` holding the resolved scenario (every default filled in)
as YAML.

Every Record field lives in exactly one flat topic (`FIELD_TOPICS`), so `read_log` can rebuild
the engine's arrays exactly: JSON numbers are written with `float.__repr__`, which round-trips.
Bytes are deterministic: times come from the simulation clock (t = 0 at the start), the
header's library string is ours, JSON keys are sorted, nothing reads the wall clock.
"""

from __future__ import annotations

from .reader import LogSource, read_log, recorded_planner, summarize_log
from .scene import force_arrow_scale
from .topics import (
    BLOCK,
    CHANNELS,
    FIELD_TOPICS,
    FLAT_TOPICS,
    FORMAT,
    FRAME,
    PATH_MAX_POSES,
    PATH_MESSAGES,
    PATH_MIN_EVERY,
    PLANNER_TOPIC,
    LogError,
    path_steps,
    schema_bytes,
)
from .writer import LogSink, scenario_yaml, write_log, write_run

__all__ = [
    "BLOCK",
    "CHANNELS",
    "FIELD_TOPICS",
    "FLAT_TOPICS",
    "FORMAT",
    "FRAME",
    "PATH_MAX_POSES",
    "PATH_MESSAGES",
    "PATH_MIN_EVERY",
    "PLANNER_TOPIC",
    "LogError",
    "LogSink",
    "LogSource",
    "force_arrow_scale",
    "path_steps",
    "read_log",
    "recorded_planner",
    "scenario_yaml",
    "schema_bytes",
    "summarize_log",
    "write_log",
    "write_run",
]
