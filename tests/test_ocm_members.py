"""The member model's time integration on a damaging record (issue 13): a failed step does not
poison the steps after it."""

import numpy as np

from solvers.ocm import ground_motion as gm
from solvers.ocm import members as mm
from solvers.ocm.design import DesignConfig, design_building
from solvers.ocm.storey import SolverOptions

from conftest import TEST_DATA


def test_a_failed_step_is_retried_and_the_building_recovers():
    # Building 755 of `benchmarks/bench_ocm.py --case generated` (seed 1; its draws printed with
    # full precision): an 8-storey frame on 45.7 m x 15.1 m. Under AOM005 scaled to PGA 6 m/s^2
    # one of its record steps needs sub-steps at t ~ 31 s. The spring predictor of the member
    # loop once started the retry from the failed iterate's tangents, every sub-step level failed
    # and so did every later record step: 1,398 unconverged record steps of 4,500 and 92,576
    # solver steps (20x the building's cost) in the first 45 s. Now: none, and the retries cost a
    # handful of sub-steps.
    cfg = DesignConfig()
    sk = design_building(755, 45.680680163441146, 15.06129496609592, 644.435525416035, 3.5 * 8, 8,
                         cfg, angle=0.03822110041750748,
                         centroid=(983.7144178548143, 239.79950233857505))
    knet = TEST_DATA / "ground_motion" / "knet"
    e = gm.read_knet(knet / "AOM0051801241951.EW")
    n = gm.read_knet(knet / "AOM0051801241951.NS")
    e, n = gm.scale_to_pga([e, n], 6.0)  # scaled as a whole, then cut (as the benchmark does)
    nt = int(round(45.0 / e.dt)) + 1
    res = mm.simulate_members(mm.build_member_model([sk], cfg), e.acc[:nt], n.acc[:nt], e.dt,
                              SolverOptions(output_dt=1.0, window_s=60.0, model="members"))
    record_steps = nt - 1
    assert res.counts[0, 0] == 0, f"{res.counts[0, 0]} unconverged record steps"
    assert res.counts[0, 1] < 1.05 * record_steps, f"{res.counts[0, 1]} solver steps"
    assert 0.0 < res.drift_max[0] < 0.05  # it was shaken into its nonlinear range, not collapsed
