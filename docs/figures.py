"""Regenerate the pictures the README and docs show: python docs/figures.py

Each picture comes from the shipped code and worlds, noise seed 0, so anyone can
check it. Writes into docs/img/.
"""

from __future__ import annotations

from pathlib import Path

from khepsim import Braitenberg, load_world, simulate
from khepsim.plot import plot_sensor_response, plot_trace

ROOT = Path(__file__).resolve().parents[1]
IMG = ROOT / "docs" / "img"


def main() -> None:
    IMG.mkdir(parents=True, exist_ok=True)
    plot_sensor_response(IMG / "sensor_response.png")
    world = load_world(ROOT / "worlds" / "training.json")
    trace = simulate(world, Braitenberg(), steps=3000, seed=0)
    plot_trace(world, trace, IMG / "braitenberg_training.png")
    print(f"wrote {IMG}")


if __name__ == "__main__":
    main()
