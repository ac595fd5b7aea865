"""Member-level OCM against the same frame in OpenSeesPy: periods, linear and nonlinear response,
and the time each takes, per core (one thread each).

Cases: a one-bay portal (6 m, 3.5 m) and a three-bay, two-bay-deep, five-storey frame (18 m x 12 m,
17.5 m), both designed by arrow (iii) (solvers/ocm/design.py); the x-direction frame of each.
Linear: every spring linear at its initial stiffness, K-NET AOM005 EW scaled to 1 m/s^2, its 3
strongest seconds. Nonlinear: near-bilinear end springs (crack at 0.99 M_y with the yield secant,
where OpenSees' Hysteretic and Takeda unload alike), 8 m/s^2, 5 strongest seconds. Two Newmark
sub-steps per 0.01 s record step, no P-Delta, 3 % stiffness-proportional damping.

    NUMBA_NUM_THREADS=1 python benchmarks/verify_members_opensees.py [portal] [five_storey]
"""

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import test_ocm_opensees as T  # noqa: E402

from solvers.ocm import members as mm  # noqa: E402


def main(cases=None):
    ops = T._opensees()
    cases = cases or ["portal", "five_storey"]
    for case, springs, pga, dur in (("portal", T._linear_springs, 1.0, 3.0),
                                    ("portal", T._near_bilinear, 8.0, 5.0),
                                    ("five_storey", T._linear_springs, 1.0, 3.0),
                                    ("five_storey", T._near_bilinear, 8.0, 5.0)):
        if case not in cases:
            continue
        sk, cfg = T._frames(case)
        model = springs(mm.build_member_model([sk], cfg))
        mm.simulate_members(model, np.zeros(3), None, 0.01)  # compile outside the timing
        ours, Tp, hist, peak, ux, roof = T._compare_frame(ops, sk, cfg, model, pga, dur)
        t_ops = T._compare_frame.opensees_transient_s  # the time history only, as ours
        n = sk.n
        print(f"{case:11s} {springs.__name__[1:]:14s} T ours {np.round(ours.periods[0, 0, :min(3, n)], 6)}"
              f" OpenSees {np.round(Tp, 6)} max rel {np.max(np.abs(ours.periods[0, 0, :Tp.size] / Tp - 1)):.1e}"
              f" | roof peak ours {roof:.6f} OpenSees {peak[-1]:.6f} ({roof / peak[-1] - 1:+.2%})"
              f" | history max diff / peak {np.abs(ux[-1] - hist[-1]).max() / peak[-1]:.2e}"
              f" | hinges {(ours.first_yield[:, :2] >= 0).sum()}"
              f" | time history ours {ours.wall_s:.2f} s, OpenSees {t_ops:.1f} s"
              f" ({t_ops / ours.wall_s:.0f}x)")


if __name__ == "__main__":
    main(sys.argv[1:])
