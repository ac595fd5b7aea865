"""The backend seam of the SPH solver (solvers/sph/backends): the method steps only through its backend
and its domain, both declared protocols; `--backend` / `sph.backend` choose the backend."""

import numpy as np
import pytest

from solvers.sph import backends as BK
from solvers.sph import cases
from solvers.sph.backends import Backend, CPUBackend
from solvers.sph.domain import Domain, SerialDomain
from solvers.sph.params import SPHParams
from solvers.sph.solver import Simulation


class RecordingBackend(CPUBackend):
    """The CPU backend, recording every call the method makes to it."""

    name = "recording"
    calls: list = []

    def __getattribute__(self, name):
        attr = super().__getattribute__(name)
        if callable(attr) and not name.startswith("_") and name in Backend.__dict__:
            type(self).calls.append(name)
        return attr


@pytest.fixture
def recording(monkeypatch):
    monkeypatch.setitem(BK.BACKENDS, "recording", RecordingBackend)
    RecordingBackend.calls = []
    return RecordingBackend


def _dam(**kw):
    arrays, attrs = cases.dam_break_2d(column_width=0.1, dx=0.01)
    return arrays, attrs, SPHParams(**kw)


def test_protocols_are_implemented():
    assert isinstance(CPUBackend(consts=None, rho0=1000.0, b_coef=1.0, gamma=7.0, reach=2,
                                 boundary_mode=0, mdbc_extrapolation=0, rho_floor_b=0.0, dim=2),
                      Backend)
    assert isinstance(SerialDomain(), Domain)
    from solvers.sph.mpi_domain import KDTreeDomain

    # every hook of the protocol, on the class (no MPI communicator needed to check)
    hooks = [n for n in Domain.__dict__ if not n.startswith("_")]
    assert {"attach", "migrate", "exchange_halos", "allreduce", "first_message", "gather",
            "is_root"} <= set(hooks)
    for name in hooks:
        if name not in ("rank", "size"):
            assert callable(getattr(KDTreeDomain, name, None)) or name == "is_root", name


def test_a_domain_without_the_protocol_is_refused():
    class Partial:  # no attach, no first_message, no rank/size: the old getattr probes' case
        def migrate(self, state):
            pass

    arrays, attrs, p = _dam()
    with pytest.raises(TypeError, match="Domain protocol"):
        Simulation.from_arrays(arrays, attrs, p, domain=Partial())


def test_unknown_backend_is_refused_with_the_choices():
    with pytest.raises(ValueError, match=r"backend='metal': choose one of \['cpu', 'cuda'\]"):
        SPHParams(backend="metal")
    with pytest.raises(ValueError, match="not known: choose one of"):
        BK.make_backend("nope")


def test_the_method_steps_only_through_its_backend(recording):
    """A backend that records its calls sees the whole step, in the method's order, and gives the
    CPU backend's result bit for bit: the solver holds no kernel call of its own."""
    results = {}
    for name in ("cpu", "recording"):
        arrays, attrs, p = _dam(backend=name, boundary="adami")
        sim = Simulation.from_arrays(arrays, attrs, p)
        sim.use_threads(1)
        recording.calls = []
        for _ in range(5):
            sim.step()
        s = sim.state
        o = np.argsort(s.pid)
        results[name] = np.concatenate([getattr(s, k)[o] for k in ("x", "z", "vx", "vz", "rho")])
        if name == "recording":
            per_step = ["bounds", "sort", "boundary_densities", "rates", "step_limits", "predictor", "rates",
                        "corrector", "outside_box", "first_bad"]
            assert recording.calls == per_step * 5, recording.calls[:12]
            recording.calls = []
            sim.diagnostics(), sim.pressure(), sim.checkpoint_dict()
            assert recording.calls == ["fluid_sums", "pressure", "to_host"]
    assert np.array_equal(results["cpu"], results["recording"])


def test_frames_are_written_from_the_state_after_a_host_copy(recording, tmp_path, monkeypatch):
    """Frames (and probes, loads) are written from host arrays: the runner asks the backend for a
    host copy right before each (a device backend copies there, and only there)."""
    from solvers.sph import output
    from solvers.sph.runner import RunOptions, run

    write = output.FrameWriter.write

    def recorded_write(self, sim, index, history=""):
        recording.calls.append("frame")
        return write(self, sim, index, history=history)

    monkeypatch.setattr(output.FrameWriter, "write", recorded_write)
    arrays, attrs, p = _dam(backend="recording")
    sim = Simulation.from_arrays(arrays, attrs, p)
    run(sim, tmp_path / "out", RunOptions(end_time=0.004, frame_interval=0.002, loads=False))
    calls = recording.calls
    frames = [i for i, c in enumerate(calls) if c == "frame"]
    assert len(frames) >= 3 and calls.count("corrector") >= 2
    assert all(calls[i - 1] == "to_host" for i in frames), calls


def test_backend_option_reaches_the_solver_from_the_command_line(tmp_path):
    from solvers.sph.__main__ import build_parser

    a = build_parser().parse_args(["run", "p.nc", "--out", str(tmp_path), "--end-time", "1",
                                   "--backend", "cpu"])
    assert a.backend == "cpu"
