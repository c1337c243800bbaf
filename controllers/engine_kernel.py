"""Compiled population inference for the "partition" method (every decoded genome).

`controllers.engine._Engine` is the reference: firing strengths, cut levels and the
closed-form centroid of eq. (4) output terms, as whole-array numpy operations. For the
small arrays of one control step (N robots, at most 10 rules) numpy's fixed cost per
operation dominates, so this module computes the same numbers robot by robot in one
compiled call. Each reduction repeats numpy's order (the 15 area/moment terms summed
first to last, min/max exact in any order) without fastmath, so the commands are
bit-identical (tests/test_engine_kernel.py). The setting is `khepsim.kernel`'s
(``KHEPSIM_KERNEL=numpy`` for the reference).
"""

from __future__ import annotations

import numpy as np

from khepsim.kernel import jit


@jit
def infer_partition(x, in_corner, in_slope, term, onehot, coef, lo, hi, out_v, out_w):
    """Commands of N rule bases for their readings, by the engine's partition method.

    x (N, 8) readings; in_corner, in_slope (8, 8, N) rise then fall corners and slopes
    of the input terms; term (8, R, N) the term of input i in rule j (4: unused, 5: a
    padding rule), onehot (R, 8, N) rule j concludes column u * 2 + o; coef
    (2, 15, 2, N) area and moment coefficients; [lo, hi] the input universe. Writes
    out_v (N, 2) centroids (0 where nothing fires) and out_w (R, N) firing strengths.
    """
    n, r = x.shape[0], term.shape[1]
    memb = np.empty((8, 6))  # (input, term) as the engine's buffer
    memb[:, 4] = 1.0  # the input is not in the condition
    memb[:, 5] = 0.0  # a padding rule never fires
    y = np.empty((4, 2))
    for k in range(n):
        for i in range(8):
            xi = min(max(x[k, i], lo), hi)
            for t in range(4):
                memb[i, t] = min((xi - in_corner[i, t, k]) * in_slope[i, t, k],
                                 (xi - in_corner[i, 4 + t, k]) * in_slope[i, 4 + t, k])
        for j in range(r):
            w = memb[0, term[0, j, k]]
            for i in range(1, 8):
                w = min(w, memb[i, term[i, j, k]])
            out_w[j, k] = min(max(w, 0.0), 1.0)
        for col in range(8):
            c = out_w[0, k] * onehot[0, col, k]
            for j in range(1, r):
                c = max(c, out_w[j, k] * onehot[j, col, k])
            y[col // 2, col % 2] = c
        for o in range(2):
            area = 0.0
            moment = 0.0
            for f in range(15):  # features as _Engine._partition_integrals, in order
                if f < 4:
                    v = y[f, o]
                elif f < 8:
                    v = y[f - 4, o] * y[f - 4, o]
                elif f < 12:
                    v = y[f - 8, o] * y[f - 8, o] * y[f - 8, o]
                else:
                    m = min(min(y[f - 12, o], y[f - 11, o]), 0.5)
                    v = m - m * m
                area = v * coef[0, f, o, k] if f == 0 else area + v * coef[0, f, o, k]
                moment = v * coef[1, f, o, k] if f == 0 else moment + v * coef[1, f, o, k]
            out_v[k, o] = moment / area if area > 0 else 0.0

