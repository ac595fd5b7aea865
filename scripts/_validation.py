"""What the SPH validation scripts share: the variants they run, the solver's command line, logging,
and the signal metrics of pressure and force series.

Variants: every wall treatment (``--boundary``) with both schemes, ``default`` (the solver's
defaults: density diffusion and artificial viscosity, see solvers/sph/params.py) and ``study`` (the
study's scheme: neither). ``study-dbc`` is the study's method exactly; ``default-mdbc-riemann`` adds
the Riemann dissipation (``--riemann-limiter 3``). The names ``default`` and
``study`` alone mean the solver's default boundary.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data" / "sph_validation"
SCHEMES = {"default": [], "study": ["--density-diffusion", "none", "--alpha", "0", "--xsph-eps", "0.5"]}
BOUNDARIES = ("dbc", "mdbc", "adami")
VARIANTS = {"default": SCHEMES["default"], "study": SCHEMES["study"]}
VARIANTS.update({f"{s}-{b}": [*args, "--boundary", b] for s, args in SCHEMES.items()
                 for b in BOUNDARIES})
ALL_VARIANTS = [f"{s}-{b}" for s in SCHEMES for b in BOUNDARIES]
# experiments with the mDBC options (not in ALL_VARIANTS)
VARIANTS.update({f"{k}-mdbc-hydro": [*a, "--boundary", "mdbc", "--mdbc-extrapolation", "hydrostatic"]
                 for k, a in SCHEMES.items()})
# the Riemann dissipation of Zhang, Hu & Adams (2017) with their limiter, on the default scheme
VARIANTS["default-mdbc-riemann"] = [*SCHEMES["default"], "--boundary", "mdbc",
                                    "--riemann-limiter", "3"]
log = logging.getLogger("validation")


def run_cli(part: Path, run_dir: Path, end_time: float, solver_args: list[str],
            threads: int | None, allow_failure: bool = False) -> int:
    """Run the solver's command line (the code path of the Snakemake rule) in a subprocess.

    ``allow_failure``: a run the solver stops (blow-up) is a result, not an error: its status is in
    run_info.json and its last frame shows the state at failure."""
    cmd = [sys.executable, "-m", "solvers.sph", "run", str(part), "--out", str(run_dir),
           "--end-time", repr(end_time), "--checkpoint-minutes", "10", "--progress-seconds", "20",
           *solver_args]
    if threads:
        cmd += ["--threads", str(threads)]
    log.info("running: %s", " ".join(cmd))
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    rc = subprocess.run(cmd, check=not allow_failure, cwd=ROOT, env=env).returncode
    if rc:
        log.warning("the solver stopped this run (exit %d); see %s/run.log", rc, run_dir)
    return rc


def running_mean(t: np.ndarray, y: np.ndarray, window: float) -> np.ndarray:
    """Centred running mean of y(t) over ``window`` seconds (samples assumed near uniform)."""
    if t.size < 2:
        return y.copy()
    dt = float(np.median(np.diff(t)))
    k = max(int(round(window / dt)), 1)
    if k <= 1:
        return y.copy()
    return np.convolve(y, np.ones(k) / k, mode="same")


def peak_ratio(t: np.ndarray, y: np.ndarray, window: float = 0.002) -> float:
    """Raw peak over the peak of the ``window``-mean (2 ms): 1 for a smooth signal, large for
    acoustic spikes (the issue's target for usable raw signals: below 1.5)."""
    smooth = running_mean(t, y, window)
    m = float(np.max(np.abs(smooth)))
    return float(np.max(np.abs(y)) / m) if m > 0 else float("nan")


def setup_logging(path=None):
    handlers = [logging.StreamHandler(sys.stderr)]
    if path:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(path, mode="w"))
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s",
                        handlers=handlers, force=True)
