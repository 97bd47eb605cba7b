"""Time stepping: one state, a step of named phases, the record and the metrics.

`simulate(scenario, planner)` advances the world with a fixed step dt and returns a `Run`:
the per-step `Record` (row i = the world at t_i = i·dt and the forces acting there) and the
`Metrics`. `simulate_lockstep(scenarios, planner)` advances several episodes together through
the same phases: every array of the `State` has a leading episode dimension (one run is one
episode), episodes that end drop out, and each episode's run equals its own `simulate`.

A step reads as its phases (docs/model.md, "Engine"):

    forces → velocity limits → kinematics → swept events → termination → record

Units: the state is kept in force-law lengths (`planner.length_unit` metres), the units the
planners compute in; `state._setup` converts the scenarios in, `recorder._finish` converts
the record back to scenario units (forces stay in force-law units). Nothing in between
converts.

The modules, each importing only those listed before it (and the stages below the engine):
`lanes` (the episode-axis layout of the arrays), `records` (Record, Metrics, Run),
`state` (per-episode constants and state, set-up), `phases` (the step's phases and the
termination detectors), `metrics` (a run's metrics, from a record or tallied in lockstep),
`recorder` (phase 6, streamed chunks, the record in scenario units), `escape` (local-minimum
escapes in the loop), `run` (`simulate`, `simulate_lockstep`, `lockstep_metrics`).
"""

from .lanes import FloatArray, IntArray
from .metrics import OSCILLATION_ANGLE, MetricsAccumulator, att_dominance, compute_metrics
from .phases import (
    STALL_FORCE,
    Before,
    forces,
    kinematics,
    near_rows,
    swept_goal,
    swept_obstacles,
    termination,
    velocity_limits,
)
from .recorder import CHUNK, record, seen_velocities, world_at
from .records import (
    CHANNEL_FIELDS,
    Ending,
    Metrics,
    Record,
    RecordSink,
    Run,
    RunSource,
    SimulationError,
)
from .run import lockstep_metrics, simulate, simulate_lockstep
from .state import (
    SAFETY,
    STUCK_PROGRESS,
    STUCK_WINDOW_S,
    Accel,
    Episodes,
    State,
    cruise_speed,
    lockstep_key,
    motion_of,
)

__all__ = [
    "CHANNEL_FIELDS", "CHUNK", "OSCILLATION_ANGLE", "SAFETY", "STALL_FORCE", "STUCK_PROGRESS",
    "STUCK_WINDOW_S", "Accel", "Before", "Ending", "Episodes", "FloatArray", "IntArray",
    "Metrics", "MetricsAccumulator", "Record", "RecordSink", "Run", "RunSource",
    "SimulationError", "State", "att_dominance", "compute_metrics", "cruise_speed", "forces",
    "kinematics", "lockstep_key", "lockstep_metrics", "motion_of", "near_rows", "record",
    "seen_velocities", "simulate", "simulate_lockstep", "swept_goal", "swept_obstacles",
    "termination", "velocity_limits", "world_at",
]
