"""Fast exact Mamdani inference for one or many rule bases (pure numpy; the controllers
that run it are `controllers.engine`).

Inference as in docs/model.md ("Fuzzy controller"): singleton inputs (readings clipped to
[0, 1023] as scikit-fuzzy does), AND = min, Mamdani min implication, max aggregation,
centroid of the aggregate; a wheel whose rules all have firing strength 0 gets 0.

The centroid is computed exactly, never on a grid. The aggregate of an output is
A(x) = max_u min(cut_u, mu_u(x)) over its four terms u, where cut_u is the largest firing
strength of the rules that conclude u. Two methods:

* "partition" (every decoded genome): with eq. (4) terms only neighbouring terms overlap,
  so A = sum_u g_u - sum_j min(g_j, g_j+1) with g_u = min(cut_u, mu_u), and each piece
  has a closed-form area and first moment (polynomials in the cut levels).
* "general" (any triangles): by the max-min identity
  max_u g_u = sum over non-empty term subsets S of (-1)^(|S|+1) min_{u in S} g_u, and
  min_{u in S} g_u = min(c_S, m_S) with c_S = min_{u in S} cut_u and m_S = min_{u in S}
  mu_u, a fixed concave function. By the layer-cake formula its area is the integral over
  levels 0 <= l < c_S of the width of {m_S > l}, an interval whose ends are piecewise
  linear in l with fixed breakpoints; the first moment integrates (R^2 - L^2) / 2. Both
  are tabulated per subset at construction, so a call looks up c_S and adds one partial
  segment in closed form. Working in levels, not in x, keeps tiny cut levels exact (a
  cut of 1e-60 still has a full-width base), where sampling the aggregate at points
  would collapse an edge of width 1e-60 onto its corner.

No scikit-fuzzy object is created here; ``controllers.skfuzzy_system`` is the oracle.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .engine_kernel import infer_partition
from .rulebase import (
    INPUT_UNIVERSE,
    N_INPUTS,
    N_OUTPUTS,
    N_TERMS,
    OUTPUT_UNIVERSE,
    RuleBase,
)

_UNUSED = N_TERMS  # gather column holding 1.0: the input is not in the condition
_PADDING = N_TERMS + 1  # gather column holding 0.0: a padding rule that never fires
_COLS = N_TERMS + 2
METHODS = ("auto", "partition", "general")


def _edge_params(terms: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, ...]:
    """(a, 1 / rise width, c, 1 / fall width) per term; shoulders get far-away corners.

    terms: (3, ...), corner axis first. A shoulder gets a virtual corner 2 universe
    widths outside, so that its edge is >= 2 over the whole universe and vanishes in
    min(rise, fall, 1). Reciprocals: a multiply is several times cheaper than a divide
    and costs at most one rounding (~1e-16) against eq. (3).
    """
    a, b, c = terms
    span = hi - lo
    left_sh, right_sh = a == b, b == c
    a_eff = np.where(left_sh, lo - 2 * span, a)
    c_eff = np.where(right_sh, hi + 2 * span, c)
    w_rise = np.where(left_sh, span, b - a)
    w_fall = np.where(right_sh, span, c - b)
    return a_eff, 1.0 / w_rise, c_eff, 1.0 / w_fall


_SUBSETS = np.array([[(k >> u) & 1 for u in range(N_TERMS)] for k in range(1, 2**N_TERMS)],
                    dtype=bool)  # (15, 4): the non-empty subsets of an output's terms
_SIGNS = np.where(_SUBSETS.sum(axis=1) % 2 == 1, 1.0, -1.0)


def _level_tables(terms: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Per-subset tables of one output's terms (4, 3): shape (7, 15, K).

    Rows: level l_k, left end L_S(l_k) and right end R_S(l_k) of {m_S > l}, their
    slopes on [l_k, l_k+1], and the area and first moment of min(l_k, m_S).
    """
    a, b, c = terms.T
    left_sh, right_sh = a == b, b == c
    # {mu_u > l} = (l0 + l * ls, r0 + l * rs) for 0 <= l < 1 (shoulders reach the edge)
    l0, ls = np.where(left_sh, lo, a), np.where(left_sh, 0.0, b - a)
    r0, rs = np.where(right_sh, hi, c), np.where(right_sh, 0.0, b - c)
    q0, qs = np.concatenate([l0, r0]), np.concatenate([ls, rs])
    levels = [0.0, 1.0]
    for i in range(len(q0)):
        for j in range(i + 1, len(q0)):
            if qs[i] != qs[j]:
                lev = (q0[j] - q0[i]) / (qs[i] - qs[j])
                if 0.0 < lev < 1.0:
                    levels.append(lev)
    lev = np.unique(levels)
    big = 4 * (hi - lo)  # stands for +-infinity: no term of the subset bounds that side
    ends_l = np.where(_SUBSETS[:, :, None], (l0[:, None] + lev * ls[:, None])[None], -big)
    ends_r = np.where(_SUBSETS[:, :, None], (r0[:, None] + lev * rs[:, None])[None], big)
    left, right = ends_l.max(axis=1), ends_r.min(axis=1)  # (15, K)
    dl = np.diff(lev)
    slope_l = np.append(np.diff(left, axis=1) / dl, np.zeros((15, 1)), axis=1)
    slope_r = np.append(np.diff(right, axis=1) / dl, np.zeros((15, 1)), axis=1)

    def moment_density(lft: np.ndarray, rgt: np.ndarray) -> np.ndarray:
        return np.where(rgt > lft, 0.5 * (rgt - lft) * (rgt + lft), 0.0)

    width = np.maximum(right - left, 0.0)
    seg_area = 0.5 * dl * (width[:, :-1] + width[:, 1:])  # linear on each segment
    g = moment_density(left, right)
    gm = moment_density(0.5 * (left[:, :-1] + left[:, 1:]), 0.5 * (right[:, :-1] + right[:, 1:]))
    seg_moment = dl / 6 * (g[:, :-1] + 4 * gm + g[:, 1:])  # Simpson: exact for quadratics
    zero = np.zeros((15, 1))
    area = np.concatenate([zero, np.cumsum(seg_area, axis=1)], axis=1)
    moment = np.concatenate([zero, np.cumsum(seg_moment, axis=1)], axis=1)
    return np.stack([np.broadcast_to(lev, left.shape), left, right, slope_l, slope_r, area,
                     moment])


class Inference:
    """Arrays for N rule bases and the inference on them.

    The rule base / reading index is the LAST axis of every array (M readings, n rule
    bases, n == M or n == 1 for one rule base broadcast over M readings), so that the
    reductions over inputs, rules and terms run over leading axes, which numpy does as
    fast element-wise passes. A membership buffer is reused between calls, so one
    engine must not be called from two threads at once.
    """

    def __init__(self, rulebases: Sequence[RuleBase], method: str = "auto") -> None:
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        rbs = list(rulebases)
        for rb in rbs:
            if not isinstance(rb, RuleBase):
                raise TypeError(f"expected RuleBase, got {type(rb).__name__}")
        n = len(rbs)
        self.n = n
        self.n_rules = np.array([rb.n_rules for rb in rbs], dtype=np.intp)
        self.r_max = int(self.n_rules.max(initial=0))
        r = max(self.r_max, 1)  # at least one (padding) rule keeps every reduction defined
        partition = all(rb.outputs_are_partition() for rb in rbs)
        if method == "auto":
            method = "partition" if partition else "general"
        elif method == "partition" and not partition:
            raise ValueError("method 'partition' needs eq. (4) output terms in every rule base")
        self.method = method

        inp = np.stack([rb.input_terms for rb in rbs], axis=-1) if n else np.zeros((8, 4, 3, 0))
        inp = np.moveaxis(inp, 2, 0)  # (3, 8, 4, n): corner, input, term, rule base
        a, sr, c, sf = _edge_params(inp, *INPUT_UNIVERSE)
        # rise and fall of all terms in one pass: (x - corner) * slope, (8, 8, n)
        self.in_corner = np.concatenate([a, c], axis=1)
        self.in_slope = np.concatenate([sr, -sf], axis=1)

        term = np.full((N_INPUTS, r, n), _UNUSED, dtype=np.intp)
        onehot = np.zeros((r, N_TERMS * N_OUTPUTS, n))  # column u * 2 + o
        for k, rb in enumerate(rbs):
            for j, rule in enumerate(rb.rules):
                for i, t in rule.conditions:
                    term[i, j, k] = t
                for o, t in enumerate(rule.outputs):
                    onehot[j, t * N_OUTPUTS + o, k] = 1.0
            term[0, rb.n_rules:, k] = _PADDING
        self.term = term
        # flat index into the (8, 6, n) membership buffer of a population call
        self.flat_idx = (np.arange(N_INPUTS)[:, None, None] * _COLS * n + term * n
                         + np.arange(n)[None, None, :])
        self.onehot = onehot
        self._buf: np.ndarray | None = None
        self._robot_major: tuple | None = None  # what infer_compiled passes the kernel

        out = np.stack([rb.output_terms for rb in rbs], axis=-1) if n else np.zeros((2, 4, 3, 0))
        out = np.moveaxis(out, (2, 1), (0, 1))  # (3, 4, 2, n): corner, term, output, rb
        if method == "partition":
            self._init_partition(out)
        else:
            self._init_general(rbs)

    def _init_partition(self, out: np.ndarray) -> None:
        a, b, c = out  # (4, 2, n)
        hr, hf, width = b - a, c - b, c - a
        k1, k2, k3 = hr * a + hf * b, hr * hr, hf * hf
        start, h = b[:3], b[1:] - b[:3]  # the intervals between neighbouring peaks
        # area and first moment are linear in the features y, y^2, y^3 (per term) and
        # ov = m - m^2 (per neighbour pair), see _partition_integrals
        n = a.shape[-1]
        coef = np.zeros((2, 15, N_OUTPUTS, n))
        coef[0, 0:4], coef[0, 4:8] = width, -0.5 * width
        coef[1, 0:4] = k1 + 0.5 * (k2 + k3)
        coef[1, 4:8] = -0.5 * (k1 + k3)
        coef[1, 8:12] = (k3 - k2) / 6
        coef[0, 12:15] = -h
        coef[1, 12:15] = -(start + 0.5 * h) * h
        self.coef = coef

    def _init_general(self, rbs: Sequence[RuleBase]) -> None:
        tables = [[_level_tables(rb.output_terms[o], *OUTPUT_UNIVERSE) for o in range(N_OUTPUTS)]
                  for rb in rbs]
        k = max((t.shape[-1] for per in tables for t in per), default=2)
        lv = np.empty((7, 15, k, N_OUTPUTS, self.n))  # rows as in _level_tables
        for i, per in enumerate(tables):
            for o, t in enumerate(per):
                # pad by repeating level 1: zero-length segments with the final totals
                lv[:, :, :, o, i] = np.concatenate(
                    [t, np.repeat(t[:, :, -1:], k - t.shape[-1], axis=2)], axis=2)
                lv[3:5, :, t.shape[-1] - 1:, o, i] = 0.0
        self.lv = lv

    # -- inference ------------------------------------------------------------------

    def infer_compiled(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(commands (n, 2), firing strengths (n, r_max)) for readings x (n, 8) of the n
        rule bases, by `controllers.engine_kernel` (partition method): the numbers of
        firing, cuts and defuzz."""
        if self._robot_major is None:  # built once: one robot's numbers contiguous
            self._robot_major = (*(np.ascontiguousarray(np.moveaxis(a, -1, 0)) for a in (
                self.in_corner, self.in_slope, self.term, self.onehot, self.coef)),
                *INPUT_UNIVERSE)
        v, w = np.empty((self.n, N_OUTPUTS)), np.empty((self.term.shape[1], self.n))
        infer_partition(np.ascontiguousarray(x), *self._robot_major, v, w)
        return v, w[: self.r_max].T

    def firing(self, x: np.ndarray, broadcast: bool) -> np.ndarray:
        """Firing strengths (r, M) for readings x (M, 8); broadcast: one rule base, M rows."""
        m = x.shape[0]
        xt = np.minimum(np.maximum(x.T, INPUT_UNIVERSE[0]), INPUT_UNIVERSE[1])[:, None, :]
        buf = self._buf
        if buf is None or buf.shape[2] != m:
            buf = np.empty((N_INPUTS, _COLS, m))
            buf[:, _UNUSED] = 1.0
            buf[:, _PADDING] = 0.0
            self._buf = buf
        edges = (xt - self.in_corner) * self.in_slope  # (8, 8, M): rises, then falls
        np.minimum(edges[:, :N_TERMS], edges[:, N_TERMS:], out=buf[:, :N_TERMS])
        if broadcast:
            g = buf[np.arange(N_INPUTS)[:, None], self.term[:, :, 0]]  # (8, r, M)
        else:
            g = np.take(buf, self.flat_idx)  # (8, r, n)
        w = g.min(axis=0)
        # clipping after the AND equals clipping each membership (clip is monotone)
        np.maximum(w, 0.0, out=w)
        return np.minimum(w, 1.0, out=w)

    def cuts(self, w: np.ndarray) -> np.ndarray:
        """Cut level of every output term, (4, 2, M), from firing strengths w (r, M)."""
        c = (w[:, None, :] * self.onehot).max(axis=0)  # onehot (r, 8, n|1)
        return c.reshape(N_TERMS, N_OUTPUTS, w.shape[1])

    def defuzz(self, cut: np.ndarray) -> np.ndarray:
        """Centroids (M, 2) of the aggregates cut by cut (4, 2, M); 0 where nothing fires."""
        if self.method == "partition":
            area, moment = self._partition_integrals(cut)
        else:
            area, moment = self._general_integrals(cut)
        v = np.divide(moment, area, out=np.zeros_like(area), where=area > 0)
        return v.T

    def _partition_integrals(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # With u the position in an edge's x-range scaled to [0, 1]:
        #   int min(y, u) du = int min(y, 1 - u) du = y - y^2/2      (area of a clipped edge)
        #   int u min(y, u) du = y/2 - y^3/6,  int u min(y, 1 - u) du = y/2 - y^2/2 + y^3/6
        # and neighbours j, j+1 overlap in min(m, u, 1 - u), m = min(y_j, y_j+1, 1/2), of
        # area m - m^2 and centroid the interval's middle. Subtracting the overlaps from
        # the sum of the clipped terms gives the max, since no three terms overlap.
        feat = np.empty((15, *y.shape[1:]))
        feat[0:4] = y
        np.multiply(y, y, out=feat[4:8])
        np.multiply(feat[4:8], y, out=feat[8:12])
        m = np.minimum(np.minimum(y[:3], y[1:]), 0.5)
        np.subtract(m, m * m, out=feat[12:15])
        area, moment = (feat * self.coef).sum(axis=1)
        return area, moment

    def _general_integrals(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = y.shape[-1]
        # c_S: the smallest cut level in each subset (cuts are <= 1, the neutral value)
        c = np.where(_SUBSETS[:, :, None, None], y[None], 1.0).min(axis=1)  # (15, 2, M)
        lv = np.broadcast_to(self.lv, (*self.lv.shape[:4], m))
        seg = (lv[0] <= c[:, None]).sum(axis=1) - 1  # (15, 2, M): l_seg <= c < l_seg+1
        lam, left, right, sl, sr, area, moment = np.take_along_axis(
            lv, seg[None, :, None], axis=2)[:, :, 0]
        d = c - lam

        def density(half: float) -> tuple[np.ndarray, np.ndarray]:
            lft, rgt = left + half * d * sl, right + half * d * sr
            ok = rgt > lft
            return np.where(ok, rgt - lft, 0.0), np.where(ok, 0.5 * (rgt - lft) * (rgt + lft), 0.0)

        w0, g0 = density(0.0)
        _, gm = density(0.5)
        w1, g1 = density(1.0)
        area = area + 0.5 * d * (w0 + w1)
        moment = moment + d / 6 * (g0 + 4 * gm + g1)
        signs = _SIGNS[:, None, None]
        return (signs * area).sum(axis=0), (signs * moment).sum(axis=0)
