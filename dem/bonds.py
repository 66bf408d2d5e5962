"""Parallel bonds between primary spheres (physics reference §2): the public names in one place.

The model lives in small modules, re-exported here so ``from dem.bonds import X`` keeps working:

- :mod:`dem.bond_model`: parameter sets (``SET_*``), the state row (``S_*``), the expanded
  parameter table (``B_*`` columns), :class:`Bonds`, :func:`make_bonds`;
- :mod:`dem.bond_kernels`: the compiled update/failure kernel :func:`bond_forces` (the model's
  equations are in its module docstring) and :func:`gather_bond_forces`;
- :mod:`dem.bond_timestep`: :func:`bond_critical_time_step`, :func:`dimer_frequencies`;
- :mod:`dem.bond_strength`: per-bond strength scatter, :func:`weibull_strengths`;
- :mod:`dem.bond_driver`: :func:`integrate_bonded`, a bonds-only test driver.

Bonds act inside the engine's step loop through ``Simulation(bonds=...)``.
"""

from .bond_driver import BondedRun, integrate_bonded
from .bond_kernels import bond_forces, gather_bond_forces
from .bond_model import (
    B_AREA,
    B_DAMPING,
    B_INERTIA,
    B_POLAR,
    B_RADIUS,
    B_SIGMA_C,
    B_SN,
    B_ST,
    B_TAU_C,
    BREAK_NONE,
    BREAK_SHEAR,
    BREAK_TENSION,
    N_BOND_OUT,
    N_BOND_PARAM,
    N_BOND_STATE,
    N_SET_PARAM,
    O_FORCE_I,
    O_TORQUE_J,
    S_BREAK_MODE,
    S_BREAK_POS,
    S_BREAK_STEP,
    S_FN,
    S_FS,
    S_MB,
    S_MT,
    SET_DAMPING,
    SET_LAMBDA,
    SET_SIGMA_C,
    SET_SN,
    SET_ST,
    SET_TAU_C,
    Bonds,
    BondTable,
    bond_geometry,
    bond_table,
    make_bonds,
)
from .bond_strength import weibull_scale, weibull_strengths
from .bond_timestep import bond_critical_time_step, dimer_frequencies

__all__ = [
    "BREAK_NONE", "BREAK_SHEAR", "BREAK_TENSION", "B_AREA", "B_DAMPING", "B_INERTIA", "B_POLAR",
    "B_RADIUS", "B_SIGMA_C", "B_SN", "B_ST", "B_TAU_C", "BondTable", "BondedRun", "Bonds",
    "N_BOND_OUT", "N_BOND_PARAM", "N_BOND_STATE", "N_SET_PARAM", "O_FORCE_I", "O_TORQUE_J",
    "SET_DAMPING", "SET_LAMBDA", "SET_SIGMA_C", "SET_SN", "SET_ST", "SET_TAU_C", "S_BREAK_MODE",
    "S_BREAK_POS", "S_BREAK_STEP", "S_FN", "S_FS", "S_MB", "S_MT", "bond_critical_time_step",
    "bond_forces", "bond_geometry", "bond_table", "dimer_frequencies", "gather_bond_forces",
    "integrate_bonded", "make_bonds", "weibull_scale", "weibull_strengths",
]  # fmt: skip
