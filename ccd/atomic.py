"""Atomic writes: build an output under a temporary name in the same folder, then rename it.

A failed rule must leave nothing half-written where a later rule (or a user) would take it for a
finished result. ``os.replace`` within one file system is atomic on POSIX.
"""

from __future__ import annotations

import contextlib
import os
import uuid
from pathlib import Path


def temporary_sibling(path: str | os.PathLike, tag: str | None = None) -> Path:
    """A unique name beside ``path`` (same folder, so the final rename does not cross devices)."""
    path = Path(path)
    tag = tag or uuid.uuid4().hex[:8]
    return path.with_name(f".{path.stem}_tmp{tag}{path.suffix}")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path to write; on success rename it to ``path``, on error remove it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_sibling(path)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


@contextlib.contextmanager
def atomic_paths(paths: list[str | os.PathLike]):
    """Like :func:`atomic_path` for a set of files that belong together (a shapefile's parts).

    The files are renamed in the given order, so put the one readers look for first (``.shp``) last.
    """
    paths = [Path(p) for p in paths]
    tag = uuid.uuid4().hex[:8]
    tmps = [temporary_sibling(p, tag) for p in paths]
    for p in paths:
        p.parent.mkdir(parents=True, exist_ok=True)
    try:
        yield tmps
        for tmp, final in zip(tmps, paths):
            os.replace(tmp, final)
    finally:
        for tmp in tmps:
            if tmp.exists():
                tmp.unlink()
