"""The peer's side of bench_peer.py: jitted Kheperax scoring, run in Kheperax's own venv.

Not for the project's environment (Kheperax pins old jax/flax). Reads lines
"POPULATION STEPS" on stdin and answers each with one line of JSON
{"population", "steps", "robot_steps_per_s", "compile_s"}: the time of one call of the
jitted scoring function on POPULATION random MLP policies, compile time excluded (the
first call of each shape compiles and is not timed). An empty line ends it.
"""

from __future__ import annotations

import json
import sys
import time

import jax
import jax.numpy as jnp
from kheperax.tasks.config import KheperaxConfig
from kheperax.tasks.main import KheperaxTask

_COMPILED: dict = {}


def scorer(population: int, steps: int):
    """(jitted scoring fn, policy params, compile seconds) for one shape, built once."""
    key = (population, steps)
    if key not in _COMPILED:
        config = KheperaxConfig.get_default()
        config.episode_length = steps
        rng = jax.random.PRNGKey(0)
        env, policy, scoring_fn = KheperaxTask.create_default_task(config, random_key=rng)
        keys = jax.random.split(rng, population)
        params = jax.vmap(policy.init)(keys, jnp.zeros((population, env.observation_size)))
        fn = jax.jit(scoring_fn)
        t = time.perf_counter()
        jax.block_until_ready(fn(params, rng))
        _COMPILED[key] = fn, params, time.perf_counter() - t
    return _COMPILED[key]


def main() -> None:
    for line in sys.stdin:
        if not line.strip():
            break
        population, steps = map(int, line.split())
        fn, params, compile_s = scorer(population, steps)
        t = time.perf_counter()
        jax.block_until_ready(fn(params, jax.random.PRNGKey(1)))
        dt = time.perf_counter() - t
        print(json.dumps({"population": population, "steps": steps,
                          "robot_steps_per_s": population * steps / dt,
                          "compile_s": compile_s}), flush=True)


if __name__ == "__main__":
    main()
