"""2D dam break: surge-front position against Martin & Moyce (1952) and Koshizuka & Oka (1996).

A water column L wide and 2L high collapses in a tank 4L long (:func:`solvers.sph.cases.dam_break_2d`).
The front Z is the largest x of the fluid particles, from the run's frames; in the experiments'
scaling Z/L against T = t sqrt(2g/L), until the front reaches the far wall (Z/L = 4).

Runs one or more variants through the solver's command line (``--variant default`` = the solver's
defaults, ``--variant study`` = the study's scheme without delta-SPH or artificial viscosity) and
writes ``front_<variant>.csv``, ``metrics.json`` (RMS front errors in L and relative) and
``dambreak_front.png``.

    python scripts/validate_dambreak.py --out results/validation/dambreak --resolution 40
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from scripts._validation import VARIANTS, run_cli  # noqa: E402
from scripts._validation import setup_logging as _logging  # noqa: E402
from solvers.sph import cases  # noqa: E402
from solvers.sph.output import open_frames  # noqa: E402
from solvers.sph.particle_file import write_particle_file  # noqa: E402

DATA = ROOT / "tests" / "data" / "sph_validation"
REFERENCE = {
    "Koshizuka & Oka (1996)": "koshizuka_oka1996_exp_front.txt",
    "Martin & Moyce (1952), a = 2.25 in": "martin_moyce1952_a2.25in.txt",
    "Martin & Moyce (1952), a = 1.125 in": "martin_moyce1952_a1.125in.txt",
}
G = 9.81
log = logging.getLogger("validate_dambreak")


def front_history(run_dir: Path, L: float, attrs: dict) -> dict[str, np.ndarray]:
    ds = open_frames(run_dir)
    x = ds.x.values
    t = ds.time.values
    z_front = np.nanmax(x, axis=1) / L
    cross = np.array([cases.count_wall_crossings(ds.x.values[k], ds.y.values[k], ds.z.values[k],
                                                 attrs) for k in range(t.size)])
    return {"t": t, "T": t * np.sqrt(2 * G / L), "Z_over_L": z_front, "crossings": cross}


def front_errors(T: np.ndarray, Z: np.ndarray) -> dict:
    out = {}
    for name, f in REFERENCE.items():
        d = np.loadtxt(DATA / f)
        sel = (d[:, 0] > 0.3) & (d[:, 0] <= T.max()) & (d[:, 1] < 3.9)
        zi = np.interp(d[sel, 0], T, Z)
        err = zi - d[sel, 1]
        out[name] = {"points": int(sel.sum()), "rms_Z_over_L": float(np.sqrt(np.mean(err ** 2))),
                     "rms_relative": float(np.sqrt(np.mean((err / d[sel, 1]) ** 2))),
                     "mean_relative": float(np.mean(err / d[sel, 1]))}
    return out


def plot(fronts: dict, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    marks = ["o", "s", "^"]
    for (name, f), m in zip(REFERENCE.items(), marks):
        d = np.loadtxt(DATA / f)
        ax.plot(d[:, 0], d[:, 1], m, mfc="none", color="k", label=name)
    for k, (variant, fr) in enumerate(fronts.items()):
        ax.plot(fr["T"], fr["Z_over_L"], color=f"C{k + 3}", lw=1.5, label=f"SPH, {variant}")
    ax.set_xlim(0, 3.2)
    ax.set_ylim(1, 4.2)
    ax.set_xlabel(r"$T = t\,\sqrt{2g/L}$")
    ax.set_ylabel(r"$Z/L$ (surge front)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="results/validation/dambreak")
    ap.add_argument("--column-width", type=float, default=0.1, help="L (m)")
    ap.add_argument("--resolution", type=int, default=40, help="L / dx")
    ap.add_argument("--hdx", type=float, default=1.3)
    ap.add_argument("--variant", action="append", choices=sorted(VARIANTS), default=None)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--log", default=None)
    a = ap.parse_args(argv)
    _logging(a.log)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    variants = a.variant or ["default", "study"]
    L = a.column_width
    dx = L / a.resolution
    arrays, attrs = cases.dam_break_2d(column_width=L, dx=dx, hdx=a.hdx)
    part = write_particle_file(out / "particles.nc", arrays, attrs)
    t_end = float(3.0 / np.sqrt(2 * G / L))
    n = int(arrays["kind"].size)
    log.info("2D dam break L=%g m, dx=L/%d, %d particles, to T=3 (t=%.4g s)", L, a.resolution, n, t_end)
    fronts, result = {}, {"case": "dam_break_2d", "L": L, "dx": dx, "hdx": a.hdx, "particles": n,
                          "variants": {}}
    for v in variants:
        run_dir = out / v
        t0 = time.monotonic()
        run_cli(part, run_dir, t_end, ["--frame-interval", repr(t_end / 150), "--no-vtk",
                                       *VARIANTS[v]], a.threads, allow_failure=v != "default")
        fr = front_history(run_dir, L, attrs)
        fronts[v] = fr
        np.savetxt(out / f"front_{v}.csv", np.column_stack([fr["t"], fr["T"], fr["Z_over_L"]]),
                   delimiter=",", header="t_s,T,Z_over_L", comments="")
        info = json.loads((run_dir / "run_info.json").read_text())
        result["variants"][v] = {"solver_args": VARIANTS[v], "status": info["status"],
                                 "errors": front_errors(fr["T"], fr["Z_over_L"]),
                                 "max_wall_crossings": int(fr["crossings"].max()),
                                 "removed": info["removed"], "mass_balance_rel": info["mass_balance_rel"],
                                 "wall_s": time.monotonic() - t0, "steps": info["steps"]}
        for name, e in result["variants"][v]["errors"].items():
            log.info("%s vs %s: RMS %.3f L (%.1f%% relative, mean %+.1f%%)", v, name,
                     e["rms_Z_over_L"], 100 * e["rms_relative"], 100 * e["mean_relative"])
    plot(fronts, out / "dambreak_front.png",
         f"2D dam break, L = {L:g} m, dx = L/{a.resolution}, h = {a.hdx:g} dx, {n} particles")
    (out / "metrics.json").write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
