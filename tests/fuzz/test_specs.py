"""Plant spec strings, as typed on the command line: a plant or one InvalidParameterError."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from fuzz_strategies import WIDE_POSITIVE, fuzz_settings, plant_specs
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import Plant, parse_plant_spec


@fuzz_settings(300)
@given(plant_specs())
def test_specs_parse_or_raise_a_parameter_error(spec):
    message, plant = "", None
    try:
        plant = parse_plant_spec(spec)
    except InvalidParameterError as err:
        message = str(err)
    assert "\n" not in message, message
    if plant is None:
        return
    assert isinstance(plant, Plant)
    assert plant.spec  # and it describes itself


@fuzz_settings(30)
@given(kind=st.sampled_from(["lags:K=1,T=", "circuit:R=", "circuit:C=10u,R="]),
       value=st.sampled_from(["0.1", "10k", "1e-9"]),
       count=st.one_of(st.integers(41, 10**12), st.sampled_from([10**15, 99999999999])))
def test_huge_repeat_counts_are_refused_before_allocating(kind, value, count):
    try:
        parse_plant_spec(f"{kind}{value}x{count}")
    except InvalidParameterError:
        return
    raise AssertionError("accepted")  # pragma: no cover


@fuzz_settings(150)
@given(spec=plant_specs(), dt=st.one_of(st.none(), WIDE_POSITIVE), duration=st.one_of(st.none(), WIDE_POSITIVE))
def test_simulation_sizes_are_checked_before_allocating(spec, dt, duration):
    """Any plant with any --dt/--duration: a bounded job or one RelayTuneError (no kernel is run)."""
    import warnings

    from relaytune.exceptions import RelayTuneError
    from relaytune.relay import Relay
    from relaytune.relay.experiment import MAX_STEPS, prepare_job

    try:
        plant = parse_plant_spec(spec)
    except InvalidParameterError:
        return
    message, job = "", None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a plant's own warnings are not the point here
            job = prepare_job(plant, Relay(), dt=dt, duration=duration)
    except RelayTuneError as err:
        message = str(err)
    assert "\n" not in message, message
    if job is None:
        return
    assert 3 <= job.n_steps <= MAX_STEPS + 1
    assert plant.dead_time / job.dt <= MAX_STEPS
    if dt is not None:
        assert job.dt == dt  # an explicit step is never replaced silently
