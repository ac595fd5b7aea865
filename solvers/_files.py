"""File helpers shared by the solvers: atomic writes and validated netCDF opening.

The solvers know nothing of the CCD hub (``ccd/``), so they keep their own copy of the rule that a
failed write never leaves a half-written file: everything is written to a hidden temporary name in
the target's folder and renamed over the target (``os.replace``, atomic on POSIX file systems).
"""

from __future__ import annotations

import os
import uuid
from pathlib import Path

import xarray as xr


# the per-building row ranges of the OCM model and response files (``<dim>_start``, ``<dim>_count``);
# CF's ``sample_dimension`` is not used, because it declares a discrete sampling geometry (CF 1.8
# section 9.3.3), which needs a featureType these files do not have (cfchecks: error 9.4)
RAGGED_COMMENT = ("contiguous ragged layout: the building's rows of dimension {dim} are "
                  "{dim}_start to {dim}_start + {dim}_count - 1")


def temporary_name(path: Path) -> Path:
    """A hidden, unique name beside ``path`` (same folder, so the rename stays atomic)."""
    return path.with_name(f".{path.name}.tmp{uuid.uuid4().hex[:8]}")


def atomic_write(path, write) -> Path:
    """Call ``write(tmp)`` to write a temporary file beside ``path``, then rename it over ``path``;
    on any error the temporary file is removed and ``path`` is untouched."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_name(path)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    def write(tmp):
        with open(tmp, "wb") as f:
            f.write(data)
    return atomic_write(path, write)


def write_netcdf_atomic(ds: xr.Dataset, path, encoding: dict | None = None) -> Path:
    """Write ``ds`` as NETCDF4 to ``path`` atomically."""
    return atomic_write(
        path, lambda tmp: ds.to_netcdf(tmp, format="NETCDF4", encoding=encoding))


def open_netcdf_checked(path, what: str, required, fix: str, decode_times: bool = True) -> xr.Dataset:
    """Open ``path`` (loaded into memory) and check that it holds the ``required`` variables.

    Errors (ValueError) name the file and, for a missing file or missing variables, ``fix``;
    ``what`` names the kind of file (``"particle file"``).
    """
    path = Path(path)
    if not path.exists():
        raise ValueError(f"{path}: {what} does not exist -- fix: {fix}")
    try:
        with xr.open_dataset(path, engine="netcdf4", decode_times=decode_times) as ds:
            ds = ds.load()
    except Exception as exc:
        raise ValueError(f"{path}: cannot read the {what} as netCDF ({exc}) -- fix: {fix}") from exc
    missing = [k for k in required if k not in ds.variables]
    if missing:
        raise ValueError(f"{path}: variables {missing[:8]} are missing from the {what} -- fix: {fix}")
    return ds
