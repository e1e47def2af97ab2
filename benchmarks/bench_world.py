"""Speed of the world's plants against the physics-only floor, measured in the same run.

Prints, in microseconds per physics step (best of ``--repeats`` interleaved runs):
- the physics-only floor: the same robot and dt, constant torques, one torque command, one
  ``stepSimulation`` and one joint-state read per step (:func:`hil.world.physics_floor`);
- ``PyBulletPlant.step`` at rest, driving straight and on an arc, and its ratio to the floor;
- ``IdealPlant.step``;
and the real-time factor of each (simulated time over wall time).

Run: ``python benchmarks/bench_world.py [--steps N] [--repeats R] [--dt S]``.
"""

from __future__ import annotations

import argparse
import time

from hil.world.ideal_plant import IdealPlant
from hil.world.params import PlantParams
from hil.world.physics_floor import physics_floor
from hil.world.pybullet_plant import PyBulletPlant

# (label, voltages [V] for the PyBullet plant, wheel-speed setpoints [rad/s] for the ideal one)
CASES = (
    ("at rest", (0.0, 0.0), (0.0, 0.0)),
    ("straight", (3.0, 3.0), (15.0, 15.0)),
    ("arc", (2.0, 3.0), (10.0, 15.0)),
)


def time_plant(plant, voltage, setpoint, steps: int) -> float:
    """Wall time of ``steps`` plant steps after a short warm-up [s]."""
    with plant:
        plant.actuate(voltage, setpoint)
        for _ in range(200):
            plant.step()
        start = time.perf_counter()
        for _ in range(steps):
            plant.step()
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="steps per timing")
    parser.add_argument("--repeats", type=int, default=5, help="interleaved repetitions")
    parser.add_argument("--dt", type=float, default=1.0 / 1024.0, help="physics period [s]")
    args = parser.parse_args()
    params, dt, steps = PlantParams(), args.dt, args.steps
    best: dict[str, float] = {}

    def record(name: str, seconds: float) -> None:
        best[name] = min(best.get(name, float("inf")), seconds / steps)

    for _ in range(args.repeats):
        record("floor", physics_floor(params.robot, dt, steps).seconds)
        for label, voltage, setpoint in CASES:
            record(
                f"pybullet {label}", time_plant(PyBulletPlant(params, dt), voltage, setpoint, steps)
            )
            record(f"ideal {label}", time_plant(IdealPlant(params, dt), voltage, setpoint, steps))

    floor = best["floor"]
    print(f"dt = {dt:.6g} s, {steps} steps x {args.repeats} repeats (best of)")
    print(f"{'':28s}{'us/step':>10s}{'x floor':>10s}{'x real time':>14s}")
    for name, per_step in best.items():
        label = "physics-only floor" if name == "floor" else name
        ratio = f"{per_step / floor:10.3f}" if name.startswith("pybullet") else f"{'':10s}"
        print(f"{label:28s}{per_step * 1e6:10.2f}{ratio}{dt / per_step:14.0f}")


if __name__ == "__main__":
    main()
