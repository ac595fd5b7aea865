"""Convergence of the force of the water on the SPHERIC Test 2 box with the particle spacing.

The streamwise force on the box (body 1 of :func:`solvers.sph.cases.spheric_test2`, from the
solver's ``loads.csv``: wall pressures x face areas) is computed at the spacings given (default
0.05, 0.035, 0.025 m) with one variant (default: the solver's defaults), each run through
``scripts/validate_spheric2.py``'s build and solver call. Metrics per pair of successive
resolutions: the RMS difference of the force over 0..2 s after a 10 ms running mean (the acoustic
ringing of weakly compressible SPH is not what converges), relative to the finest run's peak. The
method converges on this case when the differences shrink (``converging: true``).

    python scripts/validate_force_convergence.py --out results/validation/force_convergence \
        [--dx 0.05 --dx 0.035 --dx 0.025] [--variant default]
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from scripts._validation import VARIANTS, running_mean, setup_logging  # noqa: E402
from scripts.validate_spheric2 import box_force, build, run_solver  # noqa: E402

log = logging.getLogger("validate_force_convergence")
T_MAX = 2.0
SMOOTH = 0.010


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="results/validation/force_convergence")
    ap.add_argument("--dx", type=float, action="append", default=None)
    ap.add_argument("--hdx", type=float, default=1.3)
    ap.add_argument("--variant", choices=sorted(VARIANTS), default="default")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--skip-run", action="store_true")
    ap.add_argument("--log", default=None)
    a = ap.parse_args(argv)
    setup_logging(a.log)
    dxs = sorted(a.dx or [0.05, 0.035, 0.025], reverse=True)
    out = Path(a.out)
    t = np.arange(0.0, T_MAX, 0.001)
    series = {}
    for dx in dxs:
        d = out / f"dx{dx:g}"
        d.mkdir(parents=True, exist_ok=True)
        part, probes, info = build(d, dx, a.hdx)
        if not a.skip_run:
            run_solver(part, probes, d / a.variant, T_MAX, VARIANTS[a.variant], a.threads,
                       allow_failure=True)
        f = box_force(d / a.variant)
        if f is None:
            raise SystemExit(f"{d / a.variant}: no loads.csv with the box (body 1)")
        fx = np.interp(t, f["time"], -f["Fx"], right=np.nan)   # the water pushes the box to -x
        series[dx] = running_mean(t, np.nan_to_num(fx), SMOOTH)
        log.info("dx=%g: %d particles, peak streamwise force %.4g N at %.3f s", dx,
                 info["particles"], f["peak_N"], f["t_peak"])
    peak = float(np.max(np.abs(series[dxs[-1]])))
    diffs = []
    for a_, b_ in zip(dxs[:-1], dxs[1:]):
        rms = float(np.sqrt(np.mean((series[a_] - series[b_]) ** 2)))
        diffs.append({"coarse": a_, "fine": b_, "rms_N": rms, "rms_rel_to_peak": rms / peak})
        log.info("force change dx %g -> %g: RMS %.4g N (%.1f%% of the finest peak)", a_, b_, rms,
                 100 * rms / peak)
    converging = all(d2["rms_N"] < d1["rms_N"] for d1, d2 in zip(diffs[:-1], diffs[1:]))
    result = {"case": "spheric_test2 box force", "variant": a.variant, "dx": dxs,
              "smoothing_s": SMOOTH, "finest_peak_N": peak, "differences": diffs,
              "converging": converging}
    (out / "metrics.json").write_text(json.dumps(result, indent=1))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4))
    for dx in dxs:
        ax.plot(t, series[dx], lw=1, label=f"dx = {dx:g} m")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("streamwise force on the box [N] (10 ms mean)")
    ax.set_title(f"SPHERIC Test 2: force on the box ({a.variant}); converging: {converging}")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "force_convergence.png", dpi=110)
    log.info("converging: %s", converging)
    return 0


if __name__ == "__main__":
    sys.exit(main())
