"""JIT flags of the engine in one place.

``kernel``: serial, cached, inlined helpers and small kernels.  ``parallel_kernel``: loops with
``numba.prange``.  No ``fastmath``: results must not depend on reassociation, so that a run is
bitwise reproducible for a given seed and identical across thread counts (the parallel loops
never reduce into shared memory; see ``dem/forces.py``).
"""

import numba

kernel = numba.njit(cache=True, nogil=True)
parallel_kernel = numba.njit(cache=True, nogil=True, parallel=True)
