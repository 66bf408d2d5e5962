"""Analyses of compaction and diametral-compression runs (plain numpy on positions, radii and
:class:`dem.contacts.ContactNetwork` arrays, so they work on a live run or on stored snapshots).

SI units throughout (m, N, Pa, J, s); stresses and normal forces are **compression-positive**.

Modules: :mod:`.tablet_strength` (tensile strength, tablet volume and density, Heckel/Kawakita,
elastic recovery, work, Janssen), :mod:`.break_detection`, :mod:`.compaction_stages`,
:mod:`.coordination`, :mod:`.particle_stress` (Love-Weber), :mod:`.force_chains` (Peters et al.
2005, Radjai strong network), :mod:`.density_field` (voxel and coarse-grained solid fraction).
"""
