"""Atomic writes: every stage writes under a temporary name in the target folder and renames,
so an interrupted job never leaves a half file that a rerun would take for finished."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import xarray as xr

__all__ = ["atomic_path", "write_netcdf", "write_text"]


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; rename it to ``path`` when the block succeeds,
    delete it when it fails."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_netcdf(ds: xr.Dataset, path) -> Path:
    """``ds.to_netcdf`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp)
    return Path(path)


def write_text(text: str, path) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)
