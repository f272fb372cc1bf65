"""Firmware-style relay logs: a 0/100 % heater relay, quantised y, white noise, no sidecar."""

from __future__ import annotations

import math

from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.signals import Recording

AMBIENT = 25.0  # degC, the heater's rest


def firmware_log(plant, samples_per_period, *, bits=10, noise=0.01, seed=1, setpoint=125.0,
                 switching="sample"):
    """A 0/100 % heater relay decided at the samples (or analog: ``switching='exact'``).

    `samples_per_period` counts samples per ultimate period (the relay's own period
    differs), `bits` is the ADC's over 0..300 degC (None: not quantised), `noise` the
    white noise std as a fraction of 5 degC.
    """
    period = 2 * math.pi / plant.phase_crossover()
    exp = simulate_relay_experiment(
        plant, Relay.asymmetric(high=100.0, low=0.0, switching=switching),
        dt=period / samples_per_period, duration=40 * period, noise_std=noise * 5.0,
        quantization=0.0 if bits is None else 300.0 / 2**bits, setpoint=setpoint,
        operating_point=(0.0, AMBIENT), rng=seed)
    return Recording(t=exp.t, y=exp.y, u=exp.u)
