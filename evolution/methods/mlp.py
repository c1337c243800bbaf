"""A fixed-topology neural controller: 8 IR readings -> hidden layers -> 2 wheel commands.

Kheperax's default policy (an MLP of one hidden layer of 8 tanh units, tanh outputs) is
the shape CMA-ES evolves here (`evolution.methods.cmaes`); PPO's actor
(`evolution.methods.ppo`) is exported into the same form, with its own layers.

    x = readings / 1023;   h_k = act_k(W_k h_{k-1} + b_k);   (v0, v1) = clip(10 h_K)

(``input_scale`` 1/1023 and ``output_scale`` 10, the Khepera's largest command, are
fields of the file.) The forward pass sums each neuron's products along one contiguous
axis, in the same order for every row, so a controller gives bit for bit the same
commands alone, batched over robots, or as a row of an `MLPPopulation`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from khepsim.robot import MAX_COMMAND, MAX_READING

ACTIVATIONS = {"tanh": np.tanh, "identity": lambda x: x}


@dataclass(frozen=True)
class MLPShape:
    """Layer sizes (8, hidden..., 2) and each layer's activation (len(sizes) - 1)."""

    sizes: tuple[int, ...]
    activations: tuple[str, ...]

    @classmethod
    def kheperax(cls, hidden: int = 8) -> MLPShape:
        return cls((8, hidden, 2), ("tanh", "tanh"))

    @property
    def n_params(self) -> int:
        return sum(o * i + o for i, o in zip(self.sizes[:-1], self.sizes[1:], strict=True))

    def unpack(self, params: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """(W (..., out, in), b (..., out)) per layer from flat params (..., n_params)."""
        layers, k = [], 0
        lead = params.shape[:-1]
        for i, o in zip(self.sizes[:-1], self.sizes[1:], strict=True):
            w = params[..., k:k + o * i].reshape(*lead, o, i)
            k += o * i
            layers.append((w, params[..., k:k + o]))
            k += o
        return layers


def forward(layers: list[tuple[np.ndarray, np.ndarray]], activations: tuple[str, ...],
            x: np.ndarray) -> np.ndarray:
    """Outputs (N, out) of inputs x (N, in); W (out, in) shared or (N, out, in) per row."""
    for (w, b), act in zip(layers, activations, strict=True):
        # the products materialized (N, out, in), then summed along the last axis: each
        # row's sum is numpy's pairwise reduction of the same numbers in the same order
        # whatever the batch (a matmul's blocking would depend on it)
        x = ACTIVATIONS[act]((w * x[:, None, :]).sum(axis=-1) + b)
    return x


@dataclass
class _Networks:
    """Networks of one shape and the scales between them and the robot."""

    shape: MLPShape
    params: np.ndarray
    input_scale: float = 1.0 / MAX_READING
    output_scale: float = MAX_COMMAND

    def _commands(self, readings: np.ndarray) -> np.ndarray:
        """Commands (N, 2) of readings (N, 8), row i by network i (or the one network)."""
        y = forward(self._layers, self.shape.activations, readings * self.input_scale)
        return np.clip(y * self.output_scale, -MAX_COMMAND, MAX_COMMAND)


@dataclass
class MLPController(_Networks):
    """One network; call it with readings (8,) or a batch (N, 8) (``batched``)."""

    batched = True

    def __post_init__(self) -> None:
        self.params = np.asarray(self.params, dtype=float).reshape(-1)
        if self.params.shape != (self.shape.n_params,):
            raise ValueError(f"params: expected {self.shape.n_params} numbers for layers "
                             f"{self.shape.sizes}, got {self.params.size}")
        self._layers = self.shape.unpack(self.params)

    def __call__(self, readings: np.ndarray) -> np.ndarray:
        r = np.asarray(readings, dtype=float)
        out = self._commands(r.reshape(-1, 8))
        return out[0] if r.ndim == 1 else out

    @property
    def size(self) -> dict:
        """What the comparison reports of a controller's size."""
        return {"weights": int(self.shape.n_params),
                "hidden": int(sum(self.shape.sizes[1:-1]))}

    def to_json(self) -> dict:
        return {"controller": "mlp", "version": 1, "sizes": list(self.shape.sizes),
                "activations": list(self.shape.activations),
                "input_scale": self.input_scale, "output_scale": self.output_scale,
                "params": [float(v) for v in self.params]}

    @classmethod
    def from_json(cls, data: dict, where: str = "$") -> MLPController:
        """The controller of a file's object; ValueError naming the field."""
        sizes, acts = data.get("sizes"), data.get("activations")
        if (not isinstance(sizes, list) or len(sizes) < 2 or sizes[0] != 8 or sizes[-1] != 2
                or not all(isinstance(s, int) and not isinstance(s, bool) and 1 <= s <= 4096
                           for s in sizes)):
            raise ValueError(f"{where}.sizes: expected layer sizes [8, ..., 2], got {sizes!r}")
        if (not isinstance(acts, list) or len(acts) != len(sizes) - 1
                or any(a not in ACTIVATIONS for a in acts)):
            raise ValueError(f"{where}.activations: expected {len(sizes) - 1} of "
                             f"{sorted(ACTIVATIONS)}, got {acts!r}")
        scales = {}
        for name in ("input_scale", "output_scale"):
            v = data.get(name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                raise ValueError(f"{where}.{name}: expected a finite number, got {v!r}")
            scales[name] = float(v)
        params = data.get("params")
        if not isinstance(params, list) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)
                for v in params):
            raise ValueError(f"{where}.params: expected a list of finite numbers")
        return cls(MLPShape(tuple(sizes), tuple(acts)), np.array(params, dtype=float),
                   **scales)


@dataclass
class MLPPopulation(_Networks):
    """N networks of one shape, row i of ``params`` (N, n_params) driving robot i."""

    def __post_init__(self) -> None:
        self._layers = self.shape.unpack(np.asarray(self.params, dtype=float))

    def __call__(self, readings: np.ndarray) -> np.ndarray:
        return self._commands(readings)

    def repeated(self, reps: int) -> MLPPopulation:
        """Each network ``reps`` times in a row (its episodes on several noise seeds)."""
        return MLPPopulation(self.shape, np.repeat(self.params, reps, axis=0),
                             self.input_scale, self.output_scale)

    def member(self, i: int) -> MLPController:
        return MLPController(self.shape, self.params[i].copy(), self.input_scale,
                             self.output_scale)
