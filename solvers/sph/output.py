"""Outputs of a run (solvers/sph/README.md, "Outputs"), all in one folder ``OUT``:

``frames/frame_NNNNNN.nc``  fluid particles at one time: ``x y z vx vy vz rho p`` along dimension
                            ``particle`` whose coordinate is the particle id (index in the input
                            file), sorted; scalar coordinate ``time`` (s). :func:`open_frames` joins
                            them into one xarray time series (particles that left the domain are NaN).
``vtk/fluid_NNNNNN.vtu``    the same as VTK unstructured grids of vertices (binary, appended), listed
``fluid.pvd``               with their times in the ParaView collection (part 0); ``vtk/boundary.vtu``
                            holds the boundary particles once (part 1 at every time). Arrays
                            ``velocity pressure density pid`` in both; each file's field data
                            ``units`` names their units.
``diagnostics.csv``         one row every few steps and at every frame (:data:`DIAG_COLUMNS`).
``probes.csv``              pressure / water-height probes, when asked for.
``checkpoints/ckpt_SSSSSSSSS.npz``  full state; ``--restart`` continues bit-identically.
``run.log``, ``run_info.json``  log and provenance (input, options, version, status, timings).

Every file but the two CSV tables (appended row by row so a crash leaves the history) is written to
a temporary name and renamed.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from solvers._files import atomic_write, atomic_write_bytes, write_netcdf_atomic

# removed: fluid particles that left the domain box; entered / left: fluid particles created by an
# inflow / taken by an outflow or an inflow buffer (solvers.sph.open_boundaries), with their masses:
# fluid_mass = initial + entered_mass - left_mass - removed_mass
DIAG_COLUMNS = ("time", "step", "dt", "kinetic_energy", "max_speed", "n_fluid", "fluid_mass",
                "removed", "removed_mass", "entered", "entered_mass", "left", "left_mass")
DIAG_UNITS = {"time": "s", "dt": "s", "kinetic_energy": "J (J/m in 2D)", "max_speed": "m/s",
              "fluid_mass": "kg (kg/m in 2D)", "removed_mass": "kg", "entered_mass": "kg",
              "left_mass": "kg"}
# units of the VTK arrays (fluid and boundary files), written into each file's field data
VTK_UNITS = {"velocity": "m s-1", "pressure": "Pa", "density": "kg m-3", "pid": "1"}
FRAME_FIELDS = {
    "x": ("m", "x position"), "y": ("m", "y position"), "z": ("m", "z position (up)"),
    "vx": ("m s-1", "x velocity"), "vy": ("m s-1", "y velocity"), "vz": ("m s-1", "z velocity"),
    "rho": ("kg m-3", "density"), "p": ("Pa", "pressure (Tait equation of state)"),
    # a particle an inflow created is not in the particle file: its mass rides in the frames
    "mass": ("kg", "particle mass (kg per m of width in 2D)"),
}


# ------------------------------------------------------------------------------------------ VTK
_VTK_TYPES = {np.dtype(np.float64): "Float64", np.dtype(np.float32): "Float32",
              np.dtype(np.int64): "Int64", np.dtype(np.int32): "Int32", np.dtype(np.int8): "Int8",
              np.dtype(np.uint8): "UInt8"}


def vtu_bytes(points: np.ndarray, point_data: dict[str, np.ndarray], time: float | None = None,
              units: dict[str, str] | None = None) -> bytes:
    """A VTK XML UnstructuredGrid of vertex cells, raw binary appended data (little endian).

    Field data: ``TimeValue`` (s) when ``time`` is given, and ``units``, one string
    ``"Points: m; pressure: Pa; ..."`` naming the unit of every array (VTK has no units attribute)."""
    n = points.shape[0]
    blocks = []
    offset = 0
    arrays_xml = []

    def add(arr):
        nonlocal offset
        arr = np.ascontiguousarray(arr)
        raw = arr.astype(arr.dtype.newbyteorder("<")).tobytes()
        blocks.append(np.uint64(len(raw)).tobytes() + raw)
        o = offset
        offset += 8 + len(raw)
        return o

    pts_off = add(points.astype(np.float64))
    for name, arr in point_data.items():
        arr = np.asarray(arr)
        comps = 1 if arr.ndim == 1 else arr.shape[1]
        o = add(arr)
        arrays_xml.append(f'<DataArray type="{_VTK_TYPES[arr.dtype]}" Name="{name}" '
                          f'NumberOfComponents="{comps}" format="appended" offset="{o}"/>')
    conn_off = add(np.arange(n, dtype=np.int64))
    offs_off = add(np.arange(1, n + 1, dtype=np.int64))
    type_off = add(np.ones(n, dtype=np.uint8))  # VTK_VERTEX
    field = ""
    if time is not None:
        field += ('<DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" '
                  f'format="ascii">{float(time)!r}</DataArray>')
    if units:
        named = {"Points": "m", **{k: units[k] for k in point_data if k in units}}
        text = "; ".join(f"{k}: {v}" for k, v in named.items())
        chars = " ".join(str(c) for c in text.encode()) + " 0"  # VTK ascii strings: bytes, NUL
        field += f'<DataArray type="String" Name="units" NumberOfTuples="1" format="ascii">{chars}</DataArray>'
    if field:
        field = f"<FieldData>{field}</FieldData>"
    head = (
        '<?xml version="1.0"?>\n'
        '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" '
        'header_type="UInt64">\n<UnstructuredGrid>' + field +
        f'<Piece NumberOfPoints="{n}" NumberOfCells="{n}">'
        f'<PointData>{"".join(arrays_xml)}</PointData>'
        '<Points><DataArray type="Float64" NumberOfComponents="3" format="appended" '
        f'offset="{pts_off}"/></Points>'
        '<Cells>'
        f'<DataArray type="Int64" Name="connectivity" format="appended" offset="{conn_off}"/>'
        f'<DataArray type="Int64" Name="offsets" format="appended" offset="{offs_off}"/>'
        f'<DataArray type="UInt8" Name="types" format="appended" offset="{type_off}"/>'
        '</Cells></Piece></UnstructuredGrid>\n<AppendedData encoding="raw">_'
    )
    return head.encode() + b"".join(blocks) + b"\n</AppendedData>\n</VTKFile>\n"


def pvd_bytes(entries: list[tuple[float, str]], boundary: str | None = None) -> bytes:
    """The ParaView collection: part 0 the fluid frames, part 1 the (fixed) boundary file listed at
    every time so that it shows with every frame."""
    rows = "".join(f'  <DataSet timestep="{float(t)!r}" part="0" file="{f}"/>\n'
                   + (f'  <DataSet timestep="{float(t)!r}" part="1" file="{boundary}"/>\n'
                      if boundary else "")
                   for t, f in entries)
    return ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" '
            'byte_order="LittleEndian">\n<Collection>\n' + rows + '</Collection>\n</VTKFile>\n'
            ).encode()


# --------------------------------------------------------------------------------------- frames
class FrameWriter:
    """Writes frames (netCDF + VTK) of the fluid particles and keeps the .pvd collection."""

    def __init__(self, out_dir, vtk: bool = True, attrs: dict | None = None):
        self.out = Path(out_dir)
        self.vtk = vtk
        self.attrs = attrs or {}
        (self.out / "frames").mkdir(parents=True, exist_ok=True)
        if vtk:
            (self.out / "vtk").mkdir(parents=True, exist_ok=True)
        self.pvd_entries: list[tuple[float, str]] = []

    def restart_at(self, index: int) -> None:
        """Continue after a restart: frames from ``index`` on are stale and removed."""
        for f in list((self.out / "frames").glob("frame_*.nc")) + list(
                (self.out / "vtk").glob("fluid_*.vtu")):
            if int(f.stem.split("_")[-1]) >= index:
                f.unlink()
        pvd = self.out / "fluid.pvd"
        self.pvd_entries = []
        if pvd.exists():
            import re

            for t, f in re.findall(r'timestep="([^"]+)" part="0" file="([^"]+)"', pvd.read_text()):
                k = int(re.search(r"(\d+)\.vtu$", f).group(1))
                if k < index:
                    self.pvd_entries.append((float(t), f))

    def write_boundary(self, sim) -> None:
        if not self.vtk:
            return
        s = sim.state
        b = (s.kind == 1) & (s.halo == 0)
        local = {k: getattr(s, k)[b] for k in ("x", "y", "z", "pid", "rho")}
        local["p"] = sim.pressure()[b]
        g = _gather(sim, local)
        if g is None:  # not the root of an MPI job
            return
        pts = np.column_stack([g["x"], g["y"], g["z"]])
        data = {"pressure": g["p"], "density": g["rho"], "pid": g["pid"]}
        atomic_write_bytes(self.out / "vtk" / "boundary.vtu",
                           vtu_bytes(pts, data, units=VTK_UNITS))

    def write(self, sim, index: int, history: str = "") -> Path:
        import xarray as xr

        s = sim.state
        f = (s.kind == 0) & (s.halo == 0)
        data = {k: getattr(s, k)[f] for k in ("x", "y", "z", "vx", "vy", "vz", "rho", "mass")}
        data["p"] = sim.pressure()[f]
        data["pid"] = s.pid[f]
        data = _gather(sim, data)  # MPI: the root writes the whole frame (see mpi_domain)
        if data is None:
            return None
        order = np.argsort(data["pid"], kind="stable")
        pid = data.pop("pid")[order]
        data = {k: v[order] for k, v in data.items()}
        ds = xr.Dataset(
            {k: ("particle", v, {"units": FRAME_FIELDS[k][0], "long_name": FRAME_FIELDS[k][1]})
             for k, v in data.items()},
            # int32 ids (GDAL and CF checkers refuse int64; 2^31 particles is far beyond a run)
            coords={"particle": ("particle", pid.astype(np.int32) if pid.size == 0 or pid.max() < 2**31
                                 else pid, {"long_name": "particle id (index in the input file)",
                                           "units": "1"}),
                    "time": ((), sim.t, {"units": "s", "long_name": "simulated time"})},
            attrs={"Conventions": "CF-1.8", "title": "SPH fluid particles at one time",
                   "step": sim.step_count, "frame": index, "dim": sim.dim, "dx": sim.dx, "h": sim.h,
                   "rho0": sim.rho0, "c0": sim.c0, "history": history, **self.attrs},
        )
        path = write_netcdf_atomic(ds, self.out / "frames" / f"frame_{index:06d}.nc")
        if self.vtk:
            pts = np.column_stack([data["x"], data["y"], data["z"]])
            vel = np.column_stack([data["vx"], data["vy"], data["vz"]])
            name = f"fluid_{index:06d}.vtu"
            atomic_write_bytes(self.out / "vtk" / name,
                               vtu_bytes(pts, {"velocity": vel, "pressure": data["p"],
                                               "density": data["rho"], "pid": pid}, time=sim.t,
                                         units=VTK_UNITS))
            self.pvd_entries = [e for e in self.pvd_entries if not e[1].endswith(name)]
            self.pvd_entries.append((sim.t, f"vtk/{name}"))
            boundary = "vtk/boundary.vtu" if (self.out / "vtk" / "boundary.vtu").exists() else None
            atomic_write_bytes(self.out / "fluid.pvd", pvd_bytes(self.pvd_entries, boundary))
        return path


def _gather(sim, arrays: dict):
    """``arrays`` of every rank concatenated on the root (None on other ranks); serial: as given."""
    # a serial run (or a writer driven without a Simulation) has no domain to gather over
    gather = getattr(getattr(sim, "domain", None), "gather", None)
    return arrays if gather is None else gather(arrays)


def open_frames(out_dir):
    """All frames of a run as one xarray Dataset with dimensions (time, particle)."""
    import xarray as xr

    files = sorted((Path(out_dir) / "frames").glob("frame_*.nc"))
    if not files:
        raise ValueError(f"{out_dir}: no frames/frame_*.nc -- fix: run the solver with this --out")
    dss = []
    for f in files:
        with xr.open_dataset(f, engine="netcdf4") as ds:
            dss.append(ds.load())
    return xr.concat(dss, dim="time", join="outer", combine_attrs="drop_conflicts")


# ---------------------------------------------------------------------------------- CSV tables
class CsvTable:
    """An appended CSV table with a time column; on restart, rows after the restart time are cut."""

    def __init__(self, path, columns, restart_time: float | None = None, header_note: str = ""):
        self.path = Path(path)
        self.columns = list(columns)
        rows = []
        if restart_time is not None and self.path.exists():
            with open(self.path, newline="") as f:
                lines = [ln for ln in f if not ln.startswith("#")]
            rd = csv.DictReader(lines)
            rows = [r for r in rd if float(r["time"]) <= restart_time * (1 + 1e-15)]
        def write(tmp):
            with open(tmp, "w", newline="") as f:
                if header_note:
                    f.write(f"# {header_note}\n")
                w = csv.writer(f)
                w.writerow(self.columns)
                for r in rows:
                    w.writerow([r.get(c, "") for c in self.columns])  # older tables: fewer columns
        atomic_write(self.path, write)
        self._f = open(self.path, "a", newline="")
        self._w = csv.writer(self._f)

    def write(self, row: dict) -> None:
        self._w.writerow([_fmt(row[c]) for c in self.columns])
        self._f.flush()

    def close(self) -> None:
        self._f.close()


def _fmt(v):
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, np.integer):
        return int(v)
    return v


def read_csv_table(path) -> dict[str, np.ndarray]:
    """A table written by :class:`CsvTable` as a dict of float arrays."""
    with open(path, newline="") as f:
        lines = [ln for ln in f if not ln.startswith("#")]
    rd = csv.reader(lines)
    head = next(rd)
    data = np.array([[float(v) for v in r] for r in rd if r], dtype=np.float64).reshape(-1, len(head))
    return {k: data[:, i] for i, k in enumerate(head)}


# --------------------------------------------------------------------------------- checkpoints
def save_checkpoint(path, sim, extra: dict) -> Path:
    """Full state + clock + options + output bookkeeping, atomically (numpy .npz, exact floats)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    d = sim.checkpoint_dict()
    domain_state = getattr(getattr(sim, "domain", None), "checkpoint_dict", None)
    if domain_state is not None:  # collective: the decomposition, for a same-rank restart
        d.update(domain_state())
    if getattr(getattr(sim, "domain", None), "size", 1) > 1:
        # one file from the own particles of every rank: restarts on any rank count
        own = d["state_halo"] == 0
        g = _gather(sim, {k: v[own] for k, v in d.items() if k.startswith("state_")})
        if g is None:
            return path
        d.update(g)
    meta = {"attrs": _jsonable(sim.attrs), "params": sim.params.to_dict(), "source": sim.source,
            "source_sha256": getattr(sim, "source_digest", None),
            "c0_auto": bool(getattr(sim, "c0_auto", False)), **extra}
    d["meta_json"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    def write(tmp):
        with open(tmp, "wb") as f:
            np.savez(f, **d)
    return atomic_write(path, write)


def load_checkpoint(path) -> tuple[dict, dict]:
    """(arrays and clock scalars, meta) of a checkpoint."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"{path}: checkpoint does not exist")
    try:
        with np.load(path) as z:
            d = {k: z[k] for k in z.files}
    except Exception as exc:
        raise ValueError(f"{path}: not a readable checkpoint ({exc})") from exc
    if "meta_json" not in d:
        raise ValueError(f"{path}: not an SPH checkpoint (no meta_json)")
    meta = json.loads(bytes(d.pop("meta_json")).decode())
    return d, meta


def _jsonable(attrs: dict) -> dict:
    out = {}
    for k, v in attrs.items():
        if isinstance(v, np.ndarray):
            out[k] = v.tolist()
        elif isinstance(v, (np.integer,)):
            out[k] = int(v)
        elif isinstance(v, (np.floating,)):
            out[k] = float(v)
        else:
            out[k] = v
    return out
