"""JIT flags of the engine in one place, and a compile cache that cannot go stale.

``kernel``: serial, cached kernels.  ``parallel_kernel``: loops with ``numba.prange``.
``inline_kernel``: small laws inlined at Numba-IR level into the loops that call them.
``error_model="numpy"`` removes Python's division-by-zero checks from the hot loops (a zero
divisor gives inf/nan, caught by the run's blow-up checks).  No ``fastmath``: results must not
depend on reassociation, so a run is bitwise reproducible and identical across thread counts.

Numba's on-disk cache only notices edits to the file that holds a function, not to the
functions it calls in other files.  The engine's kernels call across modules, so the cache lives
in a folder named after a hash of the kernel modules' sources (and of the modules they import
from): any edit to them selects a fresh folder.
Set ``NUMBA_CACHE_DIR`` to override (then clear it yourself after editing the engine).
"""

import hashlib
import os
import re
from pathlib import Path

import numba


def _kernel_sources() -> list[Path]:
    """Modules holding kernels (they import this module) and the modules they import from."""
    here = Path(__file__).parent
    chosen = {Path(__file__)}
    for path in here.glob("*.py"):
        text = path.read_text()
        if "from .jit import" in text:
            chosen.add(path)
            for name in re.findall(r"^from \.(\w+) import", text, re.MULTILINE):
                chosen.add(here / f"{name}.py")
    return sorted(p for p in chosen if p.exists())


def _cache_dir() -> str:
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in _kernel_sources())).hexdigest()[:16]
    root = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return str(root / "tabletdem" / f"numba-{numba.__version__}-{digest}")


if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = _cache_dir()

# OpenMP first: its parallel regions start far faster than TBB's, which matters with two
# regions a step (measured on 2 cores, 5,000 spheres: 2-thread efficiency 95 % with OpenMP,
# below 1 thread with TBB).  Falls back to TBB, then workqueue, where OpenMP is missing.
if not os.environ.get("NUMBA_THREADING_LAYER") and not os.environ.get(
    "NUMBA_THREADING_LAYER_PRIORITY"
):
    numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]

_flags = dict(cache=True, nogil=True, error_model="numpy")
kernel = numba.njit(**_flags)
parallel_kernel = numba.njit(parallel=True, **_flags)
inline_kernel = numba.njit(inline="always", **_flags)
