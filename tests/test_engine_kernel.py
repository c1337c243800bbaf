"""Compiled population inference (controllers.engine_kernel) against the numpy engine."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers import FuzzyPopulation, decode_genome
from controllers.genome import ACTIVE_BIT, RULE_BITS, RULES_OFFSET
from controllers.rulebase import grid_points
from khepsim import kernel

pytestmark = pytest.mark.skipif(kernel.numba is None, reason="numba is not installed")


@settings(max_examples=40, deadline=None)
@given(n=st.sampled_from([1, 2, 5, 64]), seed=st.integers(0, 2**32 - 1),
       no_rule=st.sampled_from(["zero", "hold"]))
def test_commands_and_firing_are_bit_identical(n, seed, no_rule):
    rng = np.random.default_rng(seed)
    g = rng.integers(0, 2, (n, 350), dtype=np.uint8)
    g[: n // 2, RULES_OFFSET + ACTIVE_BIT::RULE_BITS] = 1
    pop = FuzzyPopulation([decode_genome(x) for x in g], no_rule=no_rule)
    assert pop.method == "partition"
    # readings on the genome grid (term corners), at the universe's ends and beyond,
    # zeros (nothing fires), and anywhere
    corners = grid_points(0.0, 1023.0)
    pool = np.r_[corners, 0.0, 1023.0, -5.0, 2000.0]
    x = np.where(rng.random((n, 8)) < 0.5, rng.choice(pool, (n, 8)),
                 rng.uniform(0, 1023, (n, 8)))
    x[rng.random(n) < 0.2] = 0.0
    before = kernel.name()
    try:
        out = []
        for name in ("numba", "numpy"):
            kernel.use(name)
            pop.reset()
            out.append([pop.evaluate(x), pop(x), pop(np.zeros((n, 8)))])
    finally:
        kernel.use(before)
    (va, wa), ca, ha = out[0]
    (vb, wb), cb, hb = out[1]
    for a, b in ((va, vb), (wa, wb), (ca, cb), (ha, hb)):
        np.testing.assert_array_equal(a, b)
    assert np.isfinite(va).all() and (np.abs(va) <= 10).all()
