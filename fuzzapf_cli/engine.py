"""Time stepping: kinematics, moving bodies, termination and metrics.

`simulate(scenario, planner)` advances the world with a fixed step dt and returns a `Run`:
the per-step `Record` (numpy arrays, row i = the world at t_i and the forces acting there)
and the `Metrics`. Motion model and detectors are described in docs/model.md ("Engine").
Scenario lengths are in scenario units; the force laws work in `planner.length_unit` (metres
per force-law length unit); records keep scenario units for positions and velocities and the
force-law units for forces.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np
from numpy.typing import NDArray

from .planners import BasePlanner, World, make_planner
from .scenario import Scenario

FloatArray = NDArray[np.float64]

OSCILLATION_ANGLE = math.pi / 2  # a heading change above this counts as one reversal
STUCK_WINDOW_S = 60.0  # no progress toward the goal for this long means stuck
STUCK_PROGRESS = 0.25  # ... where progress is getting this fraction of a step closer
STALL_FORCE = 1e-3  # |F_total| below this fraction of |F_att| away from the goal: stuck


@dataclass
class Record:
    """Per-step arrays; row i is time t_i = i·dt. k = number of obstacles.

    Positions/velocities in scenario units (units/s); forces and gains as the planner
    computes them (metres-based, docs/model.md); d in metres, theta in radians.
    """

    t: FloatArray  # (N,)
    robot: FloatArray  # (N, 2)
    robot_vel: FloatArray  # (N, 2)
    goal: FloatArray  # (N, 2)
    goal_vel: FloatArray  # (N, 2)
    obstacles: FloatArray  # (N, k, 2)
    obstacle_vel: FloatArray  # (N, k, 2)
    f_att: FloatArray  # (N, 2)
    f_rep: FloatArray  # (N, k, 2)
    f_total: FloatArray  # (N, 2)
    eta: FloatArray  # (N, k)
    k_v_rep: FloatArray  # (N, k)
    d: FloatArray  # (N, k)
    theta: FloatArray  # (N, k)
    dv: FloatArray  # (N, k)
    clearance: FloatArray  # (N, k) surface-to-surface distance, scenario units

    FIELDS = (
        "t", "robot", "robot_vel", "goal", "goal_vel", "obstacles", "obstacle_vel", "f_att",
        "f_rep", "f_total", "eta", "k_v_rep", "d", "theta", "dv", "clearance",
    )

    def __len__(self) -> int:
        return len(self.t)

    def arrays(self) -> dict[str, FloatArray]:
        return {name: getattr(self, name) for name in self.FIELDS}


@dataclass
class Metrics:
    outcome: str
    steps: int
    sim_time: float
    path_length: float
    min_clearance: float | None
    collisions: int
    oscillations: int
    time_to_goal: float | None
    mean_force: float
    heading_smoothness: float
    reason: str = ""

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


@dataclass
class Run:
    scenario: Scenario
    planner: str
    record: Record
    metrics: Metrics
    extra: dict[str, object] = field(default_factory=dict)


def cruise_speed(scn: Scenario) -> float:
    """The robot's speed (units/s): `robot.speed`, else |velocity|, else max_speed, capped."""
    r = scn.robot
    s = r.speed or math.hypot(*r.velocity) or r.max_speed or 1.0
    return min(s, r.max_speed) if r.max_speed else s


class _Velocities:
    """Piecewise-constant obstacle velocities: one vectorized update per schedule change."""

    def __init__(self, scn: Scenario) -> None:
        self.base = np.array([o.velocity for o in scn.obstacles], dtype=float).reshape(-1, 2)
        events = sorted(
            (e.t, i, e.velocity)
            for i, o in enumerate(scn.obstacles)
            for e in o.velocity_schedule
        )
        self.times = [e[0] for e in events]
        self.who = [e[1] for e in events]
        self.vel = [e[2] for e in events]
        self.next = 0

    def at(self, t: float, current: FloatArray) -> FloatArray:
        """Velocities in force at time t (applying any changes up to t)."""
        # A change at t_c takes effect at the first step with t >= t_c (half-step tolerance).
        while self.next < len(self.times) and self.times[self.next] <= t + 1e-9:
            current[self.who[self.next]] = self.vel[self.next]
            self.next += 1
        return current


def simulate(
    scn: Scenario,
    planner: BasePlanner | str | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> Run:
    """Simulate `scn` with `planner` (an instance, a registered name, or the scenario's own)."""
    if not isinstance(planner, BasePlanner):
        planner = make_planner(scn.planner, planner)
    m = scn.units.meters_per_unit / scn.planner.length_unit  # scenario units -> force units
    dt, max_steps = scn.sim.dt, scn.sim.max_steps
    k = len(scn.obstacles)
    speed = cruise_speed(scn)
    max_accel = scn.robot.max_accel
    tol = scn.goal.tolerance

    x = np.array(scn.robot.start, dtype=float)
    v = np.array(scn.robot.velocity, dtype=float)
    v0 = math.hypot(v[0], v[1])
    if scn.robot.max_speed is not None and v0 > scn.robot.max_speed:
        v *= scn.robot.max_speed / v0  # the limit holds from the first instant
    goal = np.array(scn.goal.position, dtype=float)
    v_goal = np.array(scn.goal.velocity, dtype=float)
    obs = np.array([o.position for o in scn.obstacles], dtype=float).reshape(k, 2)
    vel_sched = _Velocities(scn)
    obs_vel = vel_sched.at(0.0, vel_sched.base.copy())
    obs_r = np.array([o.radius for o in scn.obstacles], dtype=float)
    rho0_m = np.array([o.influence for o in scn.obstacles], dtype=float) * m
    obs_r_m = obs_r * m
    robot_r = scn.robot.radius

    n_rows = max_steps + 1
    rec = {
        "t": np.empty(n_rows), "robot": np.empty((n_rows, 2)), "robot_vel": np.empty((n_rows, 2)),
        "goal": np.empty((n_rows, 2)), "goal_vel": np.empty((n_rows, 2)),
        "obstacles": np.empty((n_rows, k, 2)), "obstacle_vel": np.empty((n_rows, k, 2)),
        "f_att": np.empty((n_rows, 2)), "f_rep": np.empty((n_rows, k, 2)),
        "f_total": np.empty((n_rows, 2)), "eta": np.empty((n_rows, k)),
        "k_v_rep": np.empty((n_rows, k)), "d": np.empty((n_rows, k)),
        "theta": np.empty((n_rows, k)), "dv": np.empty((n_rows, k)),
        "clearance": np.empty((n_rows, k)),
    }

    window = max(1, math.ceil(STUCK_WINDOW_S / dt))
    best = math.hypot(*(goal - x))
    best_step = 0
    outcome, reason = "timeout", f"max_steps = {max_steps} elapsed"
    step = 0
    while True:
        t = step * dt
        world = World(x * m, v * m, goal * m, v_goal * m, obs * m, obs_vel * m, obs_r_m,
                      rho0_m, robot_r * m)
        f = planner.forces(world)
        clearance = f.rho / m
        for name, value in (
            ("t", t), ("robot", x), ("robot_vel", v), ("goal", goal), ("goal_vel", v_goal),
            ("obstacles", obs), ("obstacle_vel", obs_vel), ("f_att", f.att), ("f_rep", f.rep),
            ("f_total", f.total), ("eta", f.eta), ("k_v_rep", f.k_v_rep), ("d", f.d),
            ("theta", f.theta), ("dv", f.dv), ("clearance", clearance),
        ):
            rec[name][step] = value
        if progress is not None:
            progress(step, max_steps)

        dist = math.hypot(goal[0] - x[0], goal[1] - x[1])
        if dist <= tol:
            outcome, reason = "reached", f"within {tol:g} of the goal at t = {t:g} s"
            break
        if k and clearance.min() <= 0.0:
            i = int(clearance.argmin())
            outcome, reason = "collision", f"touched obstacles[{i}] at t = {t:g} s"
            break
        if step >= max_steps:
            break
        if dist < best - STUCK_PROGRESS * speed * dt:
            best, best_step = dist, step
        elif step - best_step >= window:
            outcome = "stuck"
            reason = (f"no progress toward the goal for {window * dt:g} s "
                      f"(closest {best:.3g} units, at t = {best_step * dt:g} s)")
            break
        f_mag = math.hypot(f.total[0], f.total[1])
        if f_mag <= STALL_FORCE * math.hypot(f.att[0], f.att[1]):
            outcome, reason = "stuck", f"forces cancel (|F| = {f_mag:.3g}) at t = {t:g} s"
            break

        # Kinematics: move along the resultant at the cruise speed (docs/model.md).
        v_des = f.total * (speed / f_mag) if f_mag > 0.0 else np.zeros(2)
        if max_accel is not None:
            dv_ = v_des - v
            dv_norm = math.hypot(dv_[0], dv_[1])
            limit = max_accel * dt
            if dv_norm > limit:
                v_des = v + dv_ * (limit / dv_norm)
            v_norm = math.hypot(v_des[0], v_des[1])
            if scn.robot.max_speed is not None and v_norm > scn.robot.max_speed:
                v_des = v_des * (scn.robot.max_speed / v_norm)
        v = v_des
        x = x + v * dt
        goal = goal + v_goal * dt
        obs = obs + obs_vel * dt
        step += 1
        obs_vel = vel_sched.at(step * dt, obs_vel.copy())

    n = step + 1
    record = Record(**{name: arr[:n].copy() for name, arr in rec.items()})
    return Run(scn, planner.name, record, compute_metrics(record, outcome, reason, dt))


def compute_metrics(rec: Record, outcome: str, reason: str, dt: float) -> Metrics:
    """Whole-run metrics from a record (docs/model.md, "Metrics")."""
    steps = len(rec) - 1
    seg = np.diff(rec.robot, axis=0)
    path_length = float(np.hypot(seg[:, 0], seg[:, 1]).sum())
    min_clear = float(rec.clearance.min()) if rec.clearance.size else None
    moving = np.hypot(seg[:, 0], seg[:, 1]) > 0
    hdg = np.arctan2(seg[moving, 1], seg[moving, 0])
    dh = np.abs((np.diff(hdg) + math.pi) % (2 * math.pi) - math.pi)
    fmag = np.hypot(rec.f_total[:, 0], rec.f_total[:, 1])
    return Metrics(
        outcome=outcome,
        steps=steps,
        sim_time=steps * dt,
        path_length=path_length,
        min_clearance=min_clear,
        collisions=int(outcome == "collision"),
        oscillations=int((dh > OSCILLATION_ANGLE).sum()),
        time_to_goal=steps * dt if outcome == "reached" else None,
        mean_force=float(fmag.mean()),
        heading_smoothness=float(dh.sum()),
        reason=reason,
    )
