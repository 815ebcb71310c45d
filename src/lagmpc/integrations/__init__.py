"""Adapters to other people's software (optional extras; import the submodule you need).

* :mod:`lagmpc.integrations.rotorpy`: fly lagmpc controllers in RotorPy (``pip install
  lagmpc[rotorpy]``), and RotorPy as a :class:`~lagmpc.sim.plant.Plant` for
  :func:`~lagmpc.sim.simulate.simulate`.
"""
