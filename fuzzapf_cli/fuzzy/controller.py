"""The compiled evaluator: a :class:`~fuzzapf_cli.fuzzy.spec.FuzzySystem` turned into arrays once,
evaluated vectorised over any number of points.

Pipeline per batch of k points (definitions in ``docs/model.md``, "Fuzzy systems"):

1. memberships of every input set (:class:`~fuzzapf_cli.fuzzy.membership.Memberships`);
2. rule firing strengths: the rules' antecedents gathered as columns and combined with the
   AND or OR operator (NOT: 1 − μ; an input left out is the operator's identity), times the
   rule weight; rules are kept sorted by their first output's set, so step 3 needs no gather;
3. per Mamdani output: with max aggregation the rules of each output set reduce to one strength
   per set first (exact for min and prod implication); the centroid of a min–max aggregate
   comes from the layer-cake tables (:class:`~fuzzapf_cli.fuzzy.layer_cake.LayerCake`), of a
   prod–sum aggregate from each set's area and moment (it is linear); any other combination
   samples the aggregate at N points and hands it to the defuzzifier;
   per Sugeno output: Σ w z / Σ w (wtaver) or Σ w z (wtsum) over the rules.

Batches run in chunks, so memory stays a few MB whatever the batch size.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from operator import itemgetter
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .defuzzify import DEFUZZIFIERS, Grid, area_moment
from .layer_cake import LayerCake
from .membership import Memberships
from .operators import AGGREGATIONS, S_NORMS, T_NORMS
from .spec import FuzzySystem, FuzzyVariable, fallback_value, rules_data, variable_data

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Batches are evaluated in chunks of this many points (layer-cake path: a few hundred bytes
#: of work arrays per point, so a chunk's stay in the L2 cache beside the tables: lockstep
#: runs measured faster with 1024 than with 4096, with and without the compiled kernel).
_CHUNK = 1024
#: From this many points on, the paper's path computes set strengths as rows (one numpy call
#: per distinct pair of sets, not per rule and point); below, by gathering every rule's.
_ROWS_MIN = 256
#: Dense paths: at most this many aggregate samples (chunk × sets × N) at once, 2 MB of float64.
_DENSE_SAMPLES = 1 << 18


def _memberships(var: FuzzyVariable) -> Memberships:
    return Memberships(var.universe, var.period, [s.shape_params() for s in var.sets])


class _Group:
    """The rules of one connective (AND or OR): per input, the column of each rule in that
    input's membership table, extended with 1 − μ (NOT) and the identity (input left out)."""

    __slots__ = ("cols", "identity", "neg", "norm", "pad", "pos")

    def __init__(self, rows: list[tuple[int, ...]], pos: IntArray, sizes: list[int],
                 norm: Callable[[FloatArray, FloatArray], FloatArray], identity: float) -> None:
        self.pos = pos
        self.norm = norm
        self.identity = identity
        ant = np.array(rows, dtype=np.intp).reshape(len(rows), len(sizes))
        self.cols: list[IntArray | None] = []
        self.neg: list[bool] = []
        self.pad: list[bool] = []
        for i, n in enumerate(sizes):
            a = ant[:, i]
            if (a == 0).all():  # no rule of this group uses input i
                self.cols.append(None)
                self.neg.append(False)
                self.pad.append(False)
                continue
            neg = bool((a < 0).any())
            pad = bool((a == 0).any())
            col = np.where(a > 0, a - 1, np.where(a < 0, n + (-a - 1), n * (1 + neg)))
            self.cols.append(col.astype(np.intp))
            self.neg.append(neg)
            self.pad.append(pad)

    def fire(self, mu: list[FloatArray]) -> FloatArray:
        """(rules, k) firing strengths from the inputs' (sets, k) memberships (one row per
        set: gathering rows copies contiguous memory, several times faster than columns)."""
        out: FloatArray | None = None
        for m, col, neg, pad in zip(mu, self.cols, self.neg, self.pad, strict=True):
            if col is None:
                continue
            if neg or pad:
                parts = [m]
                if neg:
                    parts.append(1.0 - m)
                if pad:
                    parts.append(np.full((1, m.shape[1]), self.identity))
                m = np.concatenate(parts, axis=0)
            g = m[col]
            out = g if out is None else self.norm(out, g)
        if out is None:  # every input left out: the identity
            out = np.full((self.pos.size, mu[0].shape[1]), self.identity)
        return out


class _Output:
    """One output variable: which rules feed it, grouped by set, and how it is defuzzified."""

    __slots__ = (
        "cake",
        "chunk_sets",
        "coef",
        "const",
        "defuzz",
        "fallback",
        "grid",
        "kind",
        "lo_hi",
        "mf",
        "mu_rule",
        "mu_used",
        "n_sets",
        "path",
        "sel",
        "set_am",
        "starts",
        "used",
    )

    def __init__(self, system: FuzzySystem, index: int, rows_sorted: list[tuple[int, ...]],
                 resolution: int) -> None:
        var = system.outputs[index]
        self.n_sets = len(var.sets)
        self.fallback = fallback_value(system, var)
        self.lo_hi = (float(var.universe[0]), float(var.universe[1]))
        cons = np.array([c[index] for c in rows_sorted], dtype=np.intp)
        feeds = np.flatnonzero(cons > 0)
        order = feeds[np.argsort(cons[feeds], kind="stable")]
        # None: every rule, in the given order, feeds this output grouped by set; a slice:
        # the first rules do
        self.sel: IntArray | slice | None = order
        if np.array_equal(order, np.arange(order.size)):
            self.sel = None if order.size == len(rows_sorted) else slice(0, order.size)
        terms = cons[order] - 1
        self.used, starts = np.unique(terms, return_index=True)
        self.starts = starts.astype(np.intp)
        self.kind = system.type
        self.defuzz = system.defuzzification
        self.cake: LayerCake | None = None
        self.chunk_sets = max(1, terms.size)
        if system.type == "sugeno":
            self.mf = None
            self.grid = None
            params = [s.shape_params() for s in var.sets]
            n_in = len(system.inputs)
            coef = np.zeros((self.n_sets, n_in))
            const = np.zeros(self.n_sets)
            for j, (kind, p) in enumerate(params):
                if kind == "constant":
                    const[j] = p[0]
                else:
                    coef[j] = p[:-1]
                    const[j] = p[-1]
            self.coef = coef[self.used].copy() if coef.any() else None
            self.const = const[self.used].copy()
            self.path = "sugeno"
            return
        self.mf = _memberships(var)
        grid = Grid(*self.lo_hi, resolution)
        self.grid = grid
        mu_out = np.ascontiguousarray(self.mf(grid.y).T)  # (m, N)
        self.mu_used = mu_out[self.used].copy()  # unused sets never contribute
        self.mu_rule = mu_out[terms].copy() if system.aggregation != "max" else None
        self.coef = self.const = None
        self.set_am = None
        agg, imp, dfz = system.aggregation, system.implication, system.defuzzification
        if agg == "max":
            self.path = "max"
            self.chunk_sets = max(1, self.used.size)
            if imp == "min" and dfz == "centroid" and self.used.size:
                self.cake = LayerCake.build(self.mu_used, grid.weights)
        elif agg == "sum" and imp == "prod":
            self.path = "sum_prod"
            self.chunk_sets = max(1, self.used.size)
            self.set_am = self.mu_used @ grid.weights  # (u, 2): area and moment of each set
        else:
            self.path = "rules"  # every rule's implied set enters the aggregate

    @property
    def fast(self) -> bool:
        return (self.path == "sugeno" or self.cake is not None
                or (self.path == "sum_prod" and self.defuzz == "centroid"))

    def strengths(self, fire: FloatArray) -> FloatArray:
        """(k, u) strength of each used set from the (rules, k) firing strengths: the max
        (max aggregation) or the sum of its rules' strengths."""
        f = fire if self.sel is None else fire[self.sel]
        if self.path == "max":
            return np.maximum.reduceat(f, self.starts, axis=0).T
        return np.stack(_segment_sums(f, self.starts), axis=1)

    def value(self, fire: FloatArray, x: list[FloatArray], system: FuzzySystem) -> FloatArray:
        """Crisp values (k,) from the (rules, k) firing strengths."""
        k = fire.shape[1]
        if self.used.size == 0:  # no rule concludes on this output
            return np.full(k, self.fallback)
        if self.path == "sugeno":
            return self._sugeno(fire, x)
        if self.path == "rules":
            agg = self._rules_aggregate((fire[self.sel] if self.sel is not None else fire).T,
                                        system)
            return self._finish(*DEFUZZIFIERS[self.defuzz].fn(agg, self.grid))  # type: ignore[misc]
        s = self.strengths(fire)
        assert self.grid is not None
        if self.defuzz == "centroid":
            if self.cake is not None:
                area, moment = self.cake.area_moment(s)
            elif self.set_am is not None:
                area = _ordered_sum(s[:, j] * self.set_am[j, 0] for j in range(s.shape[1]))
                moment = _ordered_sum(s[:, j] * self.set_am[j, 1] for j in range(s.shape[1]))
            else:
                area, moment = area_moment(self._set_aggregate(s, system), self.grid)
            if area.all():  # the usual case; NaN counts as true and propagates
                return moment / area
            out = np.full(area.shape, self.fallback)
            np.divide(moment, area, out=out, where=area != 0.0)
            return out
        return self._finish(*DEFUZZIFIERS[self.defuzz].fn(  # type: ignore[misc]
            self._set_aggregate(s, system), self.grid))

    def _finish(self, out: FloatArray, empty: NDArray[np.bool_]) -> FloatArray:
        if empty.any():
            out = np.where(empty, self.fallback, out)
        return out

    def _set_aggregate(self, s: FloatArray, system: FuzzySystem) -> FloatArray:
        """(k, N) aggregate from per-set strengths (max or sum aggregation)."""
        if self.path == "sum_prod":
            # an explicit sum in set order, not a matmul: the same rounding for any batch size
            # (BLAS picks different kernels), so no point's value depends on its batch
            return _ordered_sum(s[:, j, None] * self.mu_used[j] for j in range(s.shape[1]))
        imp = T_NORMS[system.implication].fn
        return imp(s[:, :, None], self.mu_used).max(axis=1)

    def _rules_aggregate(self, f: FloatArray, system: FuzzySystem) -> FloatArray:
        """(k, N) aggregate over every rule (sum with min implication, probor)."""
        imp = T_NORMS[system.implication].fn(f[:, :, None], self.mu_rule)  # (k, r, N)
        rules = range(imp.shape[1])
        if system.aggregation == "sum":
            return _ordered_sum(imp[:, r] for r in rules)
        # probor over rules: 1 − Π(1 − μ_r), the product in rule order
        keep = 1.0 - imp[:, 0]
        for r in rules[1:]:
            keep = keep * (1.0 - imp[:, r])
        return 1.0 - keep

    def _sugeno(self, fire: FloatArray, x: list[FloatArray]) -> FloatArray:
        w = _segment_sums(fire if self.sel is None else fire[self.sel], self.starts)
        if self.coef is None:
            z = [np.full(w[0].shape, c) for c in self.const]
        else:  # Σ_i a_i x_i + c per term, in input order (not a matmul: see _ordered_sum)
            coef = self.coef
            z = [_ordered_sum(x[i] * coef[j, i] for i in range(coef.shape[1])) + self.const[j]
                 for j in range(coef.shape[0])]
        num = _ordered_sum(wj * zj for wj, zj in zip(w, z, strict=True))
        den = _ordered_sum(w)
        if self.defuzz == "wtaver":
            with np.errstate(invalid="ignore", divide="ignore"):
                out = num / den
        else:
            out = num
        return np.where(den == 0.0, self.fallback, out)


class Controller:
    """A compiled fuzzy system. Build it with :meth:`from_spec`; evaluate with
    :meth:`evaluate`. The spec is kept (as ``spec``) for :meth:`to_dict` and the displays;
    evaluation touches nothing but numpy arrays.
    """

    def __init__(self, spec: Any, resolution: int | None = None) -> None:
        if not isinstance(spec, FuzzySystem):  # e.g. another model with the same fields
            spec = FuzzySystem.model_validate(spec.model_dump(by_alias=True))
        if resolution is None:
            resolution = spec.resolution
        if resolution < 2:
            raise ValueError(f"resolution must be >= 2, got {resolution}")
        self.spec: FuzzySystem = spec
        self.resolution = int(resolution)
        self._mf = tuple(_memberships(v) for v in spec.inputs)
        self._n_in = len(self._mf)
        rows = spec.rule_rows()
        # rules sorted by their first output's set (rules without one last), so that output
        # reads the firing strengths in place
        first = [c[0] if c[0] > 0 else len(spec.outputs[0].sets) + 1 for _, c, _, _ in rows]
        order = np.argsort(first, kind="stable")
        rows = [rows[i] for i in order]
        sizes = [len(v.sets) for v in spec.inputs]
        self._groups: list[_Group] = []
        for conn, norm in (("and", T_NORMS[spec.and_]), ("or", S_NORMS[spec.or_])):
            pos = np.array([i for i, r in enumerate(rows) if r[3] == conn], dtype=np.intp)
            if pos.size:
                self._groups.append(_Group([rows[i][0] for i in pos], pos, sizes, norm.fn,
                                           norm.identity))
        self._n_rules = len(rows)
        w = np.array([r[2] for r in rows], dtype=np.float64)
        self._weights = None if (w == 1.0).all() else w
        self._outputs = tuple(_Output(spec, o, [r[1] for r in rows], self.resolution)
                              for o in range(len(spec.outputs)))
        self._sugeno_linear = any(o.coef is not None for o in self._outputs)
        fast = all(o.fast for o in self._outputs)
        widest = max(o.chunk_sets for o in self._outputs)
        self._chunk = _CHUNK if fast else max(1, _DENSE_SAMPLES // (widest * self.resolution))
        # set by the next line where they apply: the compiled kernel's rules and tables
        self._kernel_plan: tuple[_Plan, LayerCake, float] | None = None
        self._compiled: Joint | None = None
        plain = self._plain_min_max_centroid()
        if plain is None and len(self._outputs) == 1:
            plain = lambda flat: self._run(flat)[0]  # noqa: E731
        self._single = plain
        assert spec.aggregation in AGGREGATIONS
        _freeze(self)

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_spec(cls, spec: Any, resolution: int | None = None) -> Controller:
        """Compile ``spec`` (default resolution: the spec's)."""
        return cls(spec, resolution)

    @property
    def compiles(self) -> bool:
        """Whether the system is of the compiled kernel's kind (two inputs, plain AND = min
        rules, min–max layer-cake centroid: the paper's), so `Joint` takes it and
        ``evaluate(..., compiled=True)`` runs it through the kernel when numba is
        installed."""
        return self._kernel_plan is not None

    # ------------------------------------------------------------------ evaluation

    def evaluate(self, *inputs: ArrayLike, compiled: bool = False) -> FloatArray | np.float64:
        """Crisp outputs for the inputs in order (e.g. ``evaluate(d, theta)``).

        Arrays of equal (or broadcastable) shape give an array of that shape, with a trailing
        axis of one value per output when the system has several; scalars give a numpy float64
        (or a 1-d array of the outputs).

        `compiled`: run through the compiled kernel (`fuzzy.kernel`, with numba installed:
        the ``fast`` extra) where the system is one it covers (`compiles`); the same
        bits either way. For callers that evaluate many times (the planner in lockstep): the
        first such call in a process imports numba and loads the kernel (~0.6 s).
        """
        n = self._n_in
        if len(inputs) != n:
            raise TypeError(f"the system takes {n} inputs ({', '.join(self.input_names)}), "
                            f"got {len(inputs)}")
        if n == 2:  # unrolled: the paper's controllers are called once per planner step
            a = np.asarray(inputs[0], dtype=np.float64)
            b = np.asarray(inputs[1], dtype=np.float64)
            if a.shape != b.shape:
                a, b = np.broadcast_arrays(a, b)
            shape = a.shape
            flat = [a.ravel(), b.ravel()]
        else:
            arrs = [np.asarray(x, dtype=np.float64) for x in inputs]
            shape = arrs[0].shape
            if any(a.shape != shape for a in arrs):
                arrs = list(np.broadcast_arrays(*arrs))
                shape = arrs[0].shape
            flat = [a.ravel() for a in arrs]
        k = flat[0].shape[0]
        step = self._chunk
        if self._single is not None:  # one output: the paper's controllers' path
            run = self._single
            if compiled and self._compiled is not None and self._compiled.ready():
                res = self._compiled(flat)[0]
                return res.reshape(shape) if shape else res[0]
            if k <= step:
                res = run(flat)
            else:
                res = np.empty(k, dtype=np.float64)
                for i in range(0, k, step):
                    j = i + step
                    res[i:j] = run([f[i:j] for f in flat])
            return res.reshape(shape) if shape else res[0]
        n_out = len(self._outputs)
        if k <= step:
            out = self._run(flat)
        else:
            out = np.empty((n_out, k), dtype=np.float64)
            for i in range(0, k, step):
                j = i + step
                out[:, i:j] = self._run([f[i:j] for f in flat])
        both = out.T
        return both.reshape((*shape, n_out)) if shape else both[0]

    def evaluate_named(self, values: Mapping[str, ArrayLike]) -> dict[str, FloatArray]:
        """Outputs by name for inputs by name (every input must be given)."""
        missing = [n for n in self.input_names if n not in values]
        if missing:
            raise KeyError(f"missing inputs: {', '.join(missing)}")
        out = self.evaluate(*(values[n] for n in self.input_names))
        if len(self._outputs) == 1:
            return {self.output_names[0]: np.asarray(out)}
        arr = np.asarray(out)
        return {name: arr[..., i] for i, name in enumerate(self.output_names)}

    def _plain_min_max_centroid(self) -> Callable[[list[FloatArray]], FloatArray] | None:
        """The evaluation of a one-output min–max–centroid system whose rules are plain
        (one connective, every input used, no NOT, weight 1), as one short function: the
        paper's controllers, where a call's fixed cost matters (one call per planner step)."""
        if len(self._outputs) != 1 or len(self._groups) != 1 or self._weights is not None:
            return None
        g, o = self._groups[0], self._outputs[0]
        if any(c is None for c in g.cols) or any(g.neg) or any(g.pad) or o.used.size == 0:
            return None
        if not (o.path == "max" and self.spec.implication == "min"
                and o.defuzz == "centroid"):
            return None
        mfs, cols, norm = self._mf, g.cols, g.norm
        sel, starts, cake, mu_used = o.sel, o.starts, o.cake, o.mu_used
        grid, fallback = o.grid, o.fallback
        assert grid is not None
        reduceat, minimum, divide = np.maximum.reduceat, np.minimum, np.divide

        def strengths(flat: list[FloatArray]) -> FloatArray:
            """(u, k) set strengths: each rule's strength gathered, then max per set."""
            fire = _rows(mfs[0](flat[0]))[cols[0]]
            for mf, x, col in zip(mfs[1:], flat[1:], cols[1:], strict=True):
                fire = norm(fire, _rows(mf(x))[col])
            return reduceat(fire if sel is None else fire[sel], starts, axis=0)

        rule_of = np.arange(cols[0].size) if sel is None else np.arange(cols[0].size)[sel]
        factored = few = compiled = None
        if len(mfs) == 2 and norm in (np.minimum, np.maximum):
            ends = [*starts[1:].tolist(), rule_of.size]
            segments = [[(int(cols[0][r]), int(cols[1][r])) for r in rule_of[a:b]]
                        for a, b in zip(starts.tolist(), ends, strict=True)]
            plan = _factor_plan(segments)
            factored = _factor_rules(plan, norm)
            if norm is np.minimum and cake is not None:
                few = _few_points(plan, cake, fallback)
                self._kernel_plan = (plan, cake, fallback)
                compiled = Joint([self])
        self._compiled = compiled

        def run(flat: list[FloatArray]) -> FloatArray:
            if few is not None and flat[0].shape[0] <= cake.SCALAR_MAX:  # type: ignore[union-attr]
                return few(mfs[0](flat[0]), mfs[1](flat[1]))
            if factored is not None and flat[0].shape[0] >= _ROWS_MIN:
                s = factored(_rows(mfs[0](flat[0])), _rows(mfs[1](flat[1])))
            else:
                s = strengths(flat)
            if cake is not None:
                area, moment = cake.area_moment_rows(s)
            else:
                area, moment = area_moment(minimum(np.stack(s, axis=1)[:, :, None], mu_used)
                                           .max(axis=1), grid)
            if area.all():  # the usual case; NaN counts as true and propagates
                return moment / area
            out = np.full(area.shape, fallback)
            divide(moment, area, out=out, where=area != 0.0)
            return out
        return run

    def _fire(self, flat: list[FloatArray]) -> FloatArray:
        """(rules, k) firing strengths, weighted."""
        mu = [_rows(mf(x)) for mf, x in zip(self._mf, flat, strict=True)]
        if len(self._groups) == 1:
            fire = self._groups[0].fire(mu)
        else:
            fire = np.empty((self._n_rules, flat[0].shape[0]))
            for g in self._groups:
                fire[g.pos] = g.fire(mu)
        if self._weights is not None:
            fire = fire * self._weights[:, None]
        return fire

    def _run(self, flat: list[FloatArray]) -> FloatArray:
        fire = self._fire(flat)
        x = [mf.prepared(v) for mf, v in zip(self._mf, flat, strict=True)] \
            if self._sugeno_linear else flat
        return np.stack([o.value(fire, x, self.spec) for o in self._outputs]) \
            if len(self._outputs) > 1 else self._outputs[0].value(fire, x, self.spec)[None]

    def output_strengths(self, *inputs: ArrayLike, output: int = 0) -> FloatArray:
        """Strength of each set of one output (max or sum over its rules), shape (..., m)."""
        arrs = np.broadcast_arrays(*(np.asarray(x, np.float64) for x in inputs))
        shape = arrs[0].shape
        o = self._outputs[output]
        out = np.zeros((arrs[0].size, o.n_sets), dtype=np.float64)
        if o.used.size:
            fire = self._fire([a.ravel() for a in arrs])
            out[:, o.used] = o.strengths(fire)
        return out.reshape((*shape, o.n_sets))

    def membership(self, var_index: int, x: ArrayLike) -> FloatArray:
        """Memberships of input ``var_index`` at x, shape (..., n_sets).

        Same clipping / wrapping as :meth:`evaluate`; for plots and ``fuzzy show``.
        """
        if not 0 <= var_index < len(self._mf):
            raise IndexError(f"var_index must be in 0..{len(self._mf) - 1}, got {var_index}")
        return _apply(self._mf[var_index], x)

    def output_membership(self, y: ArrayLike, output: int = 0) -> FloatArray:
        """Memberships of a Mamdani output's sets at y, shape (..., m)."""
        mf = self._outputs[output].mf
        if mf is None:
            raise ValueError("a sugeno output has terms, not membership functions")
        return _apply(mf, y)

    # ------------------------------------------------------------------ description

    @property
    def output_samples(self) -> FloatArray:
        """The sampled universe (N points) the first output is defuzzified over."""
        grid = self._outputs[0].grid
        if grid is None:
            raise ValueError("a sugeno output is not sampled")
        return grid.y

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.spec.inputs)

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.spec.outputs)

    @property
    def output_name(self) -> str:
        return self.spec.outputs[0].name

    def to_dict(self) -> dict[str, Any]:
        """Plain-data description (the public contract), enough to rebuild the controller
        (``FuzzySystem.model_validate`` accepts it back).

        Set aliases are not part of the contract and are dropped; rules use the canonical
        set names.
        """
        spec = self.spec
        d: dict[str, Any] = {"inputs": [variable_data(v) for v in spec.inputs]}
        if len(spec.outputs) == 1:
            d["output"] = variable_data(spec.outputs[0])
        else:
            d["outputs"] = [variable_data(v) for v in spec.outputs]
        d.update({
            "rules": rules_data(spec),
            "and": spec.and_,
            "implication": spec.implication,
            "aggregation": spec.aggregation,
            "defuzzification": spec.defuzzification,
            "resolution": self.resolution,
            # beyond the contract: what another library needs to reproduce the numbers
            "type": spec.type,
            "or": spec.or_,
            "centroid_rule": spec.centroid_rule,
            "inputs_outside_universe": spec.inputs_outside_universe,
            "no_rule_fires": spec.no_rule_fires,
        })
        if spec.name is not None:
            d["name"] = spec.name
        return d

    def __repr__(self) -> str:
        ins, outs = ", ".join(self.input_names), ", ".join(self.output_names)
        return f"Controller(({ins}) -> {outs}, resolution={self.resolution})"


class Joint:
    """Controllers of the compiled kernel's kind (`Controller.compiles`: the paper's)
    evaluated together on many points through `fuzzy.kernel`, from numpy's memberships,
    with the same bits as each one's own evaluation.

    `uses` gives, per controller, which of the call's inputs are its two: an input that
    several controllers take (θ, for both of the paper's) has its memberships computed once
    where their variables agree. Per chunk of points: one compiled pass writes every Gaussian
    set's exponent, one numpy ``exp`` takes them all (other shapes: their numpy function),
    then one kernel call per controller. The kernel module, hence numba, is imported on the
    first call of `ready`; without numba, `ready` is False (callers evaluate with numpy)."""

    __slots__ = ("_chunk", "_gauss", "_inputs", "_k", "_n_gauss", "_n_rows", "_others",
                 "_programs")

    def __init__(self, controllers: Sequence[Controller],
                 uses: Sequence[tuple[int, int]] | None = None, chunk: int = _CHUNK) -> None:
        if uses is None:
            uses = [(0, 1)] * len(controllers)
        self._chunk = chunk
        # one block of rows per distinct (input, variable): Gaussian sets first, then others
        blocks: dict[tuple[int, Any], tuple[int, Memberships]] = {}
        for ctl, use in zip(controllers, uses, strict=True):
            if not ctl.compiles:
                raise ValueError(f"{ctl!r} is not of the compiled kernel's kind")
            for i, mf in zip(use, ctl._mf, strict=True):
                blocks.setdefault((i, mf.key), (i, mf))
        where: dict[tuple[int, Any], list[int]] = {}
        gauss: list[tuple[int, float, float]] = []  # (block, mean, coef) per Gaussian row
        for b, (key, (_, mf)) in enumerate(blocks.items()):
            where[key] = [0] * mf.size
            for j, (mean, coef) in sorted(mf.gauss_sets().items()):
                where[key][j] = len(gauss)
                gauss.append((b, mean, coef))
        n_rows = len(gauss)
        self._others = []
        for key, (i, mf) in blocks.items():
            gauss_sets = mf.gauss_sets()
            rest = [j for j in range(mf.size) if j not in gauss_sets]
            if rest:
                for j in rest:
                    where[key][j] = n_rows
                    n_rows += 1
                self._others.append((i, mf, np.array(rest, dtype=np.intp),
                                     np.array([where[key][j] for j in rest], dtype=np.intp)))
        self._n_rows = n_rows
        # the blocks' inputs, prepared (clipped or wrapped) each by its own variable
        self._inputs = [i for i, _ in blocks.values()]
        lo, hi, period = (np.array(c, dtype=np.float64)
                          for c in zip(*(mf.bounds for _, mf in blocks.values()), strict=True))
        inv = np.divide(1.0, period, out=np.zeros_like(period), where=period > 0)
        self._gauss = (lo, hi, period, inv, np.array([g[0] for g in gauss], dtype=np.int64),
                       np.array([g[1] for g in gauss]), np.array([g[2] for g in gauss]))
        self._n_gauss = len(gauss)
        self._programs = []
        for ctl, use in zip(controllers, uses, strict=True):
            plan, cake, fallback = ctl._kernel_plan  # type: ignore[misc]
            rows = [where[(i, mf.key)] for i, mf in zip(use, ctl._mf, strict=True)]
            self._programs.append((*_program(plan, rows), *cake.tables, float(fallback)))
        self._k = len(self._programs)

    @staticmethod
    def ready() -> bool:
        return _kernel() is not None

    def __call__(self, flat: Sequence[FloatArray]) -> list[FloatArray]:
        """Each controller's outputs (k,) for the call's inputs, each (k,)."""
        k = flat[0].shape[0]
        kern = _kernel()
        centroid = kern.min_max_centroid
        # each block's input (`gauss_exponents` prepares them all), stacked once for all
        # chunks
        x = np.array([flat[i] for i in self._inputs], dtype=np.float64)
        outs = np.empty((self._k, k), dtype=np.float64)
        step = self._chunk
        for i in range(0, k, step):
            j = min(i + step, k)
            z = self._rows(x[:, i:j], flat, i, j, kern)
            for c, prog in enumerate(self._programs):
                centroid(z, *prog, outs[c, i:j])
        return list(outs)

    def _rows(self, x: FloatArray, flat: Sequence[FloatArray], i: int, j: int,
              kern: Any) -> FloatArray:
        """(rows, j − i) memberships of the inputs' sets (`__init__`'s layout) at points
        i..j: x holds the blocks' inputs there, flat all the call's inputs."""
        z = np.empty((self._n_rows, j - i), dtype=np.float64)
        if self._n_gauss:
            g = z[:self._n_gauss]
            kern.gauss_exponents(x, *self._gauss, g)
            np.exp(g, out=g)
        for inp, mf, sets, rows in self._others:
            z[rows] = mf(flat[inp][i:j])[:, sets].T
        return z


def _program(plan: _Plan, rows: list[list[int]]) -> tuple[IntArray, ...]:
    """`kernel.min_max_centroid`'s rule arrays for `_factor_plan`'s plan, its inputs' sets at
    the membership rows `rows` (per input, the row of each set)."""
    inner: dict[tuple[int, ...], int] = {}
    inner_rows: list[int] = []
    inner_ptr = [0]
    set_ptr = [0]
    outer: list[int] = []
    inner_of: list[int] = []
    for side, groups in plan:
        for o, ins in groups:
            key = tuple(rows[1 - side][j] for j in ins)
            if key not in inner:
                inner[key] = len(inner)
                inner_rows.extend(key)
                inner_ptr.append(len(inner_rows))
            outer.append(rows[side][o])
            inner_of.append(inner[key])
        set_ptr.append(len(outer))
    nan_rows = sorted({r for rs in rows for r in rs})
    return tuple(np.array(a, dtype=np.int64) for a in (nan_rows, inner_ptr, inner_rows,
                                                        set_ptr, outer, inner_of))


_KERNEL: list[Any] = []  # [the fuzzy.kernel module, or None without numba], once looked up


def _kernel() -> Any:
    if not _KERNEL:
        try:
            from . import kernel
        except ImportError:  # numba not installed: the numpy path
            kernel = None  # type: ignore[assignment]
        _KERNEL.append(kernel)
    return _KERNEL[0]


def _rows(mu: FloatArray) -> FloatArray:
    """(k, n) memberships as (n, k) rows: contiguous, so gathering rules' rows is a copy of
    contiguous memory (several times faster than gathering columns)."""
    return mu.T if mu.shape[0] == 1 else np.ascontiguousarray(mu.T)


def _apply(mf: Memberships, x: ArrayLike) -> FloatArray:
    arr = np.asarray(x, dtype=np.float64)
    out = mf(arr.ravel())
    return out.reshape((*arr.shape, out.shape[1]))


def _freeze(ctl: Controller) -> None:
    """Make the compiled arrays read-only: compiled controllers can then be shared."""
    def walk(obj: Any) -> None:
        names = getattr(type(obj), "__slots__", ()) or vars(obj)
        for name in names:
            value = getattr(obj, name, None)
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            elif isinstance(value, LayerCake | _Output | _Group):
                walk(value)
            elif isinstance(value, list | tuple):
                for v in value:
                    if isinstance(v, np.ndarray):
                        v.setflags(write=False)
                    elif isinstance(v, _Output | _Group | LayerCake):
                        walk(v)
    walk(ctl)


def _ordered_sum(parts: Iterable[FloatArray]) -> FloatArray:
    """Σ parts, left to right. Sums over a small axis (sets, rules, inputs) are written out:
    numpy's sum along an axis switches between pairwise and sequential order with the memory
    layout (e.g. a single point), and a matmul's BLAS kernel with the shape, so either could
    make a point's value depend on how many points are evaluated with it."""
    it = iter(parts)
    total = next(it)
    for p in it:
        total = total + p
    return total


def _segment_sums(f: FloatArray, starts: IntArray) -> list[FloatArray]:
    """Per segment [starts[i], starts[i + 1]) of the rows of f, their sum in row order."""
    ends = [*starts[1:].tolist(), f.shape[0]]
    return [_ordered_sum(f[a:b]) for a, b in zip(starts.tolist(), ends, strict=True)]


_Plan = list[tuple[int, tuple[tuple[int, tuple[int, ...]], ...]]]


def _factor_plan(segments: list[list[tuple[int, int]]]) -> _Plan:
    """Per set: (side, ((outer row, inner rows), ...)) grouping its rules' (i, j) pairs by
    input `side` (the one that takes fewer operations)."""
    plan = []
    for pairs in segments:
        options = []
        for side in (0, 1):
            groups: dict[int, list[int]] = {}
            for pair in pairs:
                groups.setdefault(pair[side], []).append(pair[1 - side])
            cost = sum(len(v) for v in groups.values()) + len(groups)
            options.append((cost, side, tuple((k, tuple(sorted(set(v))))
                                              for k, v in sorted(groups.items()))))
        best = min(options)
        plan.append((best[1], best[2]))
    return plan


def _factor_rules(plan: _Plan, norm: Callable[[FloatArray, FloatArray], FloatArray],
                  ) -> Callable[[FloatArray, FloatArray], list[FloatArray]]:
    """Strength of each set from two inputs' (sets, k) membership rows, for rules given per
    set as (row of input 0, row of input 1) pairs and grouped by `_factor_plan`: max over
    the rules of norm(a_i, b_j), computed as max_i norm(a_i, max_j b_j) (or grouped by j,
    whichever takes fewer calls).

    Exact, bit for bit, for norm min or max: min(a, max(b1, b2)) = max(min(a, b1),
    min(a, b2)) for all reals (they only select), and NaN propagates either way. (Not for
    prod: a membership may be negative, e.g. a dsigmf.)"""
    maximum = np.maximum

    def strengths(a: FloatArray, b: FloatArray) -> list[FloatArray]:
        inputs = (a, b)
        memo: dict[tuple[int, tuple[int, ...]], FloatArray] = {}
        out = []
        for side, groups in plan:
            outer, inner = inputs[side], inputs[1 - side]
            acc = None
            for o, ins in groups:
                m = memo.get((side, ins))
                if m is None:
                    m = inner[ins[0]]
                    for j in ins[1:]:
                        m = maximum(m, inner[j])
                    memo[(side, ins)] = m
                v = norm(outer[o], m)
                acc = v if acc is None else maximum(acc, v)
            assert acc is not None
            out.append(acc)
        return out
    return strengths


def _few_points(plan: _Plan, cake: LayerCake, fallback: float,
                ) -> Callable[[FloatArray, FloatArray], FloatArray]:
    """The paper's path for a few points in Python floats: set strengths max over the rules
    of min(a_i, b_j) (min and max select, so the same values as the rows), the layer cake's
    `point` (the same bits as its vectorised path) and one IEEE division each."""
    # max_i min(a_i, max_j b_j) per set (fewer Python calls), the inner rows read by one
    # itemgetter each (None: a single row)
    plan = [(side, tuple((o, ins[0], itemgetter(*ins) if len(ins) > 1 else None)
                         for o, ins in groups))
            for side, groups in plan]
    point = cake.point

    def evaluate(a: FloatArray, b: FloatArray) -> FloatArray:
        out = []
        for ai, bi in zip(a.tolist(), b.tolist(), strict=True):
            total = sum(ai) + sum(bi)  # memberships are finite unless NaN
            if total != total:
                out.append(math.nan)  # NaN in: NaN out, as the vectorised path
                continue
            both = (ai, bi)
            w = []
            for side, groups in plan:
                outer, inner = both[side], both[1 - side]
                best = -math.inf
                for o, first, rows in groups:
                    v = min(outer[o], inner[first] if rows is None else max(rows(inner)))
                    if v > best:
                        best = v
                w.append(best)
            area, moment = point(w)
            out.append(fallback if area == 0.0 else moment / area)
        return np.array(out, dtype=np.float64)
    return evaluate
