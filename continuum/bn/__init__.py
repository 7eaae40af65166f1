"""Baer–Nunziato two-phase finite-volume module for the surface crater (paper Fig. 6, "2D HD").

* :mod:`continuum.bn.eos` — stiffened-gas LiF (fitted to the LASL Hugoniot) and ideal gas;
* :mod:`continuum.bn.solver` — the equations, discretization, boundaries, time stepping;
* :mod:`continuum.bn.reference` / :mod:`continuum.bn.fast` — numpy and numba kernels;
* :mod:`continuum.bn.exact` — exact Riemann solver of the stiffened-gas Euler equations;
* :mod:`continuum.bn.crater` — the Fig. 6 problem, the threshold sweep;

The accuracy-vs-cost study of the thresholds lives on the orchestration side
(``xcav study accuracy SCENE --model crater``).
"""
from continuum.bn.eos import StiffenedGas, fit_stiffened_gas, gas_eos, lif_eos  # noqa: F401
from continuum.bn.solver import BNConfig, BNSolver, mixture, prim_to_cons, resolved_start  # noqa: F401
