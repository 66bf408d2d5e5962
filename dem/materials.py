"""Materials, pair interaction parameters and the mixing rules that build the kernel tables.

A :class:`Material` holds bulk properties of one species or wall (SI units).  An
:class:`Interaction` holds the parameters of one contact pair (EDEM's "interaction" table).
:func:`pair_table` turns them into the immutable ``(n_species, n_species, N_PARAM)`` float
array the Numba kernels read; :func:`wall_table` does the same per wall, ``(n_walls,
n_species, N_PARAM)``.

Mixing rules (physics reference §0):
- ``1/E* = (1-nu_i^2)/E_i + (1-nu_j^2)/E_j`` and ``1/G* = (2-nu_i)/G_i + (2-nu_j)/G_j``;
- every :class:`Interaction` field of an unlisted pair is the arithmetic mean of the two
  species' own interaction values (``Material.interaction``), unless an explicit pair override
  is given.  Walls use their own material for ``E*``/``G*`` and the wall's interaction
  (default: the particle species' own) for the rest.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np

# Column indices of the parameter tables (one row per pair).
P_EFF_YOUNG = 0  # E* [Pa]
P_EFF_SHEAR = 1  # G* [Pa]
P_DAMPING_RATIO = 2  # zeta = |ln e| / sqrt(ln^2 e + pi^2) [1]
P_STATIC_FRICTION = 3  # mu_s [1]
P_ROLLING_FRICTION = 4  # mu_r [1]
P_ROLLING_DAMPING = 5  # eta_r, type C viscous rolling damping ratio [1]
P_PULL_OFF = 6  # f0 [N], <= 0
P_SURFACE_ENERGY = 7  # Delta gamma [J m-2]
P_PLASTICITY = 8  # lambda_p [1], 0 <= lambda_p < 1
P_SLOPE_EXP = 9  # n [1]
P_TENSILE_EXP = 10  # chi [1]
P_TANGENTIAL_MULT = 11  # k_tm [1]
P_K1_OVERRIDE = 12  # k1 [N m^-n]; 0 means derived from E*
P_RESTITUTION = 13  # e [1], kept for reporting
P_SHEAR_RATIO = 14  # sqrt(4 G* / E*) = sqrt(S_t / S_n) of Hertz-Mindlin [1]
N_PARAM = 15


@dataclass(frozen=True)
class Interaction:
    """Contact-pair parameters (particle-particle or particle-wall), SI units.

    Parameters
    ----------
    restitution : coefficient of restitution e, (0, 1].
    static_friction : Coulomb sliding friction mu_s, >= 0.
    rolling_friction : rolling friction mu_r, >= 0 (dimensionless, multiplies R* |F_n|).
    rolling_damping : type-C viscous rolling damping ratio eta_r, >= 0.
    pull_off_force : EEPA constant pull-off force f0 [N], <= 0.
    surface_energy : EEPA surface energy Delta gamma [J m-2], >= 0.
    plasticity_ratio : EEPA contact plasticity ratio lambda_p in [0, 1).
    slope_exponent : EEPA loading/unloading exponent n (1 = linear, 1.5 = Hertz-like).
    tensile_exponent : EEPA adhesive-branch exponent chi.
    tangential_stiffness_multiplier : EEPA k_tm.
    stiffness : direct EEPA virgin-loading stiffness k1 [N m^-n]; 0 derives it from E*.
    """

    restitution: float = 0.5
    static_friction: float = 0.5
    rolling_friction: float = 0.0
    rolling_damping: float = 0.0
    pull_off_force: float = 0.0
    surface_energy: float = 0.0
    plasticity_ratio: float = 0.0
    slope_exponent: float = 1.5
    tensile_exponent: float = 1.5
    tangential_stiffness_multiplier: float = 1.0
    stiffness: float = 0.0

    def __post_init__(self):
        checks = {
            "restitution": (0.0, 1.0, False, True),
            "static_friction": (0.0, math.inf, True, False),
            "rolling_friction": (0.0, math.inf, True, False),
            "rolling_damping": (0.0, math.inf, True, False),
            "pull_off_force": (-math.inf, 0.0, False, True),
            "surface_energy": (0.0, math.inf, True, False),
            "plasticity_ratio": (0.0, 1.0, True, False),
            "slope_exponent": (1.0, 3.0, True, True),
            "tensile_exponent": (1.0, 3.0, True, True),
            "tangential_stiffness_multiplier": (0.0, math.inf, True, False),
            "stiffness": (0.0, math.inf, True, False),
        }
        for name, (lo, hi, lo_in, hi_in) in checks.items():
            v = getattr(self, name)
            ok = (v >= lo if lo_in else v > lo) and (v <= hi if hi_in else v < hi)
            if not ok or not math.isfinite(v):
                lb = "[" if lo_in else "("
                rb = "]" if hi_in else ")"
                raise ValueError(
                    f"interaction field '{name}' = {v!r} is outside the allowed range "
                    f"{lb}{lo}, {hi}{rb}"
                )

    def mean(self, other: Interaction) -> Interaction:
        """Arithmetic mean of every field (the default mixing rule)."""
        return Interaction(
            **{f.name: 0.5 * (getattr(self, f.name) + getattr(other, f.name)) for f in fields(self)}
        )

    def updated(self, **changes) -> Interaction:
        return replace(self, **changes)

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Material:
    """Bulk material of a particle species or a wall.

    Parameters
    ----------
    name : species name used in configs and outputs.
    density : solid density [kg m-3].
    shear_modulus : G [Pa].
    poisson_ratio : nu, in [0, 0.5).
    interaction : this species' own interaction values, used by the mixing rule.
    """

    name: str
    density: float
    shear_modulus: float
    poisson_ratio: float
    interaction: Interaction = field(default_factory=Interaction)

    def __post_init__(self):
        if not (self.density > 0 and math.isfinite(self.density)):
            raise ValueError(f"material '{self.name}': density must be > 0 kg m-3")
        if not (self.shear_modulus > 0 and math.isfinite(self.shear_modulus)):
            raise ValueError(f"material '{self.name}': shear_modulus must be > 0 Pa")
        if not (0.0 <= self.poisson_ratio < 0.5):
            raise ValueError(f"material '{self.name}': poisson_ratio must be in [0, 0.5)")

    @property
    def youngs_modulus(self) -> float:
        """E = 2 G (1 + nu) [Pa]."""
        return 2.0 * self.shear_modulus * (1.0 + self.poisson_ratio)

    @classmethod
    def from_youngs(cls, name, density, youngs_modulus, poisson_ratio, **kw) -> Material:
        return cls(name, density, youngs_modulus / (2.0 * (1.0 + poisson_ratio)), poisson_ratio, **kw)


def effective_moduli(a: Material, b: Material) -> tuple[float, float]:
    """Return (E*, G*) [Pa] of two materials (Hertz-Mindlin mixing, physics §0)."""
    inv_e = (1 - a.poisson_ratio**2) / a.youngs_modulus + (1 - b.poisson_ratio**2) / b.youngs_modulus
    inv_g = (2 - a.poisson_ratio) / a.shear_modulus + (2 - b.poisson_ratio) / b.shear_modulus
    return 1.0 / inv_e, 1.0 / inv_g


def damping_ratio(restitution: float) -> float:
    """zeta = |ln e| / sqrt(ln^2 e + pi^2) (physics §0); 0 for e = 1."""
    if restitution >= 1.0:
        return 0.0
    le = math.log(restitution)
    return -le / math.sqrt(le * le + math.pi**2)


def _row(a: Material, b: Material, it: Interaction) -> np.ndarray:
    row = np.zeros(N_PARAM)
    row[P_EFF_YOUNG], row[P_EFF_SHEAR] = effective_moduli(a, b)
    row[P_DAMPING_RATIO] = damping_ratio(it.restitution)
    row[P_STATIC_FRICTION] = it.static_friction
    row[P_ROLLING_FRICTION] = it.rolling_friction
    row[P_ROLLING_DAMPING] = it.rolling_damping
    row[P_PULL_OFF] = it.pull_off_force
    row[P_SURFACE_ENERGY] = it.surface_energy
    row[P_PLASTICITY] = it.plasticity_ratio
    row[P_SLOPE_EXP] = it.slope_exponent
    row[P_TENSILE_EXP] = it.tensile_exponent
    row[P_TANGENTIAL_MULT] = it.tangential_stiffness_multiplier
    row[P_K1_OVERRIDE] = it.stiffness
    row[P_RESTITUTION] = it.restitution
    row[P_SHEAR_RATIO] = math.sqrt(4.0 * row[P_EFF_SHEAR] / row[P_EFF_YOUNG])
    return row


def pair_interaction(
    materials: list[Material], i: int, j: int, overrides: dict | None = None
) -> Interaction:
    """The interaction used between species i and j (override, else mean of both)."""
    overrides = overrides or {}
    names = (materials[i].name, materials[j].name)
    for key in (names, names[::-1]):
        if key in overrides:
            return overrides[key]
    return materials[i].interaction.mean(materials[j].interaction)


def pair_table(materials: list[Material], overrides: dict | None = None) -> np.ndarray:
    """Particle-particle parameter table, shape (n_species, n_species, N_PARAM).

    ``overrides`` maps ``(name_a, name_b)`` to an :class:`Interaction` (order-free).
    """
    names = [m.name for m in materials]
    for key in overrides or {}:
        for nm in key:
            if nm not in names:
                raise ValueError(f"interaction override names unknown species '{nm}'; known: {names}")
    ns = len(materials)
    table = np.zeros((ns, ns, N_PARAM))
    for i in range(ns):
        for j in range(ns):
            table[i, j] = _row(materials[i], materials[j], pair_interaction(materials, i, j, overrides))
    return table


def wall_table(materials: list[Material], walls: list) -> np.ndarray:
    """Particle-wall parameter table, shape (n_walls, n_species, N_PARAM).

    Each wall has ``.material`` (a :class:`Material`) and ``.interactions``: a dict from species
    name (or ``"*"``) to :class:`Interaction`; unlisted species use their own interaction.
    """
    nw, ns = len(walls), len(materials)
    table = np.zeros((max(nw, 1), ns, N_PARAM))
    for w, wall in enumerate(walls):
        inter = getattr(wall, "interactions", None) or {}
        for s, mat in enumerate(materials):
            it = inter.get(mat.name, inter.get("*", mat.interaction))
            table[w, s] = _row(mat, wall.material, it)
    return table
