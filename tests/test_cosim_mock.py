"""The co-simulation (cosim.Execution) with pure-Python slaves: ordering, timing, stopping, recording and errors, against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from mock_slaves import delay, gain, integrator, latch_body, pd_controller, source

from pyorchestrate.cosim import Algorithm, Execution, GaussSeidel, Jacobi, Observer, Recorder, step_count
from pyorchestrate.cosim.fmi import FMIError
from pyorchestrate.cosim.manipulators import TimeSeriesInput
from pyorchestrate.cosim.mock import MockSlave
from pyorchestrate.errors import UserError
from pyorchestrate.running import RunInfo, summarize
from pyorchestrate.running.body import body_weight
from pyorchestrate.running.observers import FallDetector, TrajectoryObserver

CHAIN = [("src", "y", "g1", "u"), ("g1", "y", "g2", "u"), ("g2", "y", "d", "u"), ("d", "y", "g3", "u")]
NAMES = ["src.y", "g1.y", "g2.y", "d.y", "g3.y"]


def chain_slaves(order: list[str]) -> dict:
    make = {"src": lambda: source(), "g1": lambda: gain("g1", 2.0), "g2": lambda: gain("g2", 3.0)}
    make.update({"d": lambda: delay("d"), "g3": lambda: gain("g3", 1.0, 1.0)})
    return {name: make[name]() for name in order}


def run_chain(algorithm: Algorithm, order: list[str], h: float = 0.1, stop: float = 1.0) -> Recorder:
    rec = Recorder(NAMES)
    Execution(chain_slaves(order), CHAIN, algorithm=algorithm).run(stop, h, observers=[rec])
    return rec


def test_gauss_seidel_chain_matches_closed_form_in_any_listing_order():
    # src → ×2 → ×3 → one-step delay → +1: feedthrough values are consistent at every communication point,
    # only the delay (a state) lags by one step, whatever order the units are listed in
    for order in (
        ["src", "g1", "g2", "d", "g3"],
        ["g3", "d", "g2", "g1", "src"],
        ["g2", "src", "g3", "g1", "d"],
    ):
        rec = run_chain(GaussSeidel(), order)
        t = rec.time
        prev = np.concatenate([[0.0], t[:-1]])
        expected = np.column_stack([t, 2 * t, 6 * t, 6 * prev, 6 * prev + 1])
        expected[0, 3], expected[0, 4] = 0.0, 1.0
        np.testing.assert_allclose(rec.data, expected, rtol=0, atol=1e-12, err_msg=str(order))


def test_jacobi_delays_each_feedthrough_unit_by_one_step():
    rec = run_chain(Jacobi(), ["g3", "d", "g2", "g1", "src"])
    t, h = rec.time, 0.1

    def lag(k: int) -> np.ndarray:
        return np.maximum(t - k * h, 0.0)

    expected = np.column_stack([t, 2 * lag(1), 6 * lag(2), 6 * lag(3), 6 * lag(4) + 1])
    expected[:4, 4] = 1.0  # g3 = d + 1 with d still 0
    np.testing.assert_allclose(rec.data, expected, rtol=0, atol=1e-12)
    gs = run_chain(GaussSeidel(), ["g3", "d", "g2", "g1", "src"])
    assert np.abs(gs.data[5:, 2] - rec.data[5:, 2]).min() > 0.5  # the two algorithms really differ


def test_cosim_time_is_an_integer_step_count():
    h, n = 0.1, 1000
    rec = Recorder(["src.y"])
    rep = Execution({"src": source()}, []).run(n * h, h, observers=[rec])
    assert rep.steps == n
    np.testing.assert_array_equal(rec.time, np.arange(n + 1) * h)  # t = n·h, bit for bit
    accumulated = 0.0
    for _ in range(n):
        accumulated += h
    assert accumulated != rec.time[-1] == 100.0  # what accumulating float time would have drifted to
    assert step_count(0.0, 1.0, 0.1) == 10 and step_count(0.0, 1.05, 0.1) == 11


def test_latch_equals_own_output_and_impedance_pd_has_closed_form():
    # body-like unit: q0 latched from its own q; PD channel (tau0 = K(ref - q), k = K) through the impedance
    # form tau = tau0 - k (x - q0): with a correct latch Euler gives x_n = ref + (x0 - ref)(1 - hK)^n
    body, ctrl = latch_body(), pd_controller(K=4.0, ref=0.25)
    conns = [("body", "q", "body", "q0"), ("body", "q", "ctrl", "q"), ("ctrl", "tau0", "body", "tau0")]
    conns.append(("ctrl", "k", "body", "k"))
    rec = Recorder(["body.q", "body.err"])
    Execution({"body": body, "ctrl": ctrl}, conns).run(2.0, 0.05, observers=[rec])
    n = np.arange(rec.time.size)
    np.testing.assert_allclose(rec.data[:, 0], 0.25 + 0.75 * (1 - 0.05 * 4.0) ** n, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(rec.data[:, 1], 0.0)  # x - q0 at every communication point


def test_algebraic_loop_is_refused_with_the_loop_named():
    slaves = {"a": gain("a", 0.5), "b": gain("b", 0.5)}
    ex = Execution(slaves, [("a", "y", "b", "u"), ("b", "y", "a", "u")])
    with pytest.raises(UserError, match="algebraic loop") as err:
        ex.run(1.0, 0.1)
    assert "a.y -> b.u" in str(err.value) and "b.y -> a.u" in str(err.value)
    # a loop through a state (the delay) is fine
    Execution({"a": gain("a", 0.5), "d": delay("d")}, [("a", "y", "d", "u"), ("d", "y", "a", "u")]).run(
        1.0, 0.1
    )


def test_bad_connections_are_all_listed():
    slaves = {"src": source(), "g": gain("g", 1.0)}
    with pytest.raises(UserError) as err:
        Execution(slaves, [("src", "nope", "g", "u"), ("g", "u", "src", "y"), ("zzz", "y", "g", "u")])
    msg = str(err.value)
    assert (
        "no variable 'nope'" in msg
        and "'g.u' is input, expected output" in msg
        and "unknown unit 'zzz'" in msg
    )
    assert "connected twice" in msg


class StopAt(Observer):
    name = "stopper"

    def __init__(self, t_stop: float):
        self.t_stop, self.finished = t_stop, None

    def observe(self, n, t, values):
        return "enough" if t >= self.t_stop - 1e-12 else None

    def finish(self, n, t, values):
        self.finished = (n, t)


def test_observer_stop_ends_the_run_cleanly():
    slaves = {"src": source(), "i": integrator("i")}
    stop, rec = StopAt(0.35), Recorder(["i.x"], interval=0.2)
    rep = Execution(slaves, [("src", "y", "i", "u")]).run(10.0, 0.1, observers=[rec, stop])
    assert (rep.steps, rep.stop_reason, rep.stopped_by, rep.error) == (4, "enough", "stopper", None)
    assert rep.end_time == pytest.approx(0.4) and stop.finished == (4, pytest.approx(0.4))
    np.testing.assert_allclose(rec.time, [0.0, 0.2, 0.4])  # the stop point is recorded
    assert not slaves["i"]._running  # terminated


def test_fall_detector_stops_with_time_and_reason():
    body = MockSlave(
        "body", {}, ["q[2]", "q[3]"], output_fn=lambda t, s, u, p: {"q[2]": 1.0 - t, "q[3]": 0.0}
    )
    fall = FallDetector(hip_fraction=0.6)
    rep = Execution({"body": body}, []).run(5.0, 0.1, observers=[fall])
    assert rep.steps == 5 and fall.fell and fall.fall_time == pytest.approx(0.5)
    assert "hip height 0.500 m below 0.600 m" in fall.fall_reason == rep.stop_reason
    lean = MockSlave("body", {}, ["q[2]", "q[3]"], output_fn=lambda t, s, u, p: {"q[2]": 1.0, "q[3]": -t})
    fall = FallDetector(max_hat_deg=60.0)
    Execution({"body": lean}, []).run(5.0, 0.01, observers=[fall])
    assert fall.fall_time == pytest.approx(math.radians(60.0), abs=0.011) and "HAT angle" in fall.fall_reason


def test_recorder_rate_and_final_point():
    rec = Recorder(["src.y"], interval=0.3)
    Execution({"src": source()}, []).run(1.0, 0.1, observers=[rec])
    np.testing.assert_allclose(rec.time, [0.0, 0.3, 0.6, 0.9, 1.0], atol=1e-15)
    np.testing.assert_allclose(rec.data[:, 0], rec.time, atol=1e-15)


def test_fmi_error_names_unit_function_and_time():
    slaves = {"src": source(), "ctrl": MockSlave("ctrl", {"u": 0.0}, [], fail_at=("fmi2DoStep", 0.5))}
    ex = Execution(slaves, [("src", "y", "ctrl", "u")])
    with pytest.raises(FMIError) as err:
        ex.run(1.0, 0.1)
    e = err.value
    assert (e.unit, e.function) == ("ctrl", "fmi2DoStep") and e.time == pytest.approx(0.5)
    assert "unit 'ctrl'" in str(e) and "fmi2DoStep" in str(e) and "t=0.5" in str(e)
    rep = ex.run(1.0, 0.1, on_error="stop")
    assert rep.steps == 5 and isinstance(rep.error, FMIError)


def test_time_series_manipulator_replaces_the_connection():
    ts = TimeSeriesInput(["g1.u"], [0.0, 1.0], [[0.0], [10.0]])
    rec = Recorder(["g1.y", "g1.u"])
    Execution(chain_slaves(["src", "g1"]), CHAIN[:1], manipulators=[ts]).run(1.0, 0.25, observers=[rec])
    np.testing.assert_allclose(rec.data[:, 0], 20.0 * rec.time, atol=1e-12)  # 2 × (10 t), not 2 × src
    np.testing.assert_allclose(rec.data[:, 1], 10.0 * rec.time, atol=1e-12)
    periodic = TimeSeriesInput(["x.u"], [0.0, 0.5, 1.0], [0.0, 1.0, 0.0], extrapolation="periodic")
    np.testing.assert_allclose(periodic.value_at(1.25), [0.5])
    with pytest.raises(UserError, match="strictly increasing"):
        TimeSeriesInput(["x.u"], [0.0, 0.0], [1.0, 2.0])


def test_parameters_are_applied_before_initialisation_and_reset_between_runs():
    g = gain("g", 1.0)
    ex = Execution({"src": source(), "g": g}, [("src", "y", "g", "u")])
    out = []
    for k in (2.0, -1.0):
        rec = Recorder(["g.y"])
        ex.run(1.0, 0.5, parameters={"g": {"k": k}}, observers=[rec])
        out.append(rec.data[:, 0])
    np.testing.assert_allclose(out, [[0.0, 1.0, 2.0], [0.0, -0.5, -1.0]])
    assert g.setup_count == 2
    with pytest.raises(UserError, match="finite"):
        ex.run(1.0, 0.5, parameters={"g": {"k": math.nan}})
    with pytest.raises(UserError, match="no variable 'kk'"):
        ex.run(1.0, 0.5, parameters={"g": {"kk": 1.0}})


@pytest.mark.parametrize("step", [0.0, -1e-3, math.nan, math.inf])
def test_bad_step_is_a_user_error(step):
    with pytest.raises(UserError, match="step size"):
        Execution({"src": source()}, []).run(1.0, step)


def synthetic_body() -> MockSlave:
    """Outputs with known integrals: segment angles 0, hip reference 0.1 rad, residual A sin(2πt), a right
    foot stance of 0.1 s every 0.5 s with a vertical GRF peak of 1500 N; mass parameters give the body
    weight."""
    outs = [f"q[{i}]" for i in range(1, 10)] + [f"theta[{j}]" for j in range(1, 7)]
    outs += ["resApplied[1]", "resApplied[2]", "resApplied[3]", "grfR[1]", "grfR[2]", "grfL[1]", "grfL[2]"]
    outs += ["contactR"]
    masses = {"mHAT": 40.0, "mThigh[1]": 10.0, "mThigh[2]": 10.0, "mShank[1]": 3.0, "mShank[2]": 3.0}
    masses.update({"mFoot[1]": 2.0, "mFoot[2]": 2.0, "g": 10.0})

    def f(t, s, u, p):
        v = dict.fromkeys(outs, 0.0)
        v["q[2]"] = 1.0
        v["theta[3]"] = 0.2
        v["resApplied[1]"] = 30.0 * math.sin(2 * math.pi * t)
        v["resApplied[2]"] = 40.0 * math.sin(2 * math.pi * t)
        on = (t % 0.5) < 0.1 - 1e-9
        v["grfR[2]"] = 1500.0 if on else 0.0
        v["contactR"] = 1.0 if on else 0.0
        return v

    return MockSlave("body", {}, outs, masses, output_fn=f)


def test_metrics_against_analytic_values():
    ref = MockSlave(
        "controller",
        {},
        [f"thetaRef[{j}]" for j in range(1, 7)],
        output_fn=lambda t, s, u, p: {f"thetaRef[{j}]": (0.1 if j == 1 else 0.0) for j in range(1, 7)},
    )
    res = MockSlave("residual", {}, ["phiRef"], output_fn=lambda t, s, u, p: {"phiRef": 0.0})
    obs = TrajectoryObserver()
    Execution({"body": synthetic_body(), "controller": ref, "residual": res}, []).run(
        2.0, 1e-3, observers=[obs]
    )
    s = summarize(obs.trajectory, RunInfo(body_weight_N=body_weight(obs.params.get), prosthetic_joints=(3,)))
    d = math.degrees(0.1)
    tr = s["tracking_rms_deg"]
    for seg in ("thighR", "shankR", "footR"):  # the hip reference propagates down the right leg
        assert tr[seg] == pytest.approx(d, rel=1e-12)
    for seg in ("HAT", "thighL", "shankL", "footL"):
        assert tr[seg] == 0.0
    assert tr["overall"] == pytest.approx(d * math.sqrt(3 / 7), rel=1e-12)
    assert s["eq4_integral_rad2s"] == pytest.approx(3 * 0.01 * 2.0, rel=1e-12)
    assert s["ankle_rms_deg"] == pytest.approx(math.degrees(0.2), rel=1e-12)
    assert s["residual_peak_N"] == pytest.approx(50.0, rel=1e-9)  # |(30, 40)| sin
    assert s["residual_rms_N"] == pytest.approx(50.0 / math.sqrt(2), rel=1e-9)  # whole periods
    assert s["body_weight_N"] == pytest.approx(700.0) and s["residual_peak_bw"] == pytest.approx(50 / 700)
    assert s["grf_peak_bw"] == pytest.approx(1500 / 700, rel=1e-9)
    assert s["right_foot_strikes_s"] == pytest.approx([0.5, 1.0, 1.5, 2.0]) and s["strides"] == 3


def test_a_new_algorithm_is_a_class_make_plan_follows():
    """An algorithm that keeps Gauss-Seidel's order but reads every output after doStep (Jacobi's rule)
    gives Jacobi's results: make_plan branches on no algorithm, it follows the object's read placement."""
    from pyorchestrate.cosim.algorithms import Algorithm as Base

    class OrderedLateReads(GaussSeidel):
        name = "ordered-late-reads"
        place_reads = Base.place_reads

    order = ["g3", "d", "g2", "g1", "src"]
    late, jac = run_chain(OrderedLateReads(), order), run_chain(Jacobi(), order)
    np.testing.assert_array_equal(late.data, jac.data)
    assert not np.array_equal(late.data, run_chain(GaussSeidel(), order).data)


def test_an_algorithm_is_an_object_not_a_name():
    with pytest.raises(UserError, match="expected an Algorithm object, e.g. pyorchestrate.cosim.GaussSeidel"):
        Execution(chain_slaves(["src", "g1", "g2", "d", "g3"]), CHAIN, algorithm="jacobi")
