"""Compiled population inference for the "partition" method (every decoded genome).

`controllers.inference.Inference` is the reference: firing strengths, cut levels and the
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

    The engine's arrays with the rule base axis moved first (robot-major, so that one
    robot's numbers are contiguous): x (N, 8) readings; in_corner, in_slope (N, 8, 8)
    rise then fall corners and slopes of the input terms; term (N, 8, R) the term of
    input i in rule j (4: unused, 5: a padding rule); onehot (N, R, 8) rule j concludes
    column u * 2 + o; coef (N, 2, 15, 2) area and moment coefficients; [lo, hi] the
    input universe. Writes out_v (N, 2) centroids (0 where nothing fires) and out_w
    (R, N) firing strengths.
    """
    n, r = x.shape[0], term.shape[2]
    memb = np.empty((8, 6))  # (input, term) as the engine's buffer
    memb[:, 4] = 1.0  # the input is not in the condition
    memb[:, 5] = 0.0  # a padding rule never fires
    y = np.empty((4, 2))
    for k in range(n):
        for i in range(8):
            xi = min(max(x[k, i], lo), hi)
            for t in range(4):
                memb[i, t] = min((xi - in_corner[k, i, t]) * in_slope[k, i, t],
                                 (xi - in_corner[k, i, 4 + t]) * in_slope[k, i, 4 + t])
        for j in range(r):
            w = memb[0, term[k, 0, j]]
            for i in range(1, 8):
                w = min(w, memb[i, term[k, i, j]])
            out_w[j, k] = min(max(w, 0.0), 1.0)
        for col in range(8):
            c = out_w[0, k] * onehot[k, 0, col]
            for j in range(1, r):
                c = max(c, out_w[j, k] * onehot[k, j, col])
            y[col // 2, col % 2] = c
        for o in range(2):
            area = 0.0
            moment = 0.0
            for f in range(15):  # features as Inference._partition_integrals, in order
                if f < 4:
                    v = y[f, o]
                elif f < 8:
                    v = y[f - 4, o] * y[f - 4, o]
                elif f < 12:
                    v = y[f - 8, o] * y[f - 8, o] * y[f - 8, o]
                else:
                    m = min(min(y[f - 12, o], y[f - 11, o]), 0.5)
                    v = m - m * m
                area = v * coef[k, 0, f, o] if f == 0 else area + v * coef[k, 0, f, o]
                moment = v * coef[k, 1, f, o] if f == 0 else moment + v * coef[k, 1, f, o]
            out_v[k, o] = moment / area if area > 0 else 0.0


