"""Constrained Laguerre MPC on a double integrator: a step with input and rate limits.

Run: python examples/quickstart.py
"""

import numpy as np

from lagmpc import DiscreteModel, InputBounds, LaguerreMPC, StateBound
from lagmpc.sim.metrics import compute_metrics
from lagmpc.sim.plant import LinearPlant
from lagmpc.sim.simulate import simulate


def main() -> None:
    # x = [position (m), velocity (m/s)], u = acceleration (m/s^2), sampled at 0.1 s.
    plant = DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)
    bounds = InputBounds(u_min=-0.5, u_max=0.5, du_min=-0.1, du_max=0.1)
    speed_limit = StateBound(G=[[0.0, 1.0]], lower=-0.3, upper=0.3, names=("velocity",))
    mpc = LaguerreMPC(plant, a=0.6, N=6, Np=60, R=0.05, input_bounds=bounds,
                      state_bounds=[speed_limit], constraint_instants=15)
    result = simulate(mpc, LinearPlant(plant), lambda t: np.ones((t.size, 1)), duration=20.0)
    m = compute_metrics(result, bounds, channels=(0,), transient=10.0)
    print(f"{result.message}; final position {result.outputs[-1, 0]:.4f} m")
    print(f"peak velocity {np.abs(result.states[:, 1]).max():.3f} m/s (limit 0.3)")
    print(f"steps on an input/rate bound: {m.steps_on_bounds[0]:.0%}, "
          f"QP non-converged: {m.qp_nonconverged}, max bound violation {m.max_violation:.1e}")


if __name__ == "__main__":
    main()
