"""The :class:`Simulation`: state, set-up checks, the run loop, records and checkpoints.

Plain Python orchestration around the compiled kernels of ``dem.integrator``.  The contract
with the rest of the project is in ``docs/engine_api.md``.
"""

from __future__ import annotations

import math
import warnings

import numba
import numpy as np

from . import checkpoint
from .bond_model import make_bonds
from .bond_timestep import bond_critical_time_step
from .contact_laws import N_HIST, NORMAL_MODELS, ROLLING_MODELS
from .diagnostics import pair_stats, wall_stats
from .forces import empty_block_load
from .integrator import MODE_ADVANCE, MODE_FINISH, MODE_FORCES, STEPS
from .materials import Interaction, Material, pair_table, wall_table
from .neighbour import NeighbourList
from .rigid_bodies import RigidBodies
from .timestep import estimates
from .walls import pack_walls


class SimulationError(RuntimeError):
    """A run stopped because it became unstable or its set-up is unsafe."""


class Simulation:
    """A DEM run of spheres between analytic walls (see ``docs/engine_api.md``).

    Parameters
    ----------
    positions : (n, 3) [m]; radii : (n,) [m]; species : (n,) int into ``materials``.
    materials : list of :class:`~dem.materials.Material`.
    walls : list of ``dem.walls`` primitives.
    pair_overrides : {(name_a, name_b): Interaction} particle-particle overrides.
    time_step : [s].  gravity : (3,) [m s-2].
    normal_model : "hertz" or "eepa".  rolling_model : "none", "constant_torque" (type A) or
        "elastic_plastic" (type C).
    skin : Verlet skin [m], default 0.25 x the largest diameter.
    threads : Numba threads used by this run.
    max_overlap_fraction : a contact overlap above this fraction of the smaller radius stops
        the run (blow-up guard).
    check_interval : steps between stability and blow-up checks.
    max_stability_number : largest allowed ``omega_max dt``, with omega_max the largest
        per-particle estimate of ``dem.diagnostics.pair_stats`` (sums over a particle's
        contacts; 2 is the undamped limit of a linear oscillator, less with damping).
    bonds : ``dem.bonds.Bonds`` between particles (members), or None.
    bodies : ``dem.rigid_bodies.RigidBodies``: the particles are then the bodies' member
        spheres (``positions``, ``radii``, ``species`` must be theirs, see
        :meth:`from_bodies`; velocities come from the bodies).  The run owns and advances the
        given object.
    """

    def __init__(
        self,
        positions,
        radii,
        species,
        materials: list[Material],
        walls=(),
        pair_overrides: dict | None = None,
        time_step: float = 1e-6,
        gravity=(0.0, 0.0, -9.81),
        normal_model: str = "hertz",
        rolling_model: str = "none",
        skin: float | None = None,
        threads: int = 1,
        velocities=None,
        angular_velocities=None,
        max_overlap_fraction: float = 0.3,
        check_interval: int = 50,
        max_stability_number: float = 1.0,
        check_time_step: bool = True,
        bonds=None,
        bodies=None,
        _restore: bool = False,
    ):
        self.positions = np.array(positions, dtype=float, order="C").reshape(-1, 3)
        n = self.positions.shape[0]
        if n < 1:
            raise ValueError("a simulation needs at least one particle")
        self.radii = np.array(radii, dtype=float).reshape(n)
        self.species = np.array(species, dtype=np.int64).reshape(n)
        self.materials = list(materials)
        self.walls = list(walls)
        self.pair_overrides = dict(pair_overrides or {})
        if normal_model not in NORMAL_MODELS:
            raise ValueError(f"normal_model must be one of {sorted(NORMAL_MODELS)}, got {normal_model!r}")
        if rolling_model not in ROLLING_MODELS:
            raise ValueError(
                f"rolling_model must be one of {sorted(ROLLING_MODELS)}, got {rolling_model!r}"
            )
        if not np.all(np.isfinite(self.positions)):
            raise ValueError("positions must be finite")
        if not np.all(self.radii > 0):
            raise ValueError(f"radii must be > 0 m (smallest: {self.radii.min()})")
        if self.species.min() < 0 or self.species.max() >= len(self.materials):
            raise ValueError(f"species indices must be in [0, {len(self.materials) - 1}]")
        if not time_step > 0:
            raise ValueError(f"time_step must be > 0 s, got {time_step}")
        max_threads = numba.config.NUMBA_NUM_THREADS
        if not 1 <= int(threads) <= max_threads:
            raise ValueError(f"threads must be in [1, {max_threads}], got {threads}")
        self.normal_model = normal_model
        self.rolling_model = rolling_model
        self.threads = int(threads)
        self.dt = float(time_step)
        self.gravity = np.asarray(gravity, float).reshape(3)
        self.max_overlap_fraction = float(max_overlap_fraction)
        self.check_interval = int(check_interval)
        self.max_stability_number = float(max_stability_number)
        self.velocities = (np.zeros((n, 3)) if velocities is None
                           else np.array(velocities, float).reshape(n, 3))  # fmt: skip
        self.angular_velocities = (np.zeros((n, 3)) if angular_velocities is None
                                   else np.array(angular_velocities, float).reshape(n, 3))  # fmt: skip
        density = np.array([m.density for m in self.materials])[self.species]
        self.masses = density * 4.0 / 3.0 * math.pi * self.radii**3
        self.bodies = RigidBodies.empty() if bodies is None else bodies
        if bodies is not None:
            self._attach_bodies(bodies, _restore)
        self.inertia = 0.4 * self.masses * self.radii**2
        self.force = np.zeros((n, 3))
        self.torque = np.zeros((n, 3))
        self.external_force = np.zeros((n, 3))  # applied force on each particle [N], settable
        self.table = pair_table(self.materials, self.pair_overrides)
        self.wall_table = wall_table(self.materials, self.walls)
        self._packed = pack_walls(self.walls)
        nw = len(self.walls)
        self.wall_hist = np.zeros((max(n * nw, 1), N_HIST))
        self.wall_flag = np.zeros(max(n * nw, 1), np.uint8)
        self.block_load = empty_block_load(n, nw)
        self.wall_load = np.zeros((nw, 6))
        if bonds is None:
            bonds = make_bonds(np.zeros(0, np.int64), np.zeros(0, np.int64), self.radii,
                               0.0, 0.0, 0.0, 0.0)  # fmt: skip
        if bonds.n_particles != n:
            raise ValueError(f"bonds were made for {bonds.n_particles} particles, not {n}")
        self.bonds = bonds
        self.skin = float(skin) if skin is not None else 0.5 * float(self.radii.max())
        self.nl = NeighbourList(n, self.skin, float(self.radii.max()),
                                group=self.bodies.member_body if bodies is not None else None)  # fmt: skip
        self.time = 0.0
        self.step = 0
        self.stability_number = 0.0
        self.records: dict[str, list] = {}
        if check_time_step:
            self._check_time_step()
        self.nl.build(self.positions, self.radii)
        if not _restore:
            self._compute_forces()

    @classmethod
    def from_bodies(cls, bodies, materials, **kwargs) -> Simulation:
        """A run of rigid multisphere bodies (``dem.rigid_bodies.RigidBodies``); keyword
        arguments as for the constructor."""
        pos, _, _ = bodies.member_state()
        return cls(pos, bodies.member_radius, bodies.member_species, materials, bodies=bodies,
                   **kwargs)  # fmt: skip

    def _attach_bodies(self, bodies, restore: bool) -> None:
        """Check the members against the particles and take the member state from the bodies;
        member masses are the body masses (physics.md §5.2)."""
        n = self.positions.shape[0]
        if bodies.n_members != n:
            raise ValueError(f"bodies have {bodies.n_members} member spheres, the run {n} particles")
        if not np.array_equal(bodies.member_radius, self.radii):
            raise ValueError("radii must be the bodies' member radii (use Simulation.from_bodies)")
        if not np.array_equal(bodies.member_species, self.species):
            raise ValueError("species must be the bodies' member species (use Simulation.from_bodies)")
        if not restore:
            self.positions, self.velocities, self.angular_velocities = bodies.member_state()
        self.masses = bodies.mass[bodies.member_body].copy()

    # ------------------------------------------------------------------ set-up checks
    @property
    def n(self) -> int:
        return self.positions.shape[0]

    @property
    def wall_names(self) -> list[str]:
        return list(self._packed.names)

    def _impact_speed(self) -> float:
        v = float(np.sqrt((self.velocities**2).sum(1)).max())
        vw = 0.0
        for wall in self.walls:
            segs = getattr(wall.motion, "segments", None)
            if segs:
                vw = max(vw, max(float(np.linalg.norm(s[1])) for s in segs))
            elif segs is None:
                vw = max(vw, wall.motion.max_speed)
        gh = math.sqrt(2 * float(np.linalg.norm(self.gravity)) * float(np.ptp(self.positions[:, 2])))
        return max(2 * v, v + vw, gh, 1e-3)

    def critical_time_steps(self) -> dict:
        """Estimates [s]: Rayleigh, Hertz contact time at the expected impact speed, and the
        linear stability limit of the stiffest current contact (``inf`` without contacts)."""
        est = estimates(self.radii, self.species, self.materials, self.table, self._impact_speed(),
                        eepa=self.normal_model == "eepa")  # fmt: skip
        w2 = self._stats()[2]
        est["stiffest_contact"] = 2.0 / math.sqrt(w2) if w2 > 0 else math.inf
        return est

    def _check_time_step(self) -> None:
        est = estimates(self.radii, self.species, self.materials, self.table, self._impact_speed(),
                        eepa=self.normal_model == "eepa")  # fmt: skip
        dt = self.dt
        if dt > est["rayleigh"]:
            raise SimulationError(
                f"time_step {dt:.3e} s exceeds the Rayleigh time {est['rayleigh']:.3e} s; "
                f"use at most {0.2 * est['rayleigh']:.3e} s (20 % of it)"
            )
        for key, what in (("hertz", "a Hertz impact"), ("eepa_unloading", "EEPA unloading (k2)")):
            if key in est and dt > est[key] / 5.0:
                raise SimulationError(
                    f"time_step {dt:.3e} s resolves {what} ({est[key]:.3e} s) with fewer than "
                    f"5 steps; use at most {est[key] / 10:.3e} s"
                )
        if self.bonds.n_bonds:
            crit = bond_critical_time_step(self.radii, self.masses, self.inertia, self.bonds)
            if dt > crit["critical"]:
                raise SimulationError(
                    f"time_step {dt:.3e} s exceeds the bond springs' critical step "
                    f"{crit['critical']:.3e} s (sqrt(m / sum k), physics §2.4); use at most "
                    f"{0.3 * crit['critical']:.3e} s"
                )
        if dt > 0.4 * est["rayleigh"]:
            warnings.warn(
                f"time_step is {dt / est['rayleigh']:.0%} of the Rayleigh time (10-40 % advised)",
                stacklevel=3,
            )

    # ------------------------------------------------------------------ kernels glue
    def _kernel_args(self):
        p, nl = self._packed, self.nl
        particles = (self.positions, self.velocities, self.angular_velocities, self.force,
                     self.torque, self.radii, self.masses, self.inertia, self.species,
                     self.external_force)  # fmt: skip
        pairs = (nl.row_start, nl.pair_j, nl.jt_start, nl.jt_pair, nl.hist)
        walls = (p.kind, p.origin, p.geom, p.velocity, p.motion_kind, p.motion_table, p.servo,
                 self.wall_table, self.wall_hist, self.wall_flag, self.block_load,
                 self.wall_load)  # fmt: skip
        return particles, pairs, walls

    def _steps(self, mode: int, m: int):
        particles, pairs, walls = self._kernel_args()
        kernel = STEPS[NORMAL_MODELS[self.normal_model], ROLLING_MODELS[self.rolling_model]]
        return kernel(mode, m, self.time, self.dt, (0.5 * self.skin) ** 2, self.nl.reference,
                      particles, pairs, self.table, self.gravity, walls,
                      self.bonds.kernel_arrays(), self.bodies.kernel_arrays(), self.step)  # fmt: skip

    def _compute_forces(self) -> None:
        self._steps(MODE_FORCES, 0)

    def _advance(self, m: int) -> None:
        while m > 0:
            done, t, need = self._steps(MODE_ADVANCE, m)
            self.step += done
            m -= done
            self.time = t
            if need:
                if not np.isfinite(self.positions).all():
                    self.check()  # a SimulationError naming the particle
                self.nl.build(self.positions, self.radii)
                self._steps(MODE_FINISH, 1)
                self.step += 1
                m -= 1

    def _stats(self):
        n, nw = self.n, len(self.walls)
        count = np.zeros(n, np.int64)  # contacts per particle (both members)
        ratio = np.zeros(n)
        w2 = np.zeros(n)
        pair_stats(self.positions, self.radii, self.masses, self.species, self.nl.row_start,
                   self.nl.pair_j, self.table, NORMAL_MODELS[self.normal_model],
                   count, ratio, w2)  # fmt: skip
        wall_count = np.zeros(nw, np.int64)
        wall_ratio = np.zeros(n)  # largest wall overlap / radius, apart, to name the partner
        p = self._packed
        wall_stats(self.positions, self.radii, self.masses, self.species, p.kind, p.origin,
                   p.geom, self.wall_table, NORMAL_MODELS[self.normal_model], wall_ratio, w2,
                   wall_count)  # fmt: skip
        self._wall_ratio = wall_ratio
        return count, np.maximum(ratio, wall_ratio), float(w2.max()), wall_count, w2

    def check(self) -> None:
        """Stop with :class:`SimulationError` on NaN, excessive overlap or an unstable step."""
        bad = ~np.isfinite(self.positions).all(1) | ~np.isfinite(self.velocities).all(1)
        if bad.any():
            p = int(np.flatnonzero(bad)[0])
            raise SimulationError(
                f"step {self.step} (t = {self.time:.6e} s): particle {p} has a non-finite state; "
                f"try time_step <= {0.5 * self.dt:.3e} s"
            )
        _, ratio, w2max, _, w2 = self._stats()
        omega = math.sqrt(w2max)
        self.stability_number = max(self.stability_number, omega * self.dt)
        suggest = 0.3 / omega if omega > 0 else self.dt
        if ratio.max() > self.max_overlap_fraction:
            p = int(np.argmax(ratio))
            partner = "a wall" if self._wall_ratio[p] >= ratio[p] else "another particle"
            x, y, z = self.positions[p]
            raise SimulationError(
                f"step {self.step} (t = {self.time:.6e} s): particle {p} overlaps {partner} by "
                f"{ratio[p]:.1%} of its radius (limit {self.max_overlap_fraction:.0%}) at "
                f"({x:.3e}, {y:.3e}, {z:.3e}) m; "
                f"suggested time_step <= {min(suggest, 0.5 * self.dt):.3e} s or a softer load"
            )
        if omega * self.dt > self.max_stability_number:
            p = int(np.argmax(w2))
            raise SimulationError(
                f"step {self.step} (t = {self.time:.6e} s): contact stiffness at particle {p} "
                f"makes omega dt = {omega * self.dt:.2f} > {self.max_stability_number}; "
                f"suggested time_step <= {suggest:.3e} s"
            )

    # ------------------------------------------------------------------ public API
    def run(self, n_steps: int, record_every: int | None = None, progress: bool = False) -> None:
        """Advance ``n_steps`` steps, recording every ``record_every`` steps."""
        from tqdm import tqdm

        numba.set_num_threads(self.threads)
        target = self.step + int(n_steps)
        if record_every and not self.records:
            self._record()
        bar = tqdm(total=int(n_steps), disable=not progress, unit="step", mininterval=1.0)
        while self.step < target:
            nxt = target
            ci = self.check_interval
            nxt = min(nxt, (self.step // ci + 1) * ci)
            if record_every:
                nxt = min(nxt, (self.step // record_every + 1) * record_every)
            before = self.step
            self._advance(nxt - self.step)
            bar.update(self.step - before)
            if self.step % ci == 0 or self.step == target:
                self.check()
            if record_every and self.step % record_every == 0:
                self._record()
        bar.close()

    def _record(self) -> None:
        r = self.records
        nc = self.contact_count()
        row = {
            "time": self.time,
            "step": self.step,
            "kinetic_energy": self.kinetic_energy(),
            "n_contacts": nc,
            "coordination_number": 2.0 * nc / self.n,
            "intact_bonds": int(self.bonds.intact.sum()),
            "wall_force": self.wall_load[:, :3].copy(),
            "wall_torque": self.wall_load[:, 3:].copy(),
            "wall_position": self._packed.origin.copy(),
            "wall_velocity": self._packed.velocity.copy(),
        }
        for key, val in row.items():
            r.setdefault(key, []).append(val)

    def history(self) -> dict:
        """Records as numpy arrays (one row per record)."""
        return {k: np.asarray(v) for k, v in self.records.items()}

    def _wall_index(self, name: str) -> int:
        try:
            return self.wall_names.index(name)
        except ValueError:
            raise KeyError(f"no wall named {name!r}; walls: {self.wall_names}") from None

    def wall_force(self, name: str) -> np.ndarray:
        """Force of the particles on wall ``name`` at the last step [N]."""
        return self.wall_load[self._wall_index(name), :3].copy()

    def wall_torque(self, name: str) -> np.ndarray:
        """Torque of the particles on wall ``name`` about its origin [N m]."""
        return self.wall_load[self._wall_index(name), 3:].copy()

    def wall_position(self, name: str) -> np.ndarray:
        """Current origin of wall ``name`` [m]."""
        return self._packed.origin[self._wall_index(name)].copy()

    def wall_velocity(self, name: str) -> np.ndarray:
        return self._packed.velocity[self._wall_index(name)].copy()

    def set_wall_position(self, name: str, origin) -> None:
        """Move wall ``name`` to ``origin`` [m] at once (only safe where it touches nothing)."""
        self._packed.origin[self._wall_index(name)] = np.asarray(origin, float).reshape(3)

    def set_wall_motion(self, name: str, motion) -> None:
        """Give wall ``name`` a new motion law from now on (prescribed times are absolute)."""
        w = self._wall_index(name)
        self.walls[w].motion = motion
        old = self._packed
        new = pack_walls(self.walls)
        new.origin[:] = old.origin
        new.velocity[:] = old.velocity
        self._packed = new

    def bond_breaks(self) -> dict:
        """Broken bonds: ``i, j``, ``step``, ``time`` [s], ``mode`` (1 tension, 2 shear) and the
        bond centre ``position (k, 3)`` [m] at breakage, in bond order."""
        b = self.bonds
        k = np.flatnonzero(b.intact == 0)
        step = b.break_step[k]
        return {"bond": k, "i": b.i[k].astype(np.int64), "j": b.j[k].astype(np.int64),
                "step": step, "time": step * self.dt, "mode": b.break_mode[k],
                "position": b.break_pos[k]}  # fmt: skip

    def contacts(self):
        """The contact network now: pair contacts, intact bonds and wall contacts with their
        forces and points (:class:`dem.contacts.ContactNetwork`)."""
        from .contacts import contact_network

        return contact_network(self)

    def kinetic_energy(self) -> float:
        """Translational plus rotational kinetic energy [J] (of the bodies, in a run with bodies)."""
        if self.bodies.n_bodies:
            return self.bodies.kinetic_energy()
        return float(0.5 * (self.masses * (self.velocities**2).sum(1)).sum()
                     + 0.5 * (self.inertia * (self.angular_velocities**2).sum(1)).sum())  # fmt: skip

    def contact_count(self) -> int:
        """Particle-particle contacts with positive overlap."""
        return int(self._stats()[0].sum()) // 2

    def coordination_number(self) -> float:
        """Z = 2 N_c / N_p (particle-particle contacts only)."""
        return 2.0 * self.contact_count() / self.n

    # ------------------------------------------------------------------ checkpoints
    def save_checkpoint(self, path, attrs: dict | None = None) -> None:
        """Write the complete state, contact history and records to a netCDF file (atomic);
        ``attrs`` are extra global attributes (see :func:`checkpoint_attrs`)."""
        checkpoint.save(self, path, attrs)

    @classmethod
    def load_checkpoint(cls, path) -> Simulation:
        """Rebuild a :class:`Simulation` from :meth:`save_checkpoint`; it resumes exactly."""
        return checkpoint.load(cls, path)


def checkpoint_attrs(path) -> dict:
    """Global attributes of a checkpoint file (without loading the state)."""
    return checkpoint.attributes(path)


__all__ = ["Simulation", "SimulationError", "Interaction", "Material", "checkpoint_attrs"]
