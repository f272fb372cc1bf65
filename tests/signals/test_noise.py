"""The limit cycle's noise estimate against the white noise and ADC step injected (seeded).

References: the simulator's `noise_std` and the ADC step ``q`` it rounds to; the
noise a sample carries is ``sqrt(noise_std^2 + q^2/12)``, and ``q/sqrt(12)`` alone
on a noise-free quantised record. Records are firmware-style logs (0/100 % heater
relay decided at the samples, 0..300 degC ADC) at 12-100 samples per period.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import warnings

import numpy as np
import pytest

from firmware_logs import firmware_log
from relaytune.cli.main import main
from relaytune.io import write_experiment
from relaytune.plants import FOPDT, SOPDT
from relaytune.signals import measure_limit_cycle
from relaytune.signals.noise import _along_lag, _along_phase, _along_time

HEATERS = {"fopdt": (FOPDT(2.5, 60.0, 15.0), 125.0), "sopdt": (SOPDT(2.0, 40.0, 8.0), 105.0)}


def _truth(bits, noise):
    q = 0.0 if bits is None else 300.0 / 2**bits
    return math.sqrt((5.0 * noise) ** 2 + q * q / 12.0)


def _measure(rec):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # coarse-sampling notes
        return measure_limit_cycle(rec)


def test_each_estimate_reads_pure_white_noise_as_its_std(rng):
    # the normalisations (sqrt 6, the neighbours' weights, sqrt 12) against the injected std
    sigma = 0.3
    y = rng.normal(0.0, sigma, 60000)
    phase = rng.uniform(0.0, 1.0, y.size)
    first = np.arange(0, y.size, 50).astype(np.intp)
    for est in (_along_time(y), _along_phase(phase, y), _along_lag(y, first, y.size)):
        assert est == pytest.approx(sigma, rel=0.03)
    # ties in phase (a cycle locked to the sample grid) weigh the neighbours half each
    assert _along_phase(np.repeat(np.linspace(0, 1, 600, endpoint=False), 100), y) == \
        pytest.approx(sigma, rel=0.03)


# (the noise-free quantised SOPDT at 40 samples per period is left out: its cycle never
# repeats, the record does not settle)
FIRMWARE_CASES = [(plant, spp, bits, noise) for plant in HEATERS for spp in (12, 19, 20, 25, 40, 100)
                  for bits, noise in ((12, 0.02), (None, 0.02), (8, 0.1), (10, 0.0))
                  if (plant, spp, noise) != ("sopdt", 40, 0.0)]


@pytest.mark.parametrize(("plant", "spp", "bits", "noise"), FIRMWARE_CASES)
def test_firmware_log_noise_within_20_percent(plant, spp, bits, noise):
    model, setpoint = HEATERS[plant]
    lc = _measure(firmware_log(model, spp, bits=bits, noise=noise, seed=spp, setpoint=setpoint))
    # no noise, only the ADC: the rounding error, q/sqrt(12), however the cycle falls on the grid
    assert lc.noise_std == pytest.approx(_truth(bits, noise), rel=0.2)


@pytest.mark.parametrize(("plant", "spp", "seed"), [("fopdt", 19, 145), ("sopdt", 20, 152)])
def test_grid_locked_firmware_log(plant, spp, seed):
    # the trial's case: the period a whole number of samples, so every cycle samples the same
    # phases; the residual about the interpolated fold read 1.8x (fopdt) and 1.4x (sopdt)
    model, setpoint = HEATERS[plant]
    lc = _measure(firmware_log(model, spp, bits=12, noise=0.02, seed=seed, setpoint=setpoint))
    per = lc.period / lc.dt
    assert abs(per - round(per)) < 0.03
    assert lc.noise_std == pytest.approx(_truth(12, 0.02), rel=0.15)


@pytest.mark.parametrize("spp", [20, 40, 100])
@pytest.mark.parametrize("plant", ["fopdt", "sopdt"])
def test_analog_relay_noise_within_30_percent(spp, plant):
    # an analog relay's cycles jitter with the noise at the switches, which the estimate along
    # the phase reads as noise too: within 30 % from 20 samples per period
    model, setpoint = HEATERS[plant]
    rec = firmware_log(model, spp, bits=12, noise=0.02, seed=spp + 1, setpoint=setpoint,
                       switching="exact")
    assert _measure(rec).noise_std == pytest.approx(_truth(12, 0.02), rel=0.3)


def test_clean_fine_sampled_cycle_has_no_noise():
    lc = _measure(firmware_log(HEATERS["sopdt"][0], 1000, bits=None, noise=0.0, setpoint=105.0))
    assert lc.noise_std < 1e-6 * lc.amplitude


def test_tune_takes_the_recorded_noise(tmp_path):
    # `relaytune tune RUN.CSV` on a relay decided at the samples: the loop's noise is the record's
    rec = firmware_log(HEATERS["fopdt"][0], 19, bits=12, noise=0.02, seed=145)
    path, _ = write_experiment(rec, tmp_path / "heater.csv")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["tune", str(path), "--json"]) == 0
    cond = json.loads(out.getvalue())["conditions"]
    assert cond["sample_time"] == pytest.approx(float(np.median(np.diff(rec.t))))
    assert cond["noise_std"] == pytest.approx(_truth(12, 0.02), rel=0.15)
