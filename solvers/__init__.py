"""Numba solvers: SPH tsunami (``solvers.sph``) and OCM seismic response (``solvers.ocm``).

Solvers know nothing of Snakemake, GIS or the CCD: they read and write their own documented files.

Numba's on-disk cache (``cache=True``) is keyed by the source file of each compiled function only: a
kernel that inlines a function of another module (the OCM kernel calls ``takeda.walk``) keeps its
stale machine code after that other module changes (numba issue #6845). So the cache of these
solvers lives in a directory named by a hash of the sources of all their modules that use numba,
``solvers/__pycache__/numba-<hash>`` (or ``$NUMBA_CACHE_DIR/tsunamicity-<hash>`` when the user
sets a cache directory): any source change compiles afresh, an unchanged tree reuses the cache.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def _set_numba_cache_dir() -> None:
    here = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(here.rglob("*.py")):
        text = path.read_bytes()
        if b"numba" not in text:  # only the compiled modules decide the cache's validity
            continue
        digest.update(str(path.relative_to(here)).encode())
        digest.update(text)
    tag = digest.hexdigest()[:16]
    base = os.environ.get("NUMBA_CACHE_DIR")
    cache = Path(base) / f"tsunamicity-{tag}" if base else here / "__pycache__" / f"numba-{tag}"
    try:
        cache.mkdir(parents=True, exist_ok=True)
    except OSError:  # read-only install: numba falls back to its own user-wide locator
        return
    from numba.core import config
    config.CACHE_DIR = str(cache)


_set_numba_cache_dir()
