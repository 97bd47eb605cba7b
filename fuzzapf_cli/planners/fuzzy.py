"""The dynamic fuzzy APF (section 3.2): the improved planner with its gains η and K'_v from
two Mamdani controllers, per obstacle and step."""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np

from ..fuzzy import Controller, Joint, shared_evaluators
from .apf import APF_CHANNELS, fuzzy_inputs, reference_direction
from .improved import ImprovedPlanner
from .registry import register


@register("fuzzy")
class FuzzyPlanner(ImprovedPlanner):
    """The improved planner with η from controller 1 (d, θ) and K'_v from controller 2 (ΔV, θ),
    evaluated per obstacle at every step (section 3.2)."""

    channels = tuple(replace(c, label="fuzzy η", trace="mean") if c.name == "eta" else c
                     for c in APF_CHANNELS)
    parameters = (*ImprovedPlanner.parameters, "theta_reference", "fuzzy")
    potential_label = "U_att + ΣU_rep (fuzzy η)"
    colour = "#2c7bb6"

    def __init__(self, cfg) -> None:  # type: ignore[no-untyped-def]
        super().__init__(cfg)
        ctl = shared_evaluators(cfg.fuzzy)  # controllers, or their tables
        self.eta_ctl, self.k_v_ctl = ctl["eta"], ctl["k_v_rep"]

    @property
    def batch_invariant(self) -> bool:
        """Yes: a controller evaluates each point with the same algorithm whatever else is in
        the call, bit for bit (docs/model.md, "Batch invariance"), and the rest of the step
        is the improved planner's elementwise numpy."""
        return True

    def gains(self, d, theta, dv):  # type: ignore[no-untyped-def]
        return self.eta_ctl.evaluate(d, theta), self.k_v_ctl.evaluate(dv, theta)

    def active_gains(self, w, rho, active):  # type: ignore[no-untyped-def]
        """Gains only where `active`; 0 elsewhere, where every repulsive term is 0 whatever
        the gain. η only inside ρ0 (the distance laws vanish beyond it even when the velocity
        term of eq (10) makes every obstacle active). Where computed they equal `gains` bit
        for bit (a controller's output for a point does not depend on its batch, nor on
        whether the compiled kernel evaluates it).

        Many episodes in lockstep (a leading episode axis) ask for the compiled kernel
        (`Controller.evaluate(..., compiled=True)`: numba, when installed); one episode, as
        `fuzzapf run` simulates, never imports numba."""
        h = reference_direction(w, self.cfg.theta_reference)
        d, theta, dv = fuzzy_inputs(w, rho * self.cfg.length_unit, h)
        near = active & (rho < w.rho0)
        many = w.x.ndim > 1
        if many:
            joint = _joint(self.eta_ctl, self.k_v_ctl)
            if joint is not None and joint.ready():
                both = near.all() or np.array_equal(near, active)  # one point set for both
                if both:
                    return _joint_where(joint, active, (d, theta, dv))
        return (self._where(self.eta_ctl, near, d, theta, many),
                self._where(self.k_v_ctl, active, dv, theta, many))

    @staticmethod
    def _where(ctl, mask, x1, x2, many):  # type: ignore[no-untyped-def]
        """The controller's output where `mask`, 0 elsewhere (everywhere: one call, no
        gather)."""
        if mask.all():
            return np.asarray(ctl.evaluate(x1, x2, compiled=many), dtype=np.float64)
        out = np.zeros_like(x1)
        if mask.any():
            out[mask] = ctl.evaluate(x1[mask], x2[mask], compiled=many)
        return out


@lru_cache(maxsize=8)
def _joint(eta: object, k_v: object) -> Joint | None:
    """Both controllers through the compiled kernel in one call, θ's memberships computed
    once (η takes (d, θ), K'_v (ΔV, θ)); None where either is not of the kernel's kind (e.g.
    a lookup table)."""
    ctls = (eta, k_v)
    if not all(isinstance(c, Controller) and c.compiles for c in ctls):
        return None
    return Joint(ctls, uses=((0, 1), (2, 1)))  # type: ignore[arg-type]


def _joint_where(joint: Joint, mask: np.ndarray, inputs: tuple[np.ndarray, ...],
                 ) -> tuple[np.ndarray, np.ndarray]:
    """`FuzzyPlanner._where` for both controllers of `joint` with one mask."""
    if mask.all():
        outs = joint([x.ravel() for x in inputs])
        return outs[0].reshape(mask.shape), outs[1].reshape(mask.shape)
    res = (np.zeros(mask.shape), np.zeros(mask.shape))
    if mask.any():
        for r, o in zip(res, joint([x[mask] for x in inputs]), strict=True):
            r[mask] = o
    return res
