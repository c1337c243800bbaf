"""khepsim: a Khepera I robot in Box2D mazes, with ray-cast IR sensors.

Public API:
    load_world(path) -> World, WorldError, save_world, World, Pose, Goal
    simulate(world, controller, steps, seed, noise) -> Trace      one robot
    simulate_population(world, controller, seeds, ...) -> list[Trace]  N robots at once
    Khepera, SensorModel                                          the robot, as settings
    Braitenberg                                                   a first controller
    Arena (Box2D physics), RayCaster (fast IR sensing), Box2DRayCaster (its reference)
    maze_dict, MazeSuite, SUITES, load_suite, is_suite, load_worlds  generated mazes
        (docs/mazes.md); the function make_maze is khepsim.mazes.make_maze, because
        khepsim.make_maze is the command-line module (python -m khepsim.make_maze)
The per-step geometry runs in a compiled kernel (`khepsim.kernel`, numba) unless
``KHEPSIM_KERNEL=numpy`` selects the numpy reference (same numbers, bit for bit).
Plots live in `khepsim.plot` (imported on demand: it needs matplotlib).
"""

from .braitenberg import Braitenberg
from .mazes import SUITES, MazeSuite, is_suite, load_suite, load_worlds, maze_dict
from .physics import Arena, Box2DRayCaster
from .robot import Khepera, SensorModel
from .sensors import RayCaster
from .sim import STEP_S, Trace, simulate, simulate_population
from .world import Goal, Pose, World
from .worldfile import WorldError, load_world, save_world

__all__ = [
    "Arena", "Box2DRayCaster", "Braitenberg", "Goal", "Khepera", "Pose", "RayCaster", "STEP_S",
    "SensorModel", "Trace", "World", "WorldError", "load_world", "save_world", "simulate",
    "simulate_population",
    "MazeSuite", "SUITES", "is_suite", "load_suite", "load_worlds", "maze_dict",
]
