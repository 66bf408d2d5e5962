"""Shared loop of the plate-crushing tests (imported by test_cluster_crush and
test_multisphere_crush; tests/dem is on the path)."""


def crush_until_broken(sim, n_steps: int, every: int, n_bonds: int) -> None:
    """Run a plate-crushing test (upper plate = wall 1) in chunks, recording every ``every``
    steps, until ``n_steps`` or until the load has collapsed (below 10 % of its peak) with more
    than 20 % of the ``n_bonds`` bonds broken."""
    while sim.step < n_steps:
        sim.run(min(50 * every, n_steps - sim.step), record_every=every)
        f = sim.history()["wall_force"][:, 1, 2]
        if f[-1] < 0.1 * f.max() and sim.bonds.intact.sum() < 0.8 * n_bonds:
            break
