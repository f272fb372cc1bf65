"""Experiment options: noise, quantisation, PID (online scheme), load steps, seeds, bad input."""

from __future__ import annotations

import control
import numpy as np
import pytest
from numba import njit

from relaytune._engine.propagate import state_at, state_at1
from relaytune.exceptions import InvalidParameterError, SimulationError
from relaytune.plants import FOPDT, SOPDT, ReferenceCircuit, UnstableFOPDT
from relaytune.plants._discretize import discretize
from relaytune.relay import PID, Relay, simulate_relay_batch, simulate_relay_experiment
from relaytune.relay._runner import run_single


def test_same_seed_same_experiment_and_noise_statistics():
    plant = FOPDT(1.0, 2.0, 1.0)
    a = simulate_relay_experiment(plant, Relay(hysteresis=0.1), noise_std=0.02, rng=5, duration=60)
    b = simulate_relay_experiment(plant, Relay(hysteresis=0.1), noise_std=0.02, rng=5, duration=60)
    c = simulate_relay_experiment(plant, Relay(hysteresis=0.1), noise_std=0.02, rng=6, duration=60)
    np.testing.assert_array_equal(a.y, b.y)
    assert not np.array_equal(a.y, c.y)
    resid = a.y - a.y_true
    assert resid.std() == pytest.approx(0.02, rel=0.02)
    assert a.settings.seed == 5


def test_coloured_noise_has_the_requested_correlation():
    exp = simulate_relay_experiment(FOPDT(1.0, 2.0, 1.0), Relay(), dt=0.01, duration=400,
                                    noise_std=0.05, noise_correlation_time=0.1, rng=1)
    w = exp.y - exp.y_true
    lag1 = np.corrcoef(w[:-1], w[1:])[0, 1]
    assert lag1 == pytest.approx(np.exp(-0.01 / 0.1), abs=0.01)
    assert w.std() == pytest.approx(0.05, rel=0.05)


def test_quantised_sensor():
    exp = simulate_relay_experiment(FOPDT(1.0, 2.0, 1.0), Relay(), quantization=0.01, duration=30)
    np.testing.assert_allclose(exp.y / 0.01, np.round(exp.y / 0.01), atol=1e-9)
    assert np.abs(exp.y - exp.y_true).max() <= 0.005 + 1e-12


def test_pid_closed_loop_matches_python_control_for_small_steps():
    # relay=None with a PI controller: a plain closed loop; delay-free so python-control is exact
    plant = SOPDT(1.0, 2.0, 0.0, 0.5)
    pid = PID(kp=2.0, ki=1.0, kd=0.0)
    exp = simulate_relay_experiment(plant, None, pid=pid, dt=0.001, duration=15.0,
                                    setpoint_step=(0.0, 1.0))
    loop = control.feedback(control.tf([2.0, 1.0], [1.0, 0.0]) * control.tf([1.0], [1.0, 2.5, 1.0]))
    _, y_ref = control.forced_response(loop, exp.t, np.ones_like(exp.t))
    # a digital PI (rectangular integration, one-sample measurement) differs by O(dt)
    np.testing.assert_allclose(exp.y_true, y_ref, atol=3e-3)


def test_load_step_offset_of_p_control():
    # P control of K/(T s+1): a load step d on the input leaves y = K d/(1 + K kp)
    plant = FOPDT(2.0, 1.0, 0.0)
    exp = simulate_relay_experiment(plant, None, pid=PID(kp=1.5, ki=0.0, kd=0.0), dt=0.001,
                                    duration=20.0, load_disturbance=(5.0, 0.4))
    assert exp.y_true[-1] == pytest.approx(2.0 * 0.4 / (1 + 2.0 * 1.5), rel=1e-6)
    assert abs(exp.y_true[exp.t < 5.0]).max() < 1e-12


def test_online_scheme_oscillates_faster_with_parallel_pid():
    # the PID adds phase lead: the online limit cycle is at a higher frequency than offline
    plant = FOPDT(1.0, 3.0, 1.0)
    off = simulate_relay_experiment(plant, Relay(), duration=80)
    on = simulate_relay_experiment(plant, Relay(), pid=PID(kp=0.5, ki=0.1, kd=0.3), duration=80)
    p_off = np.diff(off.switch_times[-9:]).mean() * 2
    p_on = np.diff(on.switch_times[-9:]).mean() * 2
    assert on.settings.scheme == "online"
    assert p_on < p_off


@pytest.mark.parametrize("plant", [FOPDT(1.0, 0.7, 0.3), SOPDT(2.0, 1.0, 0.4, 0.3), ReferenceCircuit()])
@pytest.mark.parametrize("relay", [Relay(), Relay(amplitude=2.0, hysteresis=0.05, bias=0.4),
                                   Relay(switching="sample", hysteresis=0.02)])
def test_relay_kernel_agrees_with_general_loop(plant, relay, rng):
    # two implementations: the relay-only kernel and the general loop (PID/load capable)
    dt, n = 0.002, 8000
    disc = discretize(plant.state_space(), dt)
    noise = rng.normal(0.0, 0.01, n)
    fast = run_single(disc, n, relay, None, 0.0, 0.0, 0.0, None, None, noise, 0.0, 4000)
    general = run_single(disc, n, relay, None, 0.0, 0.0, 0.0, None, None, noise, 0.0, 4000,
                         force_general=True)
    assert general[4] == 0
    np.testing.assert_array_equal(fast[3], general[3])
    np.testing.assert_array_equal(fast[0], general[0])


def test_batch_equals_single_runs():
    rng = np.random.default_rng(3)
    plants = [FOPDT(1.0, rng.uniform(0.2, 5), rng.uniform(0.1, 1)) for _ in range(5)]
    plants += [SOPDT(1.0, rng.uniform(0.2, 3), rng.uniform(0.1, 1), 0.3) for _ in range(4)]
    relays = [Relay(amplitude=rng.uniform(1, 3), hysteresis=rng.choice([0.0, 0.05]),
                    bias=rng.choice([0.0, 0.2])) for _ in plants]
    batch = simulate_relay_batch(plants, relays, dt=0.004, duration=40.0, noise_std=0.01, rng=42)
    seeds = np.random.SeedSequence(42).spawn(len(plants))
    for plant, relay, seed, got in zip(plants, relays, seeds, batch, strict=True):
        one = simulate_relay_experiment(plant, relay, dt=0.004, duration=40.0, noise_std=0.01, rng=seed)
        np.testing.assert_array_equal(got.y, one.y)
        np.testing.assert_array_equal(got.u, one.u)
        np.testing.assert_array_equal(got.switch_times, one.switch_times)


def test_batch_reduce_and_progress():
    plants = [FOPDT(1.0, t1, 1.0) for t1 in (0.5, 1.0, 2.0)]
    seen = []
    out = simulate_relay_batch(plants, dt=0.01, duration=30, reduce=lambda e: e.plant.spec,
                               progress=seen.append)
    assert out == [p.spec for p in plants]
    assert sum(seen) == 3


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"dt": -0.1}, "dt"),
        ({"dt": 0.0}, "dt"),
        ({"duration": float("nan")}, "duration"),
        ({"noise_std": -1.0}, "noise_std"),
        ({"load_disturbance": (1.0,)}, "load_disturbance"),
        ({"dt": 1.0, "duration": 1.0}, "duration"),
        ({"operating_point": 3.0}, "operating_point"),
    ],
)
def test_bad_arguments(kwargs, needle):
    with pytest.raises(InvalidParameterError, match=needle):
        simulate_relay_experiment(FOPDT(1.0, 1.0, 1.0), Relay(), **kwargs)


def test_bad_batch_lengths_and_divergence():
    with pytest.raises(InvalidParameterError, match="dt"):
        simulate_relay_batch([FOPDT(1, 1, 1)] * 2, dt=[0.1, 0.1, 0.1])
    # an unstable FOPDT with D/T1 > ln 2 has no limit cycle under an ideal relay
    with pytest.raises(SimulationError, match="diverged"):
        simulate_relay_experiment(UnstableFOPDT(1.0, 1.0, 1.0), Relay(), dt=0.01, duration=200.0)


@njit
def _state_at(A, B, norm_a, x0, tau, fdt, g_b, g_a, level, ev_off, ev_d, n_ev, out, work):
    # the engine's inner kernels have no Python wrapper: call them from a jitted function
    state_at(A, B, norm_a, x0, tau, fdt, g_b, g_a, level, ev_off, ev_d, n_ev, out, work)


@njit
def _state_at1(a, b, x0, tau, fdt, g_b, g_a, level, ev_off, ev_d, n_ev):
    return state_at1(a, b, x0, tau, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)


def test_scalar_event_propagation_equals_the_array_propagator(rng):
    # the event path of first-order plants uses a scalar copy of _state_at: same numbers
    A, B = np.array([[-0.7]]), np.array([1.3])
    work, out = np.empty((4, 1)), np.empty(1)
    for _ in range(50):
        n_ev = int(rng.integers(0, 4))
        ev_off = np.sort(rng.uniform(0.0, 0.01, 4))
        ev_d = rng.normal(size=4)
        x0, tau, fdt = rng.normal(), rng.uniform(0.0, 0.01), rng.choice([0.0, rng.uniform(0, 0.01)])
        g_b, g_a, level = rng.normal(size=3)
        _state_at(A, B, 0.7, np.array([x0]), tau, fdt, g_b, g_a, level, ev_off, ev_d, n_ev, out,
                  work)
        got = _state_at1(-0.7, 1.3, x0, tau, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)
        assert got == out[0]


@pytest.mark.parametrize(
    ("plant", "kwargs", "needle"),
    [
        # each raised OverflowError (a step count or a dead-time split converted from inf)
        (FOPDT(1.0, 10.0, 1.0), {"duration": 1e300, "dt": 1e-300}, "asks for inf samples"),
        (FOPDT(1.0, 10.0, 1.0), {"dt": 1e-320}, r"samples, more than the 5e\+07"),
        (FOPDT(1.0, 10.0, 1.0), {"duration": 1e308}, "asks for inf samples"),
        (FOPDT(1.0, 5.0, 1e308), {}, "estimated oscillation period"),
        (FOPDT(1.0, 5.0, 1e308), {"dt": 1e-3, "duration": 100.0}, "the dead time of `plant`"),
        (FOPDT(1.0, 5.0, 0.0), {}, "give `dt` and `duration`"),
    ],
)
def test_arithmetic_edges_are_errors_that_name_the_input(plant, kwargs, needle):
    with pytest.raises(InvalidParameterError, match=needle):
        simulate_relay_experiment(plant, Relay(), **kwargs)


def test_a_step_asked_for_is_kept():
    # with the default duration, an explicit dt is used as given (it used to be coarsened)
    exp = simulate_relay_experiment(FOPDT(1.0, 1.0, 1.0), Relay(), dt=1e-4)
    assert exp.settings.dt == 1e-4


def _control_cases():
    delayed = control.tf([2.5], [60.0, 1.0])
    delayed.dead_time = 15.0  # python-control has no delay; relaytune reads this attribute
    double = control.tf([1.0], [1.0, 2.0, 1.0])
    double.dead_time = 0.3
    zero = control.tf([0.5, 1.0], [2.0, 3.0, 1.0])
    zero.dead_time = 0.5
    from relaytune.plants import TransferFunctionPlant

    return [
        (delayed, FOPDT(2.5, 60.0, 15.0), Relay(amplitude=50.0, bias=50.0), 100.0),
        (double, SOPDT(1.0, 1.0, 0.3), Relay(), 0.0),
        (FOPDT(2.0, 5.0, 1.0).to_control(), FOPDT(2.0, 5.0, 1.0), Relay(amplitude=2.0), 0.0),
        (zero, TransferFunctionPlant(num=(0.25, 0.5), den=(1.0, 1.5, 0.5), dead_time=0.5),
         Relay(hysteresis=0.02), 0.0),
    ]


@pytest.mark.parametrize(("sys", "plant", "relay", "setpoint"), _control_cases())
def test_a_python_control_system_simulates_as_its_plant_bit_for_bit(sys, plant, relay, setpoint):
    kw = {"dt": plant.dead_time / 7 if plant.dead_time else 0.01, "setpoint": setpoint,
          "noise_std": 0.01, "rng": 3}
    kw["duration"] = 40 * 2 * np.pi / plant.phase_crossover()
    got = simulate_relay_experiment(sys, relay, **kw)
    ref = simulate_relay_experiment(plant, relay, **kw)
    assert got.plant == plant
    for name in ("t", "u", "y", "y_true", "switch_times"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    assert got.switch_times.size > 20
    # in a batch (noise-free: a batch draws one seed per experiment) next to its plant
    kw.pop("noise_std")
    first, second = simulate_relay_batch([sys, plant], relay, **kw)
    assert first.plant == plant
    np.testing.assert_array_equal(first.y, second.y)
    np.testing.assert_array_equal(first.switch_times, second.switch_times)


def test_a_model_of_another_library_is_refused_with_the_conversion_to_use():
    from scipy import signal

    with pytest.raises(InvalidParameterError, match="plant_from_control"):
        simulate_relay_experiment(signal.lti([1.0], [1.0, 1.0]), Relay(), dt=0.01, duration=1.0)
