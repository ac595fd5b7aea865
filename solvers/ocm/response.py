"""The SRA response file (netCDF4), written by ``python -m solvers.ocm run``.

=========== ==================== =========================================================
dimension   variable             meaning (units)
=========== ==================== =========================================================
building    bid                  building id (same order as the model file)
            drift_max            max over time and storeys of the inter-storey drift angle
                                 ``|(du_x, du_y)| / h`` (vector, rad)
            drift_max_x/_y       the same per building axis (rad)
            roof_drift_max       max over time of ``|u_roof| / H`` (vector, rad): the study's
                                 ``r = max|u| / h``; roof_drift_max_x/_y per axis
            t_peak               time of roof_drift_max (s)
            height, storeys      building height (m), storeys
            angle, centroid_x/y  building axes and position (rad, m) for plots
            T1_x, T1_y           first elastic periods of the model (s)
            failures             record steps whose Newton iterations did not converge even
                                 with 2**max_level sub-steps (accepted, counted)
            floor_start/count    rows of the building's floors in the ``floor`` dimension
floor       floor_level          1..n (floor i is the top of storey i); floor_z (m)
            storey_drift_max     max vector drift angle of the storey below the floor (rad)
            storey_drift_max_x/y per building axis
            disp_peak            (floor, direction) floor displacement at t_peak, CRS axes (m)
            residual             (floor, direction) displacement at the end, CRS axes (m)
            disp                 (floor, direction, time) floor displacement relative to the
                                 ground in CRS axes east/north (m, float32), every ``output_dt``
direction   direction            0 east, 1 north (``flag_values`` / ``flag_meanings``)
member      member_building ...  member-level model only: one row per member of the lumped
                                 frames (building row, direction, kind, level, line), its
                                 largest end rotations and shear deformation and the times its
                                 springs first yielded (the hinge sequence; NaN: never)
time        time                 s from the start of the ground-motion window (every k-th record
                                 step); a CF time coordinate ``seconds since`` the window's first
                                 sample in UTC when the record states its time (K-NET)
=========== ==================== =========================================================

Global attributes: ``motion`` (files, format, PGA, scale factor, baseline), ``solver_options``
(JSON), ``reduction`` (one line on the condensation), ``history``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import xarray as xr

from solvers._files import RAGGED_COMMENT, open_netcdf_checked, write_netcdf_atomic

BUILDING_OUT = {
    "drift_max": ("rad", "max inter-storey drift angle (vector)"),
    "drift_max_x": ("rad", "max inter-storey drift angle along building x"),
    "drift_max_y": ("rad", "max inter-storey drift angle along building y"),
    "roof_drift_max": ("rad", "max roof drift angle |u_roof| / H (vector)"),
    "roof_drift_max_x": ("rad", "max roof drift angle along building x"),
    "roof_drift_max_y": ("rad", "max roof drift angle along building y"),
    "t_peak": ("s", "time of roof_drift_max"), "height": ("m", "building height"),
    "storeys": ("1", "storeys"), "angle": ("rad", "building x axis from east, ccw"),
    "centroid_x": ("m", "footprint rectangle centre, easting"),
    "centroid_y": ("m", "footprint rectangle centre, northing"),
    "T1_x": ("s", "first period along x"), "T1_y": ("s", "first period along y"),
    "failures": ("1", "record steps accepted without convergence"),
    "solver_steps": ("1", "solver steps taken (incl. sub-steps)"),
}


MEMBER_OUT = {
    "building": ("1", "row of the building (building dimension)"),
    "direction": ("1", "frame direction: 0 building x, 1 building y"),
    "kind": ("1", "0 column (lumped column line), 1 beam (lumped bay)"),
    "level": ("1", "storey (columns) or floor (beams), from 1"),
    "line": ("1", "column line or bay index along the frame"),
    "rotation_max_a": ("rad", "largest end spring rotation at end a (bottom / left)"),
    "rotation_max_b": ("rad", "largest end spring rotation at end b (top / right)"),
    "shear_deformation_max": ("m", "largest shear spring deformation"),
    "yield_time_a": ("s", "time the end spring at a first reached its yield rotation (NaN: never)"),
    "yield_time_b": ("s", "time the end spring at b first reached its yield rotation (NaN: never)"),
    "shear_ultimate_time": ("s", "time the shear spring first reached its ultimate strength "
                                 "(NaN: never)"),
}


def write_response(path, out: dict, attrs: dict) -> Path:
    """Write the gathered result ``out`` (keys of the module table) atomically."""
    path = Path(path)
    nb = out["bid"].size
    data = {"bid": (("building",), out["bid"].astype(np.int32), {"units": "1",
                                                                 "long_name": "building id"})}
    for k, (u, ln) in BUILDING_OUT.items():
        data[k] = (("building",), _cf_dtype(out[k]), {"units": u, "long_name": ln})
    cnt = np.asarray(out["storeys"], np.int32)
    data["floor_start"] = (("building",), np.concatenate([[0], np.cumsum(cnt)[:-1]]).astype(np.int32),
                           {"units": "1", "long_name": "first floor row of the building",
                            "comment": RAGGED_COMMENT.format(dim="floor")})
    data["floor_count"] = (("building",), cnt, {"units": "1", "long_name": "floor rows of the building",
                                                "comment": RAGGED_COMMENT.format(dim="floor")})
    fl = {"floor_level": ("1", "floor index (1 = first floor above ground)"),
          "floor_z": ("m", "floor height above the ground"),
          "storey_drift_max": ("rad", "max drift angle of the storey below (vector)"),
          "storey_drift_max_x": ("rad", "max drift angle of the storey below, building x"),
          "storey_drift_max_y": ("rad", "max drift angle of the storey below, building y")}
    for k, (u, ln) in fl.items():
        data[k] = (("floor",), _cf_dtype(out[k]), {"units": u, "long_name": ln})
    data["disp_peak"] = (("floor", "direction"), out["disp_peak"],
                         {"units": "m", "long_name": "floor displacement at t_peak (CRS axes)"})
    data["residual"] = (("floor", "direction"), out["residual"],
                        {"units": "m", "long_name": "floor displacement at the end (CRS axes)"})
    data["disp"] = (("floor", "direction", "time"), out["disp"].astype(np.float32),
                    {"units": "m", "long_name": "floor displacement relative to the ground, "
                     "CRS axes"})
    if "members" in out:  # member-level model: one row per member of the lumped frames
        mem = out["members"]
        for k, (u, ln) in MEMBER_OUT.items():
            data[f"member_{k}"] = (("member",), _cf_dtype(mem[k]), {"units": u, "long_name": ln})
    t_attrs = {"long_name": "time from the start of the ground-motion window", "axis": "T"}
    origin = json.loads(attrs.get("motion", "{}")).get("window_start_utc")
    if origin:  # the record states its absolute time (K-NET): a CF time coordinate
        t_attrs.update(standard_name="time", calendar="standard")
        t_units = f"seconds since {origin.replace('T', ' ').rstrip('Z')}"
    else:       # no absolute time in the record: seconds from the window's start
        t_units = "s"
    ds = xr.Dataset(data, coords={
        "time": ("time", np.asarray(out["time"], np.float64), t_attrs),
        "direction": ("direction", np.array([0, 1], np.int32),
                      {"long_name": "horizontal direction (CRS axes)", "units": "1", "flag_values":
                       np.array([0, 1], np.int32), "flag_meanings": "east north"})},
        attrs={"Conventions": "CF-1.8", "title": "OCM seismic response of buildings (tsunamicity)",
               "n_buildings": np.int32(nb), **attrs})
    enc = {k: {"zlib": True, "complevel": 3} for k in data}
    # the times stay float seconds in memory (readers open with decode_times=False); on disk
    # their units say from when
    ds["time"].attrs["units"] = t_units
    enc["time"] = {"_FillValue": None, "dtype": "float64"}
    enc["direction"] = {"_FillValue": None}
    return write_netcdf_atomic(ds, path, enc)


def _cf_dtype(values) -> np.ndarray:
    """Integers as int32 (CF 1.8 has no 64-bit integers in its data types), floats as float64."""
    a = np.asarray(values)
    return a.astype(np.int32) if a.dtype.kind in "iub" else a.astype(np.float64)


def read_response(path) -> xr.Dataset:
    """Open and validate a response file (loaded into memory)."""
    return open_netcdf_checked(path, "response file",
                               ("bid", "drift_max", "roof_drift_max", "floor_start", "disp"),
                               "run run_sra (python -m solvers.ocm) again", decode_times=False)


def options_json(opt) -> str:
    return json.dumps({k: getattr(opt, k) for k in opt.__dataclass_fields__}, sort_keys=True)
