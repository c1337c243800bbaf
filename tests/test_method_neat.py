"""NEAT in the comparison of methods: the networks (evolution.methods.neat_net) against
neat-python's own, batched against alone, in files, and the training
(evolution.methods.neat_method) end to end and resumed. Uses the real neat-python."""

from __future__ import annotations

import json
import math
import pickle
import random
import re

import neat
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import worlds
from evolution.methods import MethodSettings, load_method_controller, neat_method, train_method
from evolution.methods.base import MethodRun
from evolution.methods.neat_method import neat_config
from evolution.methods.neat_net import Link, NEATController, NEATPopulation, Node
from evolution.presets import preset
from khepsim import load_world, simulate, simulate_population

#: neat settings that grow varied networks fast: every supported activation, hidden
#: nodes, deleted and disabled connections, responses other than 1.
VARIED = {"activation_options": "tanh sigmoid relu identity clamped sin gauss abs",
          "activation_default": "random", "activation_mutate_rate": 0.3,
          "node_add_prob": 0.6, "conn_add_prob": 0.6, "conn_delete_prob": 0.2,
          "node_delete_prob": 0.1, "initial_connection": "partial_direct 0.6",
          "response_mutate_rate": 0.5, "response_mutate_power": 0.5,
          "enabled_mutate_rate": 0.2}


def random_genomes(seed: int, n: int = 30, mutations: int = 8, varied: bool = True):
    """n neat genomes of `VARIED` (else of training's settings: tanh, responses 1), each
    mutated ``mutations`` times, and their config."""
    config = neat_config(n, **(VARIED if varied else {}))
    kept = random.getstate()
    random.seed(seed)
    genomes = list(neat.Population(config).population.values())
    for _ in range(mutations):
        for g in genomes:
            g.mutate(config.genome_config)
    random.setstate(kept)
    return genomes, config


def neat_commands(genome, config, readings: np.ndarray) -> np.ndarray:
    """neat-python's own network on readings (8,), scaled to wheel commands."""
    net = neat.nn.FeedForwardNetwork.create(genome, config)
    return np.clip(10.0 * np.array(net.activate(list(readings / 1023.0))), -10.0, 10.0)


# -- (a) the networks -----------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**20), varied=st.booleans(),
       readings=arrays(np.float64, (30, 8), elements=st.floats(0.0, 1023.0)))
def test_population_equals_each_network_alone_and_neat(seed, varied, readings):
    genomes, config = random_genomes(seed, varied=varied)
    nets = [NEATController.from_genome(g, config) for g in genomes]
    batched = NEATPopulation(nets)(readings)
    for i, (net, genome) in enumerate(zip(nets, genomes, strict=True)):
        alone = net(readings[i])
        assert alone.shape == (2,)
        assert alone.tobytes() == batched[i].tobytes(), f"network {i}"
        np.testing.assert_allclose(alone, neat_commands(genome, config, readings[i]),
                                   rtol=0, atol=1e-9, err_msg=f"network {i}")


def test_random_networks_are_varied():
    """What the test above draws has hidden nodes, several levels, disabled connections."""
    genomes, config = random_genomes(0)
    nets = [NEATController.from_genome(g, config) for g in genomes]
    assert max(n.size["nodes"] for n in nets) >= 5
    assert max(len(n._plan["levels"]) for n in nets) >= 3
    assert any(not c.enabled for g in genomes for c in g.connections.values())
    assert len({n.activation for net in nets for n in net.nodes}) >= 6


def test_one_network_on_a_batch_of_readings_and_repeated():
    genomes, config = random_genomes(1, n=5)
    nets = [NEATController.from_genome(g, config) for g in genomes]
    r = np.random.default_rng(0).uniform(0, 1023, (15, 8))
    rows = np.array([nets[2](x) for x in r])
    assert nets[2](r).tobytes() == rows.tobytes()
    rep = NEATPopulation(nets).repeated(3)(r)
    for j, net in enumerate(nets):
        for k in range(3):
            assert rep[3 * j + k].tobytes() == net(r[3 * j + k]).tobytes()


def test_a_network_computes_what_neat_defines():
    """By hand: a relu hidden node, a bias neuron (no inputs), a node no output needs."""
    nodes = (Node(0, 0.1, 1.0, "tanh"), Node(1, -0.2, 0.5, "sigmoid"),
             Node(2, 0.3, 2.0, "relu"), Node(3, 0.7, 1.0, "identity"),
             Node(4, 0.0, 1.0, "tanh"))
    links = (Link(-1, 2, 0.5), Link(-2, 2, -1.0), Link(2, 0, 2.0), Link(3, 0, 1.0),
             Link(-3, 1, 3.0), Link(3, 1, 0.5), Link(-1, 4, 1.0))
    net = NEATController(nodes, links)
    r = np.array([600.0, 100.0, 900.0, 0, 0, 0, 0, 0])
    x = r / 1023.0
    h2 = max(0.0, 0.3 + 2.0 * (0.5 * x[0] - x[1]))
    h3 = 0.7
    out0 = math.tanh(2.5 * (0.1 + (2.0 * h2 + h3)))
    out1 = 1.0 / (1.0 + math.exp(-5.0 * (-0.2 + 0.5 * (3.0 * x[2] + 0.5 * h3))))
    np.testing.assert_allclose(net(r), [10 * out0, 10 * out1], rtol=0, atol=1e-12)
    assert net.size == {"nodes": 5, "connections": 7}


# -- (b) batched episodes ---------------------------------------------------------------


def test_batched_episodes_equal_single_episodes():
    genomes, config = random_genomes(3, n=4)
    trained, config2 = random_genomes(4, n=4, varied=False)
    nets = ([NEATController.from_genome(g, config) for g in genomes]
            + [NEATController.from_genome(g, config2) for g in trained])
    world = load_world(worlds.path("training"))
    seeds = list(range(11, 19))
    batch = simulate_population(world, NEATPopulation(nets), seeds, steps=150)
    for net, seed, b in zip(nets, seeds, batch, strict=True):
        a = simulate(world, net, steps=150, seed=seed)
        assert (a.collision_steps, a.distance_cm, a.checkpoints, a.goal_step, a.steps_run,
                a.wheel_change, a.spin) == (b.collision_steps, b.distance_cm, b.checkpoints,
                                            b.goal_step, b.steps_run, b.wheel_change, b.spin)
        assert a.final_pose.tobytes() == b.final_pose.tobytes()
        assert a.commands.tobytes() == b.commands.tobytes()
    assert len({b.distance_cm for b in batch}) > 1  # the networks drive differently


# -- (c) files ------------------------------------------------------------------------------


def test_json_round_trip(tmp_path):
    genomes, config = random_genomes(5, n=10)
    r = np.random.default_rng(1).uniform(0, 1023, (20, 8))
    for i, g in enumerate(genomes):
        net = NEATController.from_genome(g, config)
        path = tmp_path / f"net{i}.json"
        path.write_text(json.dumps(net.to_json()))
        back = load_method_controller(path)
        assert isinstance(back, NEATController)
        assert back.to_json() == net.to_json()
        assert back(r).tobytes() == net(r).tobytes()


def _small() -> dict:
    return NEATController((Node(0, 0.1, 1.0), Node(1, 0.0, 1.0), Node(2, -0.5, 1.0)),
                          (Link(-1, 2, 1.5), Link(-2, 2, -1.0), Link(2, 0, 0.8),
                           Link(-3, 1, 0.4), Link(2, 1, 2.0))).to_json()


def _set(path: str, value):
    def change(d: dict) -> None:
        *head, last = path.split(".")
        for part in head:
            d = d[part] if not part.isdigit() else d[int(part)]
        d[int(last) if last.isdigit() else last] = value
    return change


def _extend(field: str, *items):
    return lambda d: d[field].extend(items)


def _drop_output(d: dict) -> None:
    d["nodes"] = [n for n in d["nodes"] if n["key"] != 1]
    d["connections"] = [c for c in d["connections"] if c["out"] != 1]


BAD = [
    (_set("connections.3.weight", "x"), "$.connections[3].weight: expected a finite number, "
     "got 'x'"),
    (_set("input_scale", float("nan")), "$.input_scale: expected a finite number, got nan"),
    (_set("connections.0.out", 99), "$.connections[0].out: expected a node's key, got 99"),
    (_set("connections.1.in", -9), "$.connections[1].in: expected an input -1..-8 or a "
     "node's key, got -9"),
    (_extend("connections", {"in": 0, "out": 2, "weight": 1.0}),
     "$.connections[5]: expected a feed-forward network, got a cycle 0 -> 2 -> 0"),
    (_set("nodes.2.activation", "softmax"), "$.nodes[2].activation: expected one of"),
    (_set("nodes.2.key", 0), "$.nodes[2].key: expected a key >= 0 not used before, got 0"),
    (_drop_output, "$.nodes: expected the output nodes 0 and 1, got keys [0, 2]"),
    (_set("version", 2), "$.version: expected 1, got 2"),
]


@pytest.mark.parametrize("change, message", BAD, ids=[m.split(":")[0] for _, m in BAD])
def test_bad_files_are_refused_naming_the_field(tmp_path, change, message):
    data = _small()
    change(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=re.escape(f"{path}: {message}")):
        load_method_controller(path)


# -- (d, e) training --------------------------------------------------------------------

#: The robust preset at toy size: 4 training mazes (2 a round), 100-step episodes, 2
#: validation mazes of 200 steps; a round of 8 networks costs 1600 robot-steps.
TINY = preset("robust", worlds=("seeds=1000-1003,cols=3,rows=3,cell=150-200",),
              worlds_per_generation=2, validate=("seeds=600-601,cols=3,rows=3,cell=150-200",),
              validate_steps=200, steps=100, validate_every=2, validate_top=2, restarts=1,
              restart_max_collisions=None)


@pytest.fixture
def tiny() -> MethodSettings:
    return MethodSettings("neat", budget=20_000, seed=3, population=8, config=TINY)


def test_training_end_to_end(tiny, tmp_path, capsys):
    before = random.getstate()
    trained = train_method(tiny, tmp_path, log=None)
    assert random.getstate() == before  # neat's draws were its own
    assert capsys.readouterr().out == ""  # neat reports nothing of its own
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["rounds"] >= 5 and trained.robot_steps <= tiny.budget
    back = load_method_controller(tmp_path / "controller.json")
    assert back.to_json() == trained.controller.to_json()
    assert summary["size"] == back.size
    assert json.loads((tmp_path / "curve.json").read_text())


class Killed(Exception):
    pass


def neat_state(out) -> tuple:
    """The NEAT population a run left in OUT/state.pkl, as comparable values: genomes,
    species, generation, the innovation, node and species counters, the random state."""
    pop = neat_method._restore(pickle.loads((out / "state.pkl").read_bytes()).method_state)
    genomes = {k: (sorted((n.key, n.bias, n.response, n.activation) for n in g.nodes.values()),
                   sorted((c.key, c.weight, c.enabled, c.innovation)
                          for c in g.connections.values()), g.fitness)
               for k, g in pop.population.items()}
    return (genomes, {k: sorted(s.members) for k, s in pop.species.species.items()},
            pop.generation, pop.reproduction.innovation_tracker.global_counter,
            repr(pop.config.genome_config.node_indexer), repr(pop.species.indexer),
            random.getstate())


def test_resumed_run_ends_as_the_uninterrupted_one(tiny, tmp_path, monkeypatch):
    train_method(tiny, tmp_path / "whole", log=None)
    done = MethodRun.round_done

    def dying(self, state):
        done(self, state)
        if self.state.round == 3:
            raise Killed

    with monkeypatch.context() as m:
        m.setattr(MethodRun, "round_done", dying)
        with pytest.raises(Killed):
            train_method(tiny, tmp_path / "cut", log=None)
    random.seed(12345)  # whatever else drew from `random` before the resume
    train_method(tiny, tmp_path / "cut", log=None, resume=True)
    snapshots = sorted(p.name for p in (tmp_path / "whole" / "curve").iterdir())
    assert len(snapshots) >= 5
    assert sorted(p.name for p in (tmp_path / "cut" / "curve").iterdir()) == snapshots
    for name in ["controller.json"] + [f"curve/{s}" for s in snapshots]:
        assert (tmp_path / "cut" / name).read_text() == (tmp_path / "whole" / name).read_text()
    whole, cut = (json.loads((tmp_path / d / "summary.json").read_text())
                  for d in ("whole", "cut"))
    for key in ("rounds", "found_in_round", "validation", "robot_steps"):
        assert whole[key] == cut[key]
    # the final population too: the controller alone may have been found before the cut
    assert neat_state(tmp_path / "cut") == neat_state(tmp_path / "whole")
