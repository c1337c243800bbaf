"""A feed-forward network as neat-python evolves it, and a batch of them driving robots.

A `NEATController` is the phenotype neat-python's ``FeedForwardNetwork.create`` builds
from a genome: input pins -1..-8 (reading 0..7, scaled by ``input_scale`` = 1/1023),
output nodes 0 and 1 (v0, v1), hidden nodes >= 2, each node

    value = activation(bias + response * sum(weight * value_in over its connections))

with neat's activation functions (`ACTIVATIONS`: its ``tanh`` is tanh(2.5 z), its
``sigmoid`` 1 / (1 + exp(-5 z)), both clamped as neat clamps them) and the commands
clip(output_scale * value, -10, 10), ``output_scale`` 10. Only the nodes an output depends
on are computed, as in neat. The file holds the nodes and the enabled connections:

    {"controller": "neat", "version": 1, "input_scale": 1/1023, "output_scale": 10,
     "nodes": [{"key", "bias", "response", "activation", "aggregation": "sum"}, ...],
     "connections": [{"in", "out", "weight"}, ...]}

Batched evaluation (`NEATPopulation`, `_Batch`): columns 0..7 hold the inputs, then one
block per level (level = the longest path from an input), as wide as the widest network's
level; N networks are stacked into weights (M, N, M) [source column, network, target
column] and biases, responses, activation codes (N, M), zero-padded. A pass per level
pushes the previous level's values into all later columns, one elementwise multiply-add
per source column, then activates the level's block: all networks at once, no Python
loop over robots. A node thus sums its inputs one at a time, in (level, key) order,
whatever the batch, and padding adds exact zeros; so a network gives bit for bit the
same commands alone (a batch of one, the same code) as in any population.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from khepsim.robot import MAX_COMMAND, MAX_READING

INPUT_KEYS = tuple(-i - 1 for i in range(8))  # neat's pins: key -(j + 1) is reading j
OUTPUT_KEYS = (0, 1)


def _clamped(lo: float, hi: float, scale: float, f: Callable) -> Callable:
    """f(scale z clamped to [lo, hi]); minimum(maximum) is np.clip's result, faster on the
    small arrays of a step."""
    return lambda z: f(np.minimum(np.maximum(scale * z, lo), hi))


#: neat-python's activation functions (neat/activations.py), elementwise in numpy.
ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "tanh": _clamped(-60.0, 60.0, 2.5, np.tanh),
    "sigmoid": _clamped(-60.0, 60.0, 5.0, lambda z: 1.0 / (1.0 + np.exp(-z))),
    "sin": _clamped(-60.0, 60.0, 5.0, np.sin),
    "gauss": _clamped(-3.4, 3.4, 1.0, lambda z: np.exp(-5.0 * z ** 2)),
    "relu": lambda z: np.where(z > 0.0, z, 0.0),
    "identity": lambda z: z,
    "clamped": lambda z: np.minimum(np.maximum(z, -1.0), 1.0),
    "abs": np.abs,
}
_CODES = {name: i for i, name in enumerate(ACTIVATIONS)}


@dataclass(frozen=True)
class Node:
    """A hidden or output node (key >= 0); aggregation is always neat's "sum"."""

    key: int
    bias: float
    response: float
    activation: str = "tanh"
    aggregation: str = "sum"


@dataclass(frozen=True)
class Link:
    """An enabled connection: from an input pin (-1..-8) or node to a node."""

    source: int
    target: int
    weight: float


@dataclass
class NEATController:
    """One network: readings (8,) or a batch (N, 8) in [0, 1023] -> wheel commands (2,)
    or (N, 2) in [-10, 10] (``batched``). ValueError for a graph that is not a network of
    8 inputs and outputs 0, 1 without cycles."""

    nodes: tuple[Node, ...]
    connections: tuple[Link, ...]
    input_scale: float = 1.0 / MAX_READING
    output_scale: float = MAX_COMMAND
    batched = True
    _plan: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.nodes, self.connections = tuple(self.nodes), tuple(self.connections)
        _check_graph(self.nodes, self.connections, "$")
        self._plan = _compile(self.nodes, self.connections)
        self._alone = _Batch([self])

    def __getstate__(self) -> dict:  # the network, not its compiled arrays
        return {k: getattr(self, k) for k in ("nodes", "connections", "input_scale",
                                              "output_scale")}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.__post_init__()

    def __call__(self, readings: np.ndarray) -> np.ndarray:
        r = np.asarray(readings, dtype=float)
        out = self._alone(r.reshape(-1, 8))
        return out[0] if r.ndim == 1 else out

    @property
    def size(self) -> dict:
        """What the comparison reports: hidden + output nodes, enabled connections."""
        return {"nodes": len(self.nodes), "connections": len(self.connections)}

    def to_json(self) -> dict:
        return {"controller": "neat", "version": 1, "input_scale": float(self.input_scale),
                "output_scale": float(self.output_scale),
                "nodes": [{"key": n.key, "bias": float(n.bias), "response": float(n.response),
                           "activation": n.activation, "aggregation": n.aggregation}
                          for n in self.nodes],
                "connections": [{"in": c.source, "out": c.target, "weight": float(c.weight)}
                                for c in self.connections]}

    @classmethod
    def from_json(cls, data: dict, where: str = "$") -> NEATController:
        """The controller of a file's object; ValueError naming the field (its JSON path)."""
        if not isinstance(data, dict):
            raise ValueError(f"{where}: expected an object, got {type(data).__name__}")
        if data.get("version") != 1 or isinstance(data.get("version"), bool):
            raise ValueError(f"{where}.version: expected 1, got {data.get('version')!r}")
        scales = {name: _finite(data.get(name), f"{where}.{name}")
                  for name in ("input_scale", "output_scale")}
        nodes = _items(data.get("nodes"), f"{where}.nodes", _node)
        links = _items(data.get("connections"), f"{where}.connections", _link)
        _check_graph(nodes, links, where)
        return cls(nodes, links, **scales)

    @classmethod
    def from_genome(cls, genome, config) -> NEATController:
        """The network neat's ``FeedForwardNetwork.create(genome, config)`` evaluates: the
        enabled connections into the nodes an output needs (`neat.graphs`), those nodes."""
        from neat.graphs import feed_forward_layers

        gc = config.genome_config
        if tuple(gc.input_keys) != INPUT_KEYS or tuple(gc.output_keys) != OUTPUT_KEYS:
            raise ValueError(f"config: expected 8 inputs and 2 outputs, got "
                             f"{gc.num_inputs} and {gc.num_outputs}")
        enabled = [cg.key for cg in genome.connections.values() if cg.enabled]
        _, required = feed_forward_layers(gc.input_keys, gc.output_keys, enabled)
        pins = required | set(INPUT_KEYS)
        nodes = [Node(k, genome.nodes[k].bias, genome.nodes[k].response,
                      genome.nodes[k].activation, genome.nodes[k].aggregation)
                 for k in sorted(required)]
        links = [Link(i, o, genome.connections[i, o].weight)
                 for i, o in sorted(enabled, key=lambda k: (k[1], k[0]))
                 if o in required and i in pins]
        return cls(tuple(nodes), tuple(links))


class NEATPopulation:
    """N networks, network i driving robot i: readings (N, 8) -> commands (N, 2)."""

    def __init__(self, controllers: Sequence[NEATController]) -> None:
        if not controllers:
            raise ValueError("controllers: expected at least one network")
        self.controllers = list(controllers)
        self._batch = _Batch(self.controllers)

    def __len__(self) -> int:
        return len(self.controllers)

    def __call__(self, readings: np.ndarray) -> np.ndarray:
        r = np.asarray(readings, dtype=float)
        if r.shape != (len(self), 8):
            raise ValueError(f"readings: expected shape ({len(self)}, 8), got {r.shape}")
        return self._batch(r)

    def repeated(self, reps: int) -> NEATPopulation:
        """Each network ``reps`` times in a row (its episodes on several noise seeds)."""
        return NEATPopulation([c for c in self.controllers for _ in range(reps)])

    def member(self, i: int) -> NEATController:
        return self.controllers[i]


# -- compiling and evaluating -------------------------------------------------------------


def _compile(nodes: tuple[Node, ...], links: tuple[Link, ...]) -> dict:
    """One network by level, only the nodes an output needs: "levels" [[(bias, response,
    activation code) per node, by key] per level 1..L], "links" [(source (level,
    position), target (level, position), weight)], "out" [(level, position)] of 0 and 1.
    Level 0 is the inputs, position j reading j."""
    level = _levels([n.key for n in nodes], links)
    need = _required(links)
    where = {k: (0, j) for j, k in enumerate(INPUT_KEYS)}
    levels: list[list[tuple[float, float, int]]] = [[] for _ in range(max(
        level[k] for k in need))]
    for n in sorted((n for n in nodes if n.key in need), key=lambda n: (level[n.key], n.key)):
        block = levels[level[n.key] - 1]
        where[n.key] = (level[n.key], len(block))
        block.append((float(n.bias), float(n.response), _CODES[n.activation]))
    return {"levels": levels, "out": [where[k] for k in OUTPUT_KEYS],
            "links": [(where[c.source], where[c.target], float(c.weight))
                      for c in links if c.target in need]}


class _Batch:
    """Networks compiled together (module docstring): call with their readings (N, 8),
    or any number of rows for a batch of one network. A network's nodes of a level sit
    at the start of the level's block; the padding has bias, response and weights 0."""

    def __init__(self, controllers: Sequence[NEATController]) -> None:
        plans = [c._plan for c in controllers]
        depth = max(len(p["levels"]) for p in plans)
        widths = [8] + [max(len(p["levels"][lv]) for p in plans if lv < len(p["levels"]))
                        for lv in range(depth)]
        start = np.concatenate([[0], np.cumsum(widths)])
        n, m = len(plans), int(start[-1])
        bias, response = np.zeros((n, m)), np.zeros((n, m))
        act, real, w = np.zeros((n, m), dtype=int), np.zeros((n, m), bool), np.zeros((m, n, m))

        def col(where: tuple[int, int]) -> int:
            return int(start[where[0]]) + where[1]

        for i, p in enumerate(plans):
            for lv, block in enumerate(p["levels"], 1):
                for k, (b, r, a) in enumerate(block):
                    j = col((lv, k))
                    bias[i, j], response[i, j], act[i, j], real[i, j] = b, r, a, True
            for src, tgt, weight in p["links"]:
                w[col(src), i, col(tgt)] = weight
        self.out = np.array([[col(o) for o in p["out"]] for p in plans])
        self.input_scale = np.array([[c.input_scale] for c in controllers], dtype=float)
        self.output_scale = np.array([[c.output_scale] for c in controllers], dtype=float)
        self.m, self.passes = m, []
        for lv in range(1, depth + 1):
            a, c, d = int(start[lv - 1]), int(start[lv]), int(start[lv + 1])
            codes, used = act[:, c:d], real[:, c:d]
            acts = [(name, codes == code) for name, code in _CODES.items()
                    if (codes[used] == code).any()]
            # a response of 1 multiplies exactly: skipped where every node has it (neat's
            # default); the padding's sums are exact zeros, and so its z still is
            resp = None if (response[:, c:d][used] == 1.0).all() else response[:, c:d]
            self.passes.append((a, c, d, np.ascontiguousarray(w[a:c, :, c:]),
                                bias[:, c:d], resp, acts))

    def __call__(self, readings: np.ndarray) -> np.ndarray:
        rows = len(readings)
        value = np.zeros((rows, self.m))
        value[:, :8] = readings * self.input_scale
        acc = np.zeros((rows, self.m))  # +0.0: adding an exact zero then changes nothing
        for a, c, d, w, bias, response, acts in self.passes:
            sums = acc[:, c:]
            for j in range(c - a):  # level lv - 1 in order: the same sums whatever the batch
                sums += w[j] * value[:, a + j, None]
            z = bias + (acc[:, c:d] if response is None else response * acc[:, c:d])
            y = ACTIVATIONS[acts[0][0]](z)  # the padding's too: finite, pushes zeros
            for name, chosen in acts[1:]:
                y = np.where(chosen, ACTIVATIONS[name](z), y)
            value[:, c:d] = y
        out = np.take_along_axis(value, np.broadcast_to(self.out, (rows, 2)), axis=1)
        return np.minimum(np.maximum(self.output_scale * out, -MAX_COMMAND), MAX_COMMAND)


# -- the graph ----------------------------------------------------------------------------


def _levels(keys: Sequence[int], links: Sequence[Link]) -> dict[int, int]:
    """Each node's level: 1 + the largest level of its sources (inputs 0; a node without
    connections in 1, neat's bias neurons). The links are known acyclic."""
    preds: dict[int, list[int]] = {}
    for c in links:
        preds.setdefault(c.target, []).append(c.source)
    level = dict.fromkeys(INPUT_KEYS, 0)
    for k in _sorted(keys, links):
        level[k] = 1 + max((level[s] for s in preds.get(k, [])), default=0)
    return level


def _sorted(keys: Sequence[int], links: Sequence[Link]) -> list[int]:
    """Node keys in a topological order (Kahn's); those on or after a cycle left out."""
    indegree = dict.fromkeys(keys, 0)
    out: dict[int, list[int]] = {}
    for c in links:
        indegree[c.target] += 1
        out.setdefault(c.source, []).append(c.target)
    ready, order = [k for k, v in indegree.items() if v == 0] + list(INPUT_KEYS), []
    while ready:
        order.append(ready.pop())
        for t in out.get(order[-1], []):
            indegree[t] -= 1
            if indegree[t] == 0:
                ready.append(t)
    return [k for k in order if k >= 0]


def _required(links: Sequence[Link]) -> set[int]:
    """The outputs and every node with a path to one (neat.graphs.required_for_output)."""
    need, into = set(OUTPUT_KEYS), {}
    for c in links:
        into.setdefault(c.target, []).append(c.source)
    todo = list(OUTPUT_KEYS)
    while todo:
        for s in into.get(todo.pop(), []):
            if s >= 0 and s not in need:
                need.add(s)
                todo.append(s)
    return need


def _check_graph(nodes: Sequence[Node], links: Sequence[Link], where: str) -> None:
    """Unique node keys >= 0, known activations, both outputs, connections between known
    nodes, no cycle; ValueError naming the JSON path under ``where``."""
    keys = _check_nodes(nodes, where)
    pairs: set[tuple[int, int]] = set()
    for i, c in enumerate(links):
        if c.source not in keys and c.source not in INPUT_KEYS:
            raise ValueError(f"{where}.connections[{i}].in: expected an input -1..-8 or a "
                             f"node's key, got {c.source}")
        if c.target not in keys:
            raise ValueError(f"{where}.connections[{i}].out: expected a node's key, got "
                             f"{c.target}")
        if (c.source, c.target) in pairs:
            raise ValueError(f"{where}.connections[{i}]: expected one connection from "
                             f"{c.source} to {c.target}, got another")
        pairs.add((c.source, c.target))
    cycle = _cycle(keys, links)
    if cycle:
        path = " -> ".join(str(links[i].source) for i in cycle)
        raise ValueError(f"{where}.connections[{cycle[0]}]: expected a feed-forward network, "
                         f"got a cycle {path} -> {links[cycle[0]].source}")


def _check_nodes(nodes: Sequence[Node], where: str) -> set[int]:
    keys: set[int] = set()
    for i, n in enumerate(nodes):
        if n.key in keys or n.key < 0:
            raise ValueError(f"{where}.nodes[{i}].key: expected a key >= 0 not used before, "
                             f"got {n.key}")
        if n.activation not in ACTIVATIONS or n.aggregation != "sum":
            raise ValueError(f"{where}.nodes[{i}]: expected an activation of "
                             f"{sorted(ACTIVATIONS)} and aggregation 'sum', got "
                             f"{n.activation!r} and {n.aggregation!r}")
        keys.add(n.key)
    if not keys.issuperset(OUTPUT_KEYS):
        raise ValueError(f"{where}.nodes: expected the output nodes 0 and 1, got keys "
                         f"{sorted(keys)}")
    return keys


def _cycle(keys: set[int], links: Sequence[Link]) -> list[int]:
    """Indices of the links of one cycle, in order ([] if there is none)."""
    left = keys - set(_sorted(list(keys), links))
    if not left:
        return []
    into = {c.target: i for i, c in reversed(list(enumerate(links)))
            if c.source in left and c.target in left}
    node, seen, path = min(left), [], []
    while node not in seen:  # backwards: every node left has a predecessor left
        seen.append(node)
        path.append(into[node])
        node = links[into[node]].source
    return path[seen.index(node):][::-1]


# -- reading files ------------------------------------------------------------------------

_LARGEST = sys.float_info.max  # a Python float: compared with any int exactly


def _finite(v: object, where: str) -> float:
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) <= _LARGEST
    if not ok:  # a comparison, not float(v): JSON's integers may exceed a float's range
        raise ValueError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def _key(v: object, where: str, what: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ValueError(f"{where}: expected {what}, got {v!r}")
    return v


def _items(v: object, where: str, read: Callable) -> tuple:
    if not isinstance(v, list):
        raise ValueError(f"{where}: expected a list, got {type(v).__name__}")
    for i, item in enumerate(v):
        if not isinstance(item, dict):
            raise ValueError(f"{where}[{i}]: expected an object, got {type(item).__name__}")
    return tuple(read(item, f"{where}[{i}]") for i, item in enumerate(v))


def _node(d: dict, where: str) -> Node:
    key = _key(d.get("key"), f"{where}.key", "a node key >= 0 (0, 1 the outputs)")
    if d.get("activation") not in ACTIVATIONS:
        raise ValueError(f"{where}.activation: expected one of {sorted(ACTIVATIONS)}, got "
                         f"{d.get('activation')!r}")
    if d.get("aggregation") != "sum":
        raise ValueError(f"{where}.aggregation: expected 'sum', got {d.get('aggregation')!r}")
    return Node(key, _finite(d.get("bias"), f"{where}.bias"),
                _finite(d.get("response"), f"{where}.response"), d["activation"], "sum")


def _link(d: dict, where: str) -> Link:
    return Link(_key(d.get("in"), f"{where}.in", "an input -1..-8 or a node's key"),
                _key(d.get("out"), f"{where}.out", "a node's key"),
                _finite(d.get("weight"), f"{where}.weight"))
