"""The SPH input contract: one netCDF file of particles (DESIGN.md, "Particles").

Variables, one value per particle along dimension ``particle`` (SI units, z up):

====== ======= =====================================================
name   units   meaning
====== ======= =====================================================
x y z  m       position
vx vy  m s-1   velocity (``vz`` too; in 2D files ``y``/``vy`` are zero
vz             and the solver works in the x-z plane)
rho    kg m-3  density (hydrostatic at start for fluid)
mass   kg      particle mass
kind   1       0 fluid, 1 boundary (fixed wall / ground / roof)
====== ======= =====================================================

Global attributes: ``dx`` (m, particle spacing), ``h`` (m, smoothing length), ``rho0`` (kg m-3),
``c0`` (m s-1, reference speed of sound), ``dim`` (2 or 3), ``boundary_method`` (``"dynamic"``:
dynamic boundary particles, Crespo et al. 2007, which obey continuity and the equation of state but
stay fixed), ``boundary_layers`` (layers of boundary particles, ``ceil(2 h / dx)`` so that a fluid
particle at a wall sees a full kernel support of boundary), ``domain_min`` / ``domain_max``
(m, 3 values each: particles that leave this box are removed and counted) and ``gravity``
(m s-2, 3 values, default (0, 0, -9.81)). Anything else (``history``, case name) is provenance.

Optional attributes written by the validation geometries (:mod:`solvers.sph.cases`) and read only by
the validation scripts, never by the solver: ``case`` (name), ``interior_min`` / ``interior_max`` (m,
the tank's inner faces), ``obstacle_min`` / ``obstacle_max`` (m, a solid box; NaN if none),
``fluid_height`` (m, initial water depth H), ``x_front`` (m, SPHERIC Test 2: the column's front).

A user or a test can build such a file by hand for any geometry with :func:`write_particle_file`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import xarray as xr

from solvers._files import open_netcdf_checked, write_netcdf_atomic

FLUID, BOUNDARY = 0, 1
FIELDS = {
    "x": ("m", "x position"), "y": ("m", "y position"), "z": ("m", "z position (up)"),
    "vx": ("m s-1", "x velocity"), "vy": ("m s-1", "y velocity"), "vz": ("m s-1", "z velocity"),
    "rho": ("kg m-3", "density"), "mass": ("kg", "particle mass"),
    "kind": ("1", "0 fluid, 1 boundary"),
}
REQUIRED_ATTRS = ("dx", "h", "rho0", "c0", "dim")


def boundary_layers_needed(h: float, dx: float) -> int:
    """Layers of dynamic boundary particles so that the kernel support 2h is covered."""
    return int(math.ceil(2.0 * h / dx - 1e-9))


def write_particle_file(path, arrays: dict[str, np.ndarray], attrs: dict) -> Path:
    """Write particles atomically. ``arrays`` holds every name of :data:`FIELDS`."""
    path = Path(path)
    missing = [k for k in FIELDS if k not in arrays]
    if missing:
        raise ValueError(f"{path}: particle arrays {missing} are missing")
    missing = [k for k in REQUIRED_ATTRS if k not in attrs]
    if missing:
        raise ValueError(f"{path}: particle attributes {missing} are missing")
    n = len(arrays["x"])
    data = {}
    for k, (units, long_name) in FIELDS.items():
        a = np.asarray(arrays[k])
        if a.shape != (n,):
            raise ValueError(f"{path}: array {k!r} has shape {a.shape}, expected ({n},)")
        a = a.astype(np.int8 if k == "kind" else np.float64)
        data[k] = ("particle", a, {"units": units, "long_name": long_name})
    attrs = dict(attrs)
    attrs.setdefault("boundary_method", "dynamic")
    attrs.setdefault("boundary_layers", boundary_layers_needed(attrs["h"], attrs["dx"]))
    attrs.setdefault("gravity", [0.0, 0.0, -9.81])
    attrs.setdefault("Conventions", "CF-1.8")
    for k, v in list(attrs.items()):
        if isinstance(v, (list, tuple, np.ndarray)):
            attrs[k] = np.asarray(v, dtype=np.float64)
        elif isinstance(v, bool):
            attrs[k] = int(v)
    return write_netcdf_atomic(xr.Dataset(data, attrs=attrs), path)


def read_particle_file(path) -> tuple[dict[str, np.ndarray], dict]:
    """Read and validate a particle file; returns (arrays, attrs) with contiguous float64 arrays."""
    path = Path(path)
    ds = open_netcdf_checked(path, "particle file", FIELDS,
                             "write it with solvers.sph.particle_file.write_particle_file (the "
                             "build_particles rule)")
    attrs = dict(ds.attrs)
    missing = [k for k in REQUIRED_ATTRS if k not in attrs]
    if missing:
        raise ValueError(f"{path}: global attributes {missing} are missing")
    arrays = {k: np.ascontiguousarray(ds[k].values.astype(np.int8 if k == "kind" else np.float64))
              for k in FIELDS}
    for k in FIELDS:
        bad = np.flatnonzero(~np.isfinite(arrays[k]))
        if bad.size:
            i = bad[0]
            raise ValueError(f"{path}: particle {i}: {k} is not finite")
    bad = np.flatnonzero((arrays["kind"] != FLUID) & (arrays["kind"] != BOUNDARY))
    if bad.size:
        raise ValueError(f"{path}: particle {bad[0]}: kind {arrays['kind'][bad[0]]} is not 0 or 1")
    bad = np.flatnonzero((arrays["rho"] <= 0) | (arrays["mass"] <= 0))
    if bad.size:
        raise ValueError(f"{path}: particle {bad[0]}: density and mass must be positive")
    if int(attrs["dim"]) not in (2, 3):
        raise ValueError(f"{path}: attribute dim={attrs['dim']} must be 2 or 3")
    for k in ("dx", "h", "rho0", "c0"):
        if not float(attrs[k]) > 0:
            raise ValueError(f"{path}: attribute {k}={attrs[k]} must be positive")
    return arrays, attrs
