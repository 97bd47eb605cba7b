"""Local-minimum escapes in the loop (`fuzzapf_cli.escapes`, docs/model.md "Escapes"): a
`stuck` ending handed to the strategy (phase 5b) and the strategy's steering (phase 1b)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from functools import partial

import numpy as np
from numpy.typing import NDArray

from ..escapes import MAX_ENGAGEMENTS, Escape, Sweep, make_escape
from ..planners import Planner
from ..scenario import Scenario
from .lanes import FloatArray, IntArray
from .phases import _Detectors
from .records import Ending
from .state import Episodes, State


class _EscapeState:
    """Local-minimum escapes (`fuzzapf_cli.escapes`, docs/model.md "Escapes") of the episodes
    of one run: the strategy (the planner's PLANNER+STRATEGY name, else `planner.escape`),
    the engagement in force per episode and how many each has had."""

    def __init__(self, planner: Planner, scenarios: Sequence[Scenario]) -> None:
        name = getattr(planner, "escape", None) or scenarios[0].planner.escape
        self.name = None if name == "none" else name
        self.seeds = [s.sim.seed for s in scenarios]
        self.active: dict[int, Escape] = {}  # episode -> its engagement in force
        self.count: dict[int, int] = {}

    def commanded(self, commanded: bool, live: IntArray) -> bool | NDArray[np.bool_]:
        """Which rows' resultant is a velocity the planner commands (`commanded`, the
        planner's kind) for phase 2: not an escaping episode's, which is the strategy's
        direction; per row (E,) when only some of a batch escape."""
        if not commanded or not self.active:
            return commanded
        return ~np.isin(live, list(self.active))

    def _row(self, live: IntArray, e: int) -> int:
        return int(np.flatnonzero(live == e)[0])

    def _view(self, eps: Episodes, s: State, clear: tuple[FloatArray, FloatArray], row: int
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """One escaping episode's inputs; `clear` is the world's clearance, computed once
        per phase for every escaping episode."""
        rho, n_hat = clear
        rho0 = eps.rho0
        if eps.one is None:
            rho, n_hat, rho0 = rho[row], n_hat[row], rho0[row]
        else:
            rho0 = eps.one[2]
        return s.x[row], s.goal[row], rho, n_hat, rho0

    def hand_over(self, eps: Episodes, s: State, det: _Detectors, live: IntArray,
                  ended: dict[int, Ending], step: int) -> None:
        """Phase 5b: a `stuck` ending becomes an engagement while the episode has some left;
        an engagement ends when progress resumes (the robot closer to the goal than ever)."""
        for e in list(self.active):
            row = self._row(live, e)
            if det.best_step[row] == step:
                del self.active[e]
        clear = None
        for row, (outcome, reason, _) in list(ended.items()):
            e = int(live[row])
            if outcome != "stuck":
                continue
            if e in self.active and reason.startswith("forces cancel"):
                del ended[row]  # the strategy is moving the robot out of the balance
                continue
            n = self.count.get(e, 0)
            if n >= MAX_ENGAGEMENTS:
                continue
            del ended[row]
            self.count[e] = n + 1
            esc = make_escape(self.name, self.seeds[e], n)  # type: ignore[arg-type]
            if clear is None:
                clear = s.world.clearance()  # type: ignore[union-attr]
            # an engagement in force that made no progress for a window: the new one may
            # continue it (wall_follow keeps its side)
            esc.start(*self._view(eps, s, clear, row), previous=self.active.get(e))
            self.active[e] = esc
            det.best_step[row] = step  # a fresh window from here
        det.stuck_due = int((det.best_step + eps.window).min())

    def _sweep(self, eps: Episodes, s: State, row: int) -> Sweep:
        """The escape guard's view of one episode's next step: displacements (m, 2) of the
        robot -> the smallest ρ per obstacle along each (m, k), the obstacles moving as
        they will in the step (the swept check of phase 4a)."""
        if eps.one is not None:
            shape, radius = eps.one[1], eps.one[3]
        else:
            shape, radius = eps.shape.take_episodes(row), float(eps.robot_radius[row])
        rel, obs_step = s.x[row] - s.obs[row], s.obs_step[row]

        def sweep(disp: FloatArray) -> FloatArray:
            m = len(disp)
            gap, _ = shape.swept_gap(np.broadcast_to(rel, (m, *rel.shape)),
                                     disp[:, None, :] - obs_step, radius)
            return gap

        return sweep

    def steer(self, planner: Planner, eps: Episodes, s: State, live: IntArray,
              total: FloatArray) -> FloatArray:
        """Phase 1b: each escaping episode's direction replaces its resultant (the record
        keeps the planner's); a strategy that hands back leaves the resultant."""
        total = total.copy()
        clear = s.world.clearance()  # type: ignore[union-attr]
        for e, esc in list(self.active.items()):
            row = self._row(live, e)
            x, goal, rho, n_hat, rho0 = self._view(eps, s, clear, row)

            def toward(g: FloatArray, row: int = row) -> FloatArray:
                w = s.world
                if eps.one is not None:
                    return planner.resultant(replace(w, goal=g))[0]  # type: ignore[arg-type]
                goals = s.goal.copy()
                goals[row] = g
                return planner.resultant(replace(w, goal=goals))[0][row]  # type: ignore[arg-type]

            # the guard checks the step the kinematic model will make of each direction
            d = esc.steer(x, goal, rho, n_hat, rho0, toward, self._sweep(eps, s, row),
                          partial(eps.drive.displacement, row, v=s.v, dt=eps.dt))
            if d is None:
                del self.active[e]
            elif eps.one is not None:  # one episode: the resultant has no episode axis
                total = d
            else:
                total[row] = d
        return total
