"""Parallel bonds between primary spheres (physics reference §2): the public names in one place.

The model lives in small modules, re-exported here so ``from dem.bonds import X`` keeps working:

- :mod:`dem.bond_model`: the parameter table (``B_*`` columns), :class:`Bonds`, :func:`make_bonds`;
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
    O_FORCE_I,
    O_FORCE_J,
    O_TORQUE_I,
    O_TORQUE_J,
    Bonds,
    BondTable,
    bond_table,
    make_bonds,
)
from .bond_strength import weibull_scale, weibull_strengths
from .bond_timestep import bond_critical_time_step, dimer_frequencies

__all__ = [
    "B_AREA", "B_DAMPING", "B_INERTIA", "B_POLAR", "B_RADIUS", "B_SIGMA_C", "B_SN", "B_ST",
    "B_TAU_C", "BREAK_NONE", "BREAK_SHEAR", "BREAK_TENSION", "N_BOND_OUT", "N_BOND_PARAM",
    "O_FORCE_I", "O_FORCE_J", "O_TORQUE_I", "O_TORQUE_J", "BondTable", "BondedRun", "Bonds",
    "bond_critical_time_step", "bond_forces", "bond_table", "dimer_frequencies",
    "gather_bond_forces", "integrate_bonded", "make_bonds", "weibull_scale", "weibull_strengths",
]  # fmt: skip
