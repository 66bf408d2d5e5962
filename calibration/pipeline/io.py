"""Atomic writes: every stage writes under a temporary name in the target folder and renames,
so an interrupted job never leaves a half file that a rerun would take for finished."""

from __future__ import annotations

import contextlib
import os
import pickle
from pathlib import Path

import xarray as xr

__all__ = ["atomic_path", "read_pickle", "write_netcdf", "write_pickle", "write_text"]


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


def write_pickle(obj, path) -> Path:
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        pickle.dump(obj, fh, protocol=pickle.HIGHEST_PROTOCOL)
    return Path(path)


def read_pickle(path):
    """Load a pickle written by :func:`write_pickle` (only files this workflow wrote)."""
    with open(path, "rb") as fh:
        return pickle.load(fh)  # noqa: S301 - our own intermediate files
