"""Fly lagmpc in RotorPy (``rotorpy==3.0.0``, ``pip install lagmpc[rotorpy]``).

Conventions
-----------
lagmpc (the seed paper): world NED, body FRD, ZYX Euler angles ``[phi, theta, psi]``, state
``X = [x, y, z, xd, yd, zd, phi, theta, psi, phid, thetad, psid]``
(:data:`~lagmpc_quadrotor.vehicle.linearize.STATE_NAMES`; *Euler-angle* rates), input
``u = [T - m g, tau_phi, tau_theta, tau_psi]`` (N, N m), rotor speeds in rpm.

RotorPy: world z up (gravity along ``-z``), body FLU, attitude quaternion ``q = [i, j, k, w]``
(body to world), body rates ``state['w']`` (rad/s, FLU), collective thrust ``cmd_thrust`` (N)
and body moments ``cmd_moment`` (N m, FLU), rotor speeds in rad/s.

The two are related by the 180 degree rotation about x, ``M = diag(1, -1, -1)``, applied to the
world *and* the body frame: RotorPy's world axes are ``(x, -y, -z)`` of ours (x north, y west,
z up; RotorPy does not name its horizontal axes) and its body axes are ``(x_b, -y_b, -z_b)``.
Hence ``R_rotorpy = M R M``, RotorPy's ZYX Euler angles are ``(phi, -theta, -psi)``, body rates
``(p, -q, -r)``, moments ``(tau_phi, -tau_theta, -tau_psi)`` and rotor ``i`` sits at ``M r_i``
with reaction-torque direction ``-s_i``. The hover linearisations agree: ours
``xdd = -g theta, ydd = g phi``; RotorPy's ``xdd = g theta', ydd' = -g phi'``.

Contents
--------
* conversions (each with its inverse): :func:`euler_to_quaternion`,
  :func:`quaternion_to_euler`, :func:`euler_rates_to_body_rates`,
  :func:`body_rates_to_euler_rates`, :func:`state_to_rotorpy`, :func:`state_from_rotorpy`,
  :func:`wrench_to_rotorpy`, :func:`wrench_from_rotorpy`, :func:`quad_params_from`,
  :func:`params_from_quad_params`;
* :class:`RotorPyTrajectory`: a lagmpc trajectory as a RotorPy trajectory (``update(t)``);
* :class:`LagMPCController`: any lagmpc controller as a RotorPy controller
  (``update(t, state, flat_output)``), run at its own sampling period with a zero-order hold;
* :class:`ScenarioWindProfile`: our mean wind + Dryden gusts as a RotorPy wind profile (the
  same realisation in both simulators); :func:`aero_from_linear_drag`: our linear drag
  coefficient as RotorPy's rotor drag;
* :class:`RotorTelemetry`: the delivered wrench from RotorPy's rotor speeds, the lag states
  of an actuator-aware design flown by :class:`LagMPCController` in RotorPy's own loop;
* :mod:`.baselines`: the geometric (Lee), geometric-integral (Goodarzi), INDI (Smeur) and
  L1-geometric (L1Quad) controllers; :mod:`.disturbed`: RotorPy's Multirotor with an external
  wrench, rotor efficiencies and seeded motor noise; :mod:`.flight`: a lean flight loop for
  any RotorPy controller (delay line, safety exits);
* :class:`RotorPyPlant`: RotorPy's ``rotorpy.vehicles.multirotor.Multirotor`` as a lagmpc
  :class:`~lagmpc.sim.protocols.Plant` (``reset``, ``state``, ``step(u)``, ``dt``), so
  :func:`~lagmpc.sim.simulate.simulate` and every scenario command run on it
  (``--set plant=rotorpy``).

Examples
--------
Our controller in RotorPy's own loop (10 Hz controller, 100 Hz simulator, zero-order hold)::

    from rotorpy.environments import Environment
    from rotorpy.vehicles.multirotor import Multirotor
    from lagmpc_quadrotor.rotorpy import (LagMPCController, RotorPyTrajectory,
                                             quad_params_from, state_to_rotorpy)
    params = QuadrotorParams(motor_time_constant=0.005, frame="x")
    traj = Helix()
    mpc = LaguerreMPC(discrete_hover_model(params, 0.1), a=0.5, N=10, Np=100, Q=np.eye(4),
                      R=0.1, input_bounds=input_bounds(params), preview=True)
    vehicle = Multirotor(quad_params_from(params), control_abstraction="cmd_ctbm",
                         initial_state=state_to_rotorpy(np.zeros(12), params))
    env = Environment(vehicle=vehicle, controller=LagMPCController(mpc, params, traj),
                      trajectory=RotorPyTrajectory(traj), sim_rate=100)
    result = env.run(t_final=30, terminate=False)

The same run through lagmpc's harness (same metrics as our plants)::

    lagmpc simulate paper-helix --set plant=rotorpy --set vehicle.motor_time_constant=0.005
"""

from ._adapters import LagMPCController, RotorPyPlant, RotorPyTrajectory, ScenarioWindProfile
from ._frames import (
    RPM_TO_RAD_S,
    body_rates_to_euler_rates,
    euler_rates_to_body_rates,
    euler_to_quaternion,
    quaternion_to_euler,
    state_from_rotorpy,
    state_to_rotorpy,
    wrench_from_rotorpy,
    wrench_to_rotorpy,
)
from ._params import (
    RotorPyAero,
    aero_from_linear_drag,
    params_from_quad_params,
    quad_params_from,
    rotor_order,
)
from ._telemetry import RotorTelemetry

__all__ = [
    "RPM_TO_RAD_S",
    "LagMPCController",
    "RotorPyAero",
    "RotorPyPlant",
    "RotorPyTrajectory",
    "RotorTelemetry",
    "ScenarioWindProfile",
    "aero_from_linear_drag",
    "body_rates_to_euler_rates",
    "euler_rates_to_body_rates",
    "euler_to_quaternion",
    "params_from_quad_params",
    "quad_params_from",
    "quaternion_to_euler",
    "rotor_order",
    "state_from_rotorpy",
    "state_to_rotorpy",
    "wrench_from_rotorpy",
    "wrench_to_rotorpy",
]

