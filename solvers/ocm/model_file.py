"""The OCM model file: member-level skeletons of many buildings in one netCDF4 file.

Layout (CF contiguous ragged arrays: the rows of building ``b`` in a per-storey, per-node, per-member
or per-grid-line variable are ``<dim>_start[b] : <dim>_start[b] + <dim>_count[b]``):

=================== ============ ===========================================================
dimension           variable     meaning (units)
=================== ============ ===========================================================
building            bid          building id (the CCD ``bid``)
                    angle        building x axis (long side) from east, counter-clockwise (rad)
                    centroid_x/y centre of the footprint's minimum rotated rectangle, CRS (m)
                    lx, ly       rectangle sides along the building axes, lx >= ly (m)
                    area         footprint area (m2); height (m); storeys (1)
                    T_code       design period 0.02 H (s); Rt, C0, Z: design coefficients
                    Dc, Db, bb   column side, beam depth and width (m)
                    drift_ratio  max design storey drift / limit (<= 1 passes)
                    beam_moment_ratio, column_moment_ratio: demand / allowable (<= 1)
                    column_beam_ratio  min sum My,col / sum My,beam at joints (>= 1)
                    Qu_ratio     min Q_u / (D_s F_es Q_ud) (>= 1); Fs, Ds: its factors
                    design_ok    1 when every check passed
storey              h            storey height (m); mass: floor mass on top of it (kg)
                    weight_above gravity load carried by the storey (N)
                    Ai, Q        design distribution and storey shear (N)
                    drift_x/y    design storey drift angle in building axes (rad)
grid_x, grid_y      xs, ys       column grid lines, building axes from the rectangle centre (m)
node                x y z        node coordinates, building axes (m; z up from the base)
                    level ix iy  floor index (0 = base) and grid line indices
member              kind         0 column, 1 beam along x, 2 beam along y
                    node_a/b     end nodes (indices within the building's nodes)
                    level ix iy  storey (columns) or floor (beams) index from 1, grid position
                    b D L        section width, depth, length node to node (m)
                    ra rb        rigid joint zones at node_a / node_b (m)
                    E G          Young's and shear modulus (Pa); I (m4, with slab), A (m2)
                    N            long-term axial force, compression > 0 (N)
                    at pt pw     tension steel area (m2), ratio a_t/(b d), shear steel ratio
                    Mc My        cracking / yield moment of the end springs (N m)
                    alpha_y      Sugano's yield stiffness ratio; theta_y: spring rotation at
                                 yield (rad); k_post: post-yield spring stiffness (N m/rad)
                    Qc Qsu       shear cracking / ultimate strength (N); ks: shear spring
                                 stiffness G A/(kappa L) (N/m); gamma_u shear strain at Qsu
                    ka           axial spring EA/L of columns (N/m; 0 for beams)
                    a_over_D     shear span ratio
=================== ============ ===========================================================

Global attributes: ``title``, ``conventions`` (this table in words), ``design_config`` (JSON of
every design parameter, :class:`solvers.ocm.design.DesignConfig`), ``history``, ``source``.
Formulas: :mod:`solvers.ocm.design`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import xarray as xr

from solvers._files import RAGGED_COMMENT, open_netcdf_checked, write_netcdf_atomic
from solvers.ocm.design import DesignConfig, Skeleton

BUILDING_VARS = {
    "bid": ("1", "building id (CCD bid)"), "angle": ("rad", "building x axis from east, ccw"),
    "centroid_x": ("m", "rectangle centre easting"), "centroid_y": ("m", "rectangle centre northing"),
    "lx": ("m", "footprint rectangle along x (long side)"), "ly": ("m", "rectangle along y"),
    "area": ("m2", "footprint area"), "height": ("m", "building height"),
    "storeys": ("1", "number of storeys"), "T_code": ("s", "design period 0.02 H"),
    "Rt": ("1", "vibration characteristic factor"), "C0": ("1", "standard shear coefficient"),
    "Z": ("1", "seismic zone factor"), "Dc": ("m", "column side"), "Db": ("m", "beam depth"),
    "bb": ("m", "beam width"), "drift_ratio": ("1", "max design drift / drift limit"),
    "beam_moment_ratio": ("1", "max beam moment demand / allowable"),
    "column_moment_ratio": ("1", "max column moment demand / allowable"),
    "column_beam_ratio": ("1", "min column-to-beam yield moment ratio at the joints below the "
                          "roof (NaN: no such joint)"),
    "Qu_ratio": ("1", "min ultimate lateral capacity Q_u / (D_s F_es Q_ud) over storeys"),
    "Fs": ("1", "largest stiffness-ratio factor F_s of the ultimate check"),
    "Ds": ("1", "structural characteristic factor D_s of the ultimate check"),
    "design_ok": ("1", "1 if every design check passed"),
    "nx_spans": ("1", "spans along x"), "ny_spans": ("1", "spans along y"),
}
STOREY_VARS = {"h": ("m", "storey height"), "mass": ("kg", "floor mass on top of the storey"),
               "weight_above": ("N", "gravity load carried by the storey"),
               "Ai": ("1", "design shear distribution"), "Q": ("N", "design storey shear"),
               "drift_x": ("rad", "design drift angle along x"),
               "drift_y": ("rad", "design drift angle along y")}
NODE_VARS = {"x": ("m", "node x, building axes"), "y": ("m", "node y, building axes"),
             "z": ("m", "node z above the base"), "level": ("1", "floor index (0 base)"),
             "ix": ("1", "grid line index along x"), "iy": ("1", "grid line index along y")}
MEMBER_VARS = {
    "kind": ("1", "0 column, 1 beam along x, 2 beam along y"),
    "node_a": ("1", "first node (index within the building)"), "node_b": ("1", "second node"),
    "level": ("1", "storey (columns) or floor (beams), from 1"),
    "ix": ("1", "grid position along x"), "iy": ("1", "grid position along y"),
    "b": ("m", "section width"), "D": ("m", "section depth"), "L": ("m", "length node to node"),
    "ra": ("m", "rigid zone at node_a"), "rb": ("m", "rigid zone at node_b"),
    "E": ("Pa", "Young's modulus"), "G": ("Pa", "shear modulus"),
    "I": ("m4", "second moment of area (beams with slab factor)"), "A": ("m2", "section area"),
    "N": ("N", "long-term axial force, compression > 0"), "at": ("m2", "tension steel area"),
    "pt": ("1", "tension steel ratio a_t/(b d)"), "pw": ("1", "shear reinforcement ratio"),
    "Mc": ("N m", "cracking moment"), "My": ("N m", "yield moment"),
    "alpha_y": ("1", "yield stiffness reduction (Sugano)"),
    "theta_y": ("rad", "end spring rotation at yield"),
    "k_post": ("N m rad-1", "end spring stiffness after yield"),
    "Qc": ("N", "shear cracking strength"), "Qsu": ("N", "ultimate shear strength"),
    "ks": ("N m-1", "shear spring stiffness"), "gamma_u": ("rad", "shear strain at Qsu"),
    "ka": ("N m-1", "axial spring stiffness (columns)"), "a_over_D": ("1", "shear span ratio"),
}
INT_VARS = {"bid", "storeys", "design_ok", "nx_spans", "ny_spans", "level", "ix", "iy", "kind",
            "node_a", "node_b"}


def write_models(path, skeletons: list[Skeleton], cfg: DesignConfig, history: str = "",
                 attrs: dict | None = None) -> Path:
    """Write ``skeletons`` to ``path`` atomically (module docstring)."""
    path = Path(path)
    if not skeletons:
        raise ValueError(f"{path}: no buildings to write")
    nb = len(skeletons)
    data = {}
    # int32 throughout: CF 1.8's data types have no 64-bit integers
    counts = {d: np.array([len(getattr(s, src)[key]) for s in skeletons], np.int32)
              for d, src, key in (("storey", "storey", "h"), ("node", "nodes", "x"),
                                  ("member", "members", "kind"))}
    counts["grid_x"] = np.array([s.xs.size for s in skeletons], np.int32)
    counts["grid_y"] = np.array([s.ys.size for s in skeletons], np.int32)
    for dim, cnt in counts.items():
        start = np.concatenate([[0], np.cumsum(cnt)[:-1]]).astype(np.int32)
        data[f"{dim}_start"] = (("building",), start, {"units": "1", "long_name":
                                f"first {dim} row of the building",
                                "comment": RAGGED_COMMENT.format(dim=dim)})
        data[f"{dim}_count"] = (("building",), cnt, {"units": "1", "long_name":
                                f"{dim} rows of the building",
                                "comment": RAGGED_COMMENT.format(dim=dim)})
    bvals = {k: [] for k in BUILDING_VARS}
    for s in skeletons:
        d = s.design
        row = dict(bid=s.bid, angle=s.angle, centroid_x=s.centroid[0], centroid_y=s.centroid[1],
                   lx=s.lx, ly=s.ly, area=s.area, height=s.height, storeys=s.n,
                   T_code=d["T_code"], Rt=d["Rt"], C0=d["C0"], Z=d["Z"], Dc=d["Dc"], Db=d["Db"],
                   bb=d["bb"], drift_ratio=d["drift_ratio"],
                   beam_moment_ratio=d["beam_moment_ratio"],
                   column_moment_ratio=d["column_moment_ratio"],
                   column_beam_ratio=(d["column_beam_ratio"] if math.isfinite(d["column_beam_ratio"])
                                      else math.nan),
                   Qu_ratio=d["Qu_ratio"], Fs=d["Fs"], Ds=d["Ds"], design_ok=int(bool(d["ok"])),
                   nx_spans=d["nx_spans"], ny_spans=d["ny_spans"])
        for k in BUILDING_VARS:
            bvals[k].append(row[k])
    for k, (u, ln) in BUILDING_VARS.items():
        data[k] = (("building",), np.asarray(bvals[k], np.int32 if k in INT_VARS else np.float64),
                   {"units": u, "long_name": ln})
    for dim, src, table in (("storey", "storey", STOREY_VARS), ("node", "nodes", NODE_VARS),
                            ("member", "members", MEMBER_VARS)):
        for k, (u, ln) in table.items():
            arr = np.concatenate([np.asarray(getattr(s, src)[k]) for s in skeletons])
            arr = arr.astype(np.int32 if k in INT_VARS else np.float64)
            data[f"{dim}_{k}"] = ((dim,), arr, {"units": u, "long_name": ln})
    data["grid_xs"] = (("grid_x",), np.concatenate([s.xs for s in skeletons]),
                       {"units": "m", "long_name": "column grid lines along x, building axes"})
    data["grid_ys"] = (("grid_y",), np.concatenate([s.ys for s in skeletons]),
                       {"units": "m", "long_name": "column grid lines along y, building axes"})
    gattrs = {"Conventions": "CF-1.8",
              "title": "OCM member-level models of buildings (tsunamicity arrow iii)",
              "conventions": "contiguous ragged arrays per building (<dim>_start, <dim>_count); "
                             "SI units; building axes x along the long side of the footprint's "
                             "minimum rotated rectangle, origin at its centre, z up; see "
                             "solvers/ocm/model_file.py",
              "design_config": json.dumps(cfg.as_dict(), sort_keys=True),
              "history": history, "source": "tsunamicity solvers.ocm.design", "n_buildings": np.int32(nb)}
    gattrs.update(attrs or {})
    ds = xr.Dataset(data, attrs=gattrs)
    enc = {k: {"zlib": True, "complevel": 4, "shuffle": True} for k in data}
    return write_netcdf_atomic(ds, path, enc)


def read_models(path) -> tuple[list[Skeleton], DesignConfig, dict]:
    """Read and validate a model file; returns (skeletons, design config, global attributes)."""
    path = Path(path)
    need = ([f"{d}_{k}" for d in ("storey",) for k in STOREY_VARS] +
            [f"member_{k}" for k in MEMBER_VARS] + [f"node_{k}" for k in NODE_VARS] +
            list(BUILDING_VARS) + ["grid_xs", "grid_ys"])
    ds = open_netcdf_checked(path, "model file", need,
                             "run build_ocm_models (solvers.ocm.model_file.write_models) again")
    try:
        cfg = DesignConfig.from_dict(json.loads(ds.attrs.get("design_config", "{}")))
    except ValueError as exc:
        raise ValueError(f"{path}: bad design_config attribute ({exc})") from exc
    v = {k: ds[k].values for k in ds.variables}
    out = []
    for b in range(ds.sizes["building"]):
        bid = int(v["bid"][b])

        def rows(dim, keys, prefix):
            s0, c = int(v[f"{dim}_start"][b]), int(v[f"{dim}_count"][b])
            return {k: v[f"{prefix}_{k}"][s0:s0 + c] for k in keys}

        storey = rows("storey", STOREY_VARS, "storey")
        n = int(v["storeys"][b])
        if storey["h"].size != n or n < 1:
            raise ValueError(f"{path}, building bid={bid}: {storey['h'].size} storey rows for "
                             f"storeys={n} -- fix: re-create the model file")
        if not np.all(storey["mass"] > 0):
            raise ValueError(f"{path}, building bid={bid}: floor mass {storey['mass'].tolist()} kg"
                             " is not > 0 -- fix: check seismic.model.floor_weight and the "
                             "footprint area")
        if not (v["height"][b] > 0) or not np.all(storey["h"] > 0):
            raise ValueError(f"{path}, building bid={bid}: height {v['height'][b]} m / storey "
                             "heights not > 0 -- fix: check the building layer")
        mem = rows("member", MEMBER_VARS, "member")
        nodes = rows("node", NODE_VARS, "node")
        gx0, gxc = int(v["grid_x_start"][b]), int(v["grid_x_count"][b])
        gy0, gyc = int(v["grid_y_start"][b]), int(v["grid_y_count"][b])
        design = {k: v[k][b].item() for k in ("T_code", "Rt", "C0", "Z", "Dc", "Db", "bb",
                                              "drift_ratio", "beam_moment_ratio",
                                              "column_moment_ratio", "nx_spans", "ny_spans",
                                              "Qu_ratio", "Fs", "Ds")}
        cb = float(v["column_beam_ratio"][b])
        design["column_beam_ratio"] = cb if math.isfinite(cb) else math.inf
        design["ok"] = bool(v["design_ok"][b])
        sk = Skeleton(bid, float(v["angle"][b]), (float(v["centroid_x"][b]),
                      float(v["centroid_y"][b])), float(v["lx"][b]), float(v["ly"][b]),
                      float(v["area"][b]), float(v["height"][b]), n, v["grid_xs"][gx0:gx0 + gxc],
                      v["grid_ys"][gy0:gy0 + gyc], storey, mem, design)
        sk.nodes = nodes
        out.append(sk)
    return out, cfg, dict(ds.attrs)
