"""Ground-motion records: readers, scaling to a target PGA, baseline correction.

Every reader returns a :class:`GroundMotion`: acceleration in m/s^2 (one value per sample, the first
at ``t = 0``), the time step ``dt`` (s) and a ``meta`` dict (station, component, units of the file,
origin time, PGA as stated by the file, the file path). Bad input raises :class:`ValueError` whose
message names the file, the line (record) and the fix.

Formats
-------
* **K-NET / KiK-net ASCII** (NIED): 17 header lines, each a label padded to 18 characters and a value
  (``Origin Time``, ``Lat.``, ``Long.``, ``Depth. (km)``, ``Mag.``, ``Station Code``, ``Station
  Lat.``, ``Station Long.``, ``Station Height(m)``, ``Record Time``, ``Sampling Freq(Hz)``,
  ``Duration Time(s)``, ``Dir.``, ``Scale Factor``, ``Max. Acc. (gal)``, ``Last Correction``,
  ``Memo.``), then integer counts, 8 per line. ``acc [gal] = count * num / den`` with ``Scale Factor``
  written ``num(gal)/den`` (e.g. ``7845(gal)/8223790``); the mean of the whole trace is then removed
  (NIED's counts carry the logger offset). After that, ``max|acc|`` equals ``Max. Acc. (gal)`` (checked
  to 0.1 %, else the file is rejected as corrupt), and the sample count equals ``Duration Time`` x
  ``Sampling Freq`` (within one sample, else the file is truncated or its header damaged). File suffix is the component: ``.NS .EW .UD``
  (K-NET) or ``.NS1 .EW1 .UD1`` (KiK-net borehole) / ``.NS2 .EW2 .UD2`` (surface). The times in the
  header are JST (UTC+9); the first sample is 15 s before ``Record Time`` (the trigger delay).
* **PEER NGA AT2**: line 1 ``PEER NGA STRONG MOTION DATABASE RECORD``, line 2 event/date/station/
  component, line 3 units (``... IN UNITS OF G``), line 4 ``NPTS= n, DT= dt SEC``, then values in g
  (5 per line); only the first NPTS values are kept.
* **Two-column text** (``time acc``, comma, semicolon, tab or blanks; lines starting with ``#`` and a
  non-numeric header line are skipped): ``dt`` must be uniform (0.1 % tolerance); units from the
  ``units`` argument (``g``, ``gal`` = cm/s^2, ``m/s2``) or, when ``"auto"``, from the header line
  (``(g)``, ``gal``, ``cm/s``, ``m/s``).

Processing
----------
* :func:`scale_to_pga` multiplies one or several components by one factor so that the largest
  peak among them equals the target (keeps the ratio between the horizontal components).
* :func:`cut_window`: the part of the record the SRA runs, either from a given start or the window
  of the strongest shaking by Arias intensity; cut *before* scaling, so that the target PGA is the
  peak of what the buildings feel.
* :func:`baseline_correct`: least-squares polynomial baseline of order ``p`` (0-3) fitted to the
  *velocity* obtained by trapezoidal integration, whose derivative is subtracted from the
  acceleration (Boore 2005, "On pads and filters", BSSA 95(2): the simplest non-filter baseline
  correction). Order 0 removes only the mean of the acceleration. The result has no linear drift in
  velocity (order >= 1) and a bounded displacement.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

G = 9.80665  # m/s^2, standard gravity (PEER files are in g)
GAL = 0.01   # m/s^2 per gal (cm/s^2)

KNET_LABELS = ("Origin Time", "Lat.", "Long.", "Depth. (km)", "Mag.", "Station Code",
               "Station Lat.", "Station Long.", "Station Height(m)", "Record Time",
               "Sampling Freq(Hz)", "Duration Time(s)", "Dir.", "Scale Factor",
               "Max. Acc. (gal)", "Last Correction", "Memo.")
KNET_SUFFIXES = {"NS": "NS", "EW": "EW", "UD": "UD", "NS1": "NS", "EW1": "EW", "UD1": "UD",
                 "NS2": "NS", "EW2": "EW", "UD2": "UD"}
UNITS = {"g": G, "gal": GAL, "cm/s2": GAL, "m/s2": 1.0}


@dataclass
class GroundMotion:
    """One component: ``acc`` (m/s^2, float64), ``dt`` (s), ``meta`` (dict of provenance)."""

    acc: np.ndarray
    dt: float
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.acc = np.ascontiguousarray(self.acc, dtype=np.float64)
        if self.acc.ndim != 1 or self.acc.size < 2:
            raise ValueError(f"{self.meta.get('path', '<record>')}: a record needs at least 2 samples")
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ValueError(f"{self.meta.get('path', '<record>')}: time step {self.dt} is not > 0")
        if not np.all(np.isfinite(self.acc)):
            raise ValueError(f"{self.meta.get('path', '<record>')}: record holds NaN or inf values")

    @property
    def npts(self) -> int:
        return self.acc.size

    @property
    def duration(self) -> float:
        return (self.npts - 1) * self.dt

    @property
    def pga(self) -> float:
        """Peak ground acceleration (m/s^2)."""
        return float(np.max(np.abs(self.acc)))

    @property
    def time(self) -> np.ndarray:
        return self.dt * np.arange(self.npts)


def _err(path, line, problem, fix):
    where = f"{path}" + (f", line {line}" if line else "")
    return ValueError(f"{where}: {problem} -- fix: {fix}")


# ------------------------------------------------------------------------------------------ K-NET
def read_knet(path) -> GroundMotion:
    """Read one K-NET/KiK-net ASCII component file (see module docstring)."""
    path = Path(path)
    if not path.exists():
        raise _err(path, None, "file does not exist", "check the ground_motion path in the config")
    lines = path.read_text(encoding="ascii", errors="replace").splitlines()
    if len(lines) < 18:
        raise _err(path, None, f"only {len(lines)} lines; a K-NET file has a 17-line header and data",
                   "download the record again (NIED K-NET ASCII format)")
    header = {}
    for i, label in enumerate(KNET_LABELS):
        line = lines[i]
        if not line.startswith(label):
            raise _err(path, i + 1, f"header line {line[:30]!r} should start with {label!r}",
                       "this is not a K-NET ASCII file or its header is damaged")
        header[label] = line[18:].strip() if len(line) > 18 else ""
    m = re.fullmatch(r"([0-9.Ee+-]+)\s*\(gal\)\s*/\s*([0-9.Ee+-]+)", header["Scale Factor"])
    if not m or float(m.group(2)) == 0.0:
        raise _err(path, 14, f"Scale Factor {header['Scale Factor']!r} is not 'num(gal)/den'",
                   "repair the header (e.g. '7845(gal)/8223790')")
    scale = float(m.group(1)) / float(m.group(2))
    m = re.fullmatch(r"([0-9.]+)\s*Hz", header["Sampling Freq(Hz)"])
    if not m or float(m.group(1)) <= 0:
        raise _err(path, 11, f"Sampling Freq {header['Sampling Freq(Hz)']!r} is not like '100Hz'",
                   "repair the header")
    dt = 1.0 / float(m.group(1))
    try:
        stated_max = float(header["Max. Acc. (gal)"])
    except ValueError:
        raise _err(path, 15, f"Max. Acc. {header['Max. Acc. (gal)']!r} is not a number",
                   "repair the header") from None
    counts = []
    for k, line in enumerate(lines[17:], start=18):
        if not line.strip():
            continue
        try:
            counts.extend(int(v) for v in line.split())
        except ValueError:
            raise _err(path, k, f"data line {line.strip()[:40]!r} holds a non-integer count",
                       "the file is damaged; download it again") from None
    if len(counts) < 2:
        raise _err(path, 18, "no data after the header", "download the record again")
    try:
        stated_duration = float(header["Duration Time(s)"])
    except ValueError:
        raise _err(path, 12, f"Duration Time {header['Duration Time(s)']!r} is not a number",
                   "repair the header") from None
    expected = stated_duration / dt
    if not stated_duration > 0 or abs(len(counts) - expected) > 1.0:
        raise _err(path, 12, f"the header's Duration Time {stated_duration:g} s at Sampling Freq "
                   f"{1.0 / dt:g} Hz means {expected:.0f} samples, but the file holds "
                   f"{len(counts)}", "the file is truncated or its header is damaged; download "
                   "it again")
    acc_gal = np.asarray(counts, dtype=np.float64) * scale
    acc_gal -= acc_gal.mean()
    got = float(np.max(np.abs(acc_gal)))
    if stated_max > 0 and abs(got - stated_max) > 1e-3 * stated_max + 1e-3:
        raise _err(path, 15, f"max |acc| after removing the mean is {got:.3f} gal but the header "
                   f"states {stated_max:.3f} gal", "the data or the Scale Factor is damaged")
    comp = KNET_SUFFIXES.get(path.suffix.lstrip(".").upper(), header["Dir."])
    meta = {"path": str(path), "format": "knet", "station": header["Station Code"],
            "component": comp, "direction": header["Dir."], "origin_time_jst": header["Origin Time"],
            "record_time_jst": header["Record Time"], "magnitude": header["Mag."],
            "station_lat": header["Station Lat."], "station_lon": header["Station Long."],
            "file_units": "gal", "stated_pga_gal": stated_max,
            "note": "first sample is 15 s before Record Time (trigger delay); times JST"}
    return GroundMotion(acc_gal * GAL, dt, meta)


def first_sample_utc(meta: dict, offset_s: float = 0.0) -> str | None:
    """ISO 8601 UTC time (``YYYY-MM-DDTHH:MM:SS.fffZ``) of the record's sample at ``offset_s``
    seconds after its first one, when the file states an absolute time (K-NET/KiK-net: the first
    sample is 15 s before ``Record Time``, which is JST = UTC+9); None otherwise."""
    import datetime as dt

    rec = meta.get("record_time_jst")
    if not rec:
        return None
    try:
        t = dt.datetime.strptime(rec.strip(), "%Y/%m/%d %H:%M:%S")
    except ValueError:
        return None
    t = t - dt.timedelta(hours=9, seconds=15) + dt.timedelta(seconds=float(offset_s))
    return t.strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


def read_knet_set(stem) -> dict[str, GroundMotion]:
    """Read the three components ``<stem>.NS/.EW/.UD`` (or KiK-net ``NS2...``) of one record."""
    stem = Path(stem)
    out = {}
    for suffixes in (("NS", "EW", "UD"), ("NS2", "EW2", "UD2")):
        files = [stem.with_name(stem.name + "." + s) for s in suffixes]
        if all(f.exists() for f in files):
            for s, f in zip(("NS", "EW", "UD"), files):
                out[s] = read_knet(f)
            return out
    raise _err(stem, None, "no complete set of .NS/.EW/.UD (or .NS2/.EW2/.UD2) files",
               "give the file stem without suffix, e.g. MYG0131103111446")


# ------------------------------------------------------------------------------------------- PEER
def read_at2(path) -> GroundMotion:
    """Read a PEER NGA ``.AT2`` file (acceleration in g)."""
    path = Path(path)
    if not path.exists():
        raise _err(path, None, "file does not exist", "check the ground_motion path in the config")
    lines = path.read_text(encoding="latin-1").splitlines()
    if len(lines) < 5:
        raise _err(path, None, "fewer than 5 lines; a PEER AT2 file has a 4-line header",
                   "download the record again from the PEER NGA database")
    if "UNITS OF G" not in lines[2].upper():
        raise _err(path, 3, f"line 3 {lines[2].strip()[:50]!r} does not say 'UNITS OF G'",
                   "only acceleration AT2 files in g are supported")
    m = re.search(r"NPTS\s*=\s*(\d+)\s*,?\s*DT\s*=\s*([0-9.Ee+-]+)", lines[3], re.I)
    if not m:
        raise _err(path, 4, f"line 4 {lines[3].strip()[:50]!r} has no 'NPTS= n, DT= dt'",
                   "repair the header")
    npts, dt = int(m.group(1)), float(m.group(2))
    values = []
    for k, line in enumerate(lines[4:], start=5):
        try:
            values.extend(float(v) for v in line.split())
        except ValueError:
            raise _err(path, k, f"data line {line.strip()[:40]!r} is not numeric",
                       "the file is damaged") from None
    if len(values) < npts:
        raise _err(path, len(lines), f"header says NPTS={npts} but only {len(values)} values follow",
                   "the file is truncated; download it again")
    meta = {"path": str(path), "format": "at2", "event": lines[1].strip(),
            "component": lines[1].strip().split(",")[-1].strip(), "file_units": "g"}
    return GroundMotion(np.asarray(values[:npts]) * G, dt, meta)


# ------------------------------------------------------------------------------------- two column
def read_two_column(path, units: str = "auto") -> GroundMotion:
    """Read ``time, acc`` text (see module docstring); ``units`` in g | gal | m/s2 | auto."""
    path = Path(path)
    if not path.exists():
        raise _err(path, None, "file does not exist", "check the ground_motion path in the config")
    rows, header = [], ""
    for k, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
        s = line.strip()
        if not s or s.startswith("#"):
            header += s.lower()
            continue
        parts = [p for p in re.split(r"[,;\s]+", s) if p]
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            if not rows:
                header += s.lower()
                continue
            raise _err(path, k, f"line {s[:40]!r} is not two numbers", "clean the file") from None
        if len(vals) < 2:
            raise _err(path, k, f"line {s[:40]!r} has {len(vals)} column(s), need time and acc",
                       "write 'time, acceleration' per line")
        rows.append(vals[:2])
    if len(rows) < 2:
        raise _err(path, None, "fewer than two data lines", "check the file")
    a = np.asarray(rows)
    t = a[:, 0]
    d = np.diff(t)
    dt = float(f"{float(np.median(d)):.10g}")  # 0.0199999999999 -> 0.02 (text rounding)
    if dt <= 0 or np.any(np.abs(d - dt) > 1e-3 * dt):
        k = int(np.argmax(np.abs(d - dt))) + 2
        raise _err(path, k, f"time step is not uniform (median {dt:g} s, here {d[k - 2]:g} s)",
                   "resample the record to a constant time step")
    if units == "auto":
        if re.search(r"\(g\)|\[g\]|\bin g\b|units of g", header):
            units = "g"
        elif "gal" in header or "cm/s" in header:
            units = "gal"
        elif "m/s" in header:
            units = "m/s2"
        else:
            raise _err(path, 1, "cannot tell the acceleration units from the header",
                       "pass units='g', 'gal' or 'm/s2' (config ground_motion.<component>.units)")
    if units not in UNITS:
        raise _err(path, None, f"unknown units {units!r}", f"use one of {sorted(UNITS)}")
    if abs(t[0]) > 0.5 * dt:
        # the solver starts at rest at t = 0: a record that starts later is padded with zeros.
        n_pad = int(round(t[0] / dt))
        acc = np.concatenate([np.zeros(n_pad), a[:, 1]])
    else:
        acc = a[:, 1]
    meta = {"path": str(path), "format": "two_column", "file_units": units,
            "component": path.stem}
    return GroundMotion(acc * UNITS[units], dt, meta)


# ---------------------------------------------------------------------------------------- dispatch
def detect_format(path) -> str:
    suffix = Path(path).suffix.lstrip(".").upper()
    if suffix in KNET_SUFFIXES:
        return "knet"
    if suffix == "AT2":
        return "at2"
    return "two_column"


def read_motion(path, fmt: str = "auto", units: str = "auto") -> GroundMotion:
    """Read a record in any supported format (``fmt``: knet | at2 | two_column | auto)."""
    fmt = detect_format(path) if fmt == "auto" else fmt
    if fmt == "knet":
        return read_knet(path)
    if fmt == "at2":
        return read_at2(path)
    if fmt == "two_column":
        return read_two_column(path, units)
    raise _err(path, None, f"unknown format {fmt!r}", "use knet, at2, two_column or auto")


# -------------------------------------------------------------------------------------- processing
def scale_to_pga(motions, target: float):
    """Scale one record or a list of records by one factor: largest PGA among them -> ``target``."""
    single = isinstance(motions, GroundMotion)
    ms = [motions] if single else list(motions)
    peak = max(m.pga for m in ms)
    if not target > 0:
        raise ValueError(f"target PGA {target} must be > 0 (m/s^2)")
    if peak == 0.0:
        raise ValueError(f"{ms[0].meta.get('path')}: record is all zeros; cannot scale it to a PGA")
    f = target / peak
    out = [replace(m, acc=m.acc * f, meta={**m.meta, "scale_factor": m.meta.get("scale_factor", 1.0) * f})
           for m in ms]
    return out[0] if single else out


def baseline_correct(motion: GroundMotion, order: int = 1) -> GroundMotion:
    """Polynomial baseline correction of the velocity (see module docstring); ``order`` 0-3."""
    if order not in (0, 1, 2, 3):
        raise ValueError(f"baseline order {order} must be 0, 1, 2 or 3")
    a = motion.acc - motion.acc.mean()
    if order >= 1:
        t = motion.time
        v = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * motion.dt)])
        # fit v(t) ~ sum_k c_k t^k for k = 1..order (v(0) = 0 kept), subtract d/dt of the fit.
        tn = t / t[-1]
        A = np.stack([tn ** k for k in range(1, order + 1)], axis=1)
        c, *_ = np.linalg.lstsq(A, v, rcond=None)
        a = a - sum(k * c[k - 1] * tn ** (k - 1) for k in range(1, order + 1)) / t[-1]
    return replace(motion, acc=a, meta={**motion.meta, "baseline_order": order})


def arias_window_start(acc_east, acc_north, dt: float, duration: float) -> float:
    """Start (s) of the ``duration``-second window holding the largest Arias intensity.

    Arias (1970): ``I_a = pi / (2 g) * integral(a(t)^2 dt)``, here summed over both horizontal
    components (``acc_north`` may be None). The window maximises ``I_a`` within it (trapezoidal
    sums); the start is a multiple of ``dt``. A window as long as the record starts at 0.
    """
    a2 = np.asarray(acc_east, float) ** 2
    if acc_north is not None:
        a2 = a2 + np.asarray(acc_north, float) ** 2
    n = int(math.floor(duration / dt + 1e-9))  # window length in steps
    if n >= a2.size - 1:
        return 0.0
    seg = 0.5 * (a2[1:] + a2[:-1]) * dt  # energy of each step
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    energy = cum[n:] - cum[:-n]          # energy of the window starting at step i
    return float(np.argmax(energy)) * dt


def cut_window(acc_east, acc_north, dt: float, duration: float | None, start="arias",
               taper_s: float = 1.0):
    """The part of a record the SRA runs: ``duration`` seconds from ``start``.

    ``start``: seconds from the first sample, or ``"arias"`` for the window of the strongest
    shaking (:func:`arias_window_start`). ``duration`` None: to the end. A window that starts
    inside the record (start > 0) is tapered in by a half-cosine over its first
    ``min(taper_s, 5 % of the window)`` seconds, so that the building, at rest at the window's
    start, does not receive a step of ground acceleration. Returns ``(east, north, start_s)``
    (north None if none was given). Errors (ValueError): ``duration <= 0``, a negative start, or
    a start beyond the end of the record.
    """
    ae = np.asarray(acc_east, float)
    an = None if acc_north is None else np.asarray(acc_north, float)
    if duration is not None and not duration > 0:
        raise ValueError(f"ground-motion duration {duration} s must be > 0 -- fix: give a "
                         "positive --duration / ground_motion.duration, or none for the whole record")
    record = (ae.size - 1) * dt
    if isinstance(start, str):
        if start != "arias":
            raise ValueError(f"ground-motion window start {start!r} is neither a number of "
                             "seconds nor 'arias' -- fix: e.g. 20.0 or arias")
        t0 = 0.0 if duration is None else arias_window_start(ae, an, dt, duration)
    else:
        t0 = float(start)
        if t0 < 0 or t0 >= record:
            raise ValueError(f"ground-motion window start {t0} s is outside the record (0 to "
                             f"{record:g} s) -- fix: a start inside the record, or arias")
    i0 = int(round(t0 / dt))
    i1 = ae.size if duration is None else min(ae.size, i0 + int(math.floor(duration / dt + 1e-9)) + 1)
    if i1 - i0 < 2:
        raise ValueError(f"ground-motion window of {duration} s from {t0} s holds fewer than two "
                         f"samples of {dt} s -- fix: a longer duration")
    ae = ae[i0:i1].copy()
    an = None if an is None else an[i0:i1].copy()
    if i0 > 0:
        nt = min(int(round(taper_s / dt)), int(0.05 * (i1 - i0)))
        if nt > 0:
            ramp = 0.5 * (1.0 - np.cos(np.pi * np.arange(nt) / nt))
            ae[:nt] *= ramp
            if an is not None:
                an[:nt] *= ramp
    return ae, an, i0 * dt


def resample_to(motion: GroundMotion, dt: float, npts: int) -> np.ndarray:
    """Linear interpolation of ``motion`` at ``dt * arange(npts)``; zero after its end."""
    t = dt * np.arange(npts)
    return np.interp(t, motion.time, motion.acc, right=0.0)


def horizontal_pair(east: GroundMotion, north: GroundMotion | None):
    """Two horizontal components on one time axis: returns (acc_east, acc_north, dt).

    A missing north component is zero (one-directional excitation). Components with different
    ``dt`` are interpolated to the finer one; the shorter one is padded with zeros.
    """
    if north is None:
        return east.acc.copy(), np.zeros_like(east.acc), east.dt
    dt = min(east.dt, north.dt)
    n = int(math.floor(max(east.duration, north.duration) / dt + 1e-9)) + 1
    if east.dt == north.dt:
        ae = np.zeros(n)
        an = np.zeros(n)
        ae[:east.npts] = east.acc
        an[:north.npts] = north.acc
        return ae, an, dt
    return resample_to(east, dt, n), resample_to(north, dt, n), dt
