"""ggopt: design optimization of gravity-gradient satellites with damped, hinged booms.

After B. Etkin, "Dynamics of Gravity-Oriented Orbiting Systems with Application
to Passive Stabilization". The physics lives in :mod:`ggopt.core`.
"""

__version__ = "0.1.0"
