"""Features of a relay limit cycle for the learned identification.

The reference document feeds its regressors three numbers, the relay height
``h``, the output amplitude ``A_p`` and the period ``T``. Those fix the
ultimate point but say nothing about the plant's *shape*, which is exactly
what distinguishes a lag cascade from an FOPDT with the same ultimate point.
So besides them every row carries dimensionless shape features (half-period
asymmetry, output harmonic ratios and phases, the time from a switch to the
peak) and the closed-form estimates themselves, so that a model only has to
learn a correction to a formula that is already right for FOPDT plants.

`extract_features` accepts any object with the attributes of
:class:`relaytune.signals.LimitCycle` (``period``, ``amplitude``,
``half_period_high``, ``half_period_low``, ``relay_amplitude``, ``relay_bias``,
``hysteresis``, ``time_to_peak``, ``y_mean``, ``harmonics``).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from relaytune._validation import as_float, check_positive
from relaytune.exceptions import InvalidDataError

__all__ = [
    "CLOSED_FORM_METHODS",
    "FEATURE_NAMES",
    "THESIS_FEATURES",
    "closed_form_estimates",
    "experiment_features",
    "extract_features",
]

#: the reference document's inputs (Tables 5.1, 5.2)
THESIS_FEATURES = ("h", "A_p", "T")

#: closed-form estimators computed into every row (structure, method)
CLOSED_FORM_METHODS = (
    ("fopdt", "df"),
    ("fopdt", "exact"),
    ("fopdt", "harmonic"),
    ("sopdt", "df"),
    ("sopdt", "harmonic"),
)

#: every feature, in the order models see them
FEATURE_NAMES = (
    "h",
    "A_p",
    "T",
    "log_T",
    "a_norm",
    "bias_ratio",
    "hyst_ratio",
    "asymmetry",
    "peak_time_ratio",
    "mean_norm",
    "y3_ratio",
    "y5_ratio",
    "y3_phase",
    "y5_phase",
    "g1_mag_norm",
    "g1_phase",
    *(f"{s}_{m}_{p}_ratio" for s, m in CLOSED_FORM_METHODS for p in ("T1", "D")),
)

_EPS = 1e-9


def _wrap(phi: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    return float(math.atan2(math.sin(phi), math.cos(phi)))


def _phase_below_zero(g: complex) -> float:
    """Phase of a loop response near -pi, continued into (-2 pi, 0]."""
    phi = math.atan2(g.imag, g.real)
    return phi - 2.0 * math.pi if phi > 0 else phi


def closed_form_estimates(
    h: float,
    amplitude: float,
    period: float,
    *,
    gain: float = 1.0,
    hysteresis: float = 0.0,
    g1: complex | None = None,
) -> dict[str, float]:
    """The closed-form FOPDT/SOPDT estimates the learned models start from.

    Parameters
    ----------
    h, amplitude, period : float
        Relay height, output amplitude ``A_p`` and period ``T`` (s).
    gain : float
        Static gain ``K`` (known or estimated).
    hysteresis : float
        Relay switching level ``eps`` (output units).
    g1 : complex, optional
        ``G(j w)`` at the oscillation frequency from the harmonic analysis;
        without it the harmonic estimates fall back to the DF ultimate point.

    Returns
    -------
    dict
        ``{structure}_{method}_{T1|D}`` in seconds for the methods of
        :data:`CLOSED_FORM_METHODS`:

        * ``df``: describing function ``|G(jw)| = pi a/(4h)``, phase ``-pi + asin(eps/a)``
          (reference eqs. 3.5, 3.6 and the double-pole DF inversion);
        * ``exact``: the exact FOPDT limit cycle ``a = Kh - (Kh - eps) e^{-D/T1}``,
          ``T/2 = D + T1 ln((Kh + a)/(Kh - eps))``;
        * ``harmonic``: the FOPDT / double-pole SOPDT through the measured ``G(jw)``.

        Values are clipped to be positive and finite (a formula outside its
        domain returns its boundary value, never NaN).

    Examples
    --------
    >>> import math
    >>> from relaytune.plants import FOPDT
    >>> k, t1, d, h = 1.0, 10.0, 1.0, 1.0
    >>> a = k * h * (1 - math.exp(-d / t1))
    >>> p = 2 * t1 * math.log(2 * math.exp(d / t1) - 1)
    >>> e = closed_form_estimates(h, a, p, gain=k)
    >>> round(e["fopdt_exact_T1"], 9), round(e["fopdt_exact_D"], 9)
    (10.0, 1.0)
    """
    kh = abs(gain) * h
    w = 2.0 * math.pi / period
    a = min(amplitude, kh * (1.0 - _EPS))
    eps = min(max(hysteresis, 0.0), a * (1.0 - _EPS))
    tiny = _EPS * period
    out: dict[str, float] = {}

    # describing function: |G| = pi a / (4 h), phase = -pi + asin(eps/a)
    mag_df = math.pi * a / (4.0 * h)
    phase_df = -math.pi + math.asin(eps / a) if a > 0 else -math.pi
    ratio = max(abs(gain) / mag_df, 1.0 + _EPS)
    t1 = math.sqrt(ratio**2 - 1.0) / w
    out["fopdt_df_T1"] = max(t1, tiny)
    out["fopdt_df_D"] = max((-phase_df - math.atan(w * t1)) / w, tiny)
    t1 = math.sqrt(ratio - 1.0) / w
    out["sopdt_df_T1"] = max(t1, tiny)
    out["sopdt_df_D"] = max((-phase_df - 2.0 * math.atan(w * t1)) / w, tiny)

    # exact FOPDT limit cycle (symmetric relay, any hysteresis)
    theta = math.log(max((kh - eps) / (kh - a), 1.0 + _EPS))
    denom = theta + math.log((kh + a) / (kh - eps))
    t1 = (period / 2.0) / denom
    out["fopdt_exact_T1"] = max(t1, tiny)
    out["fopdt_exact_D"] = max(theta * t1, tiny)

    # harmonic: the model through the measured G(jw)
    if g1 is None or not np.isfinite(g1) or abs(g1) == 0:
        mag, phase = mag_df, phase_df
    else:
        mag, phase = abs(g1), _phase_below_zero(complex(g1))
    ratio = max(abs(gain) / mag, 1.0 + _EPS)
    t1 = math.sqrt(ratio**2 - 1.0) / w
    out["fopdt_harmonic_T1"] = max(t1, tiny)
    out["fopdt_harmonic_D"] = max((-phase - math.atan(w * t1)) / w, tiny)
    t1 = math.sqrt(ratio - 1.0) / w
    out["sopdt_harmonic_T1"] = max(t1, tiny)
    out["sopdt_harmonic_D"] = max((-phase - 2.0 * math.atan(w * t1)) / w, tiny)
    return out


def _harmonic(limit_cycle: Any, k: int) -> Any | None:
    for hk in getattr(limit_cycle, "harmonics", ()) or ():
        if int(hk.k) == k:
            return hk
    return None


def extract_features(limit_cycle: Any, relay: Any = None, *, gain: float = 1.0) -> dict[str, float]:
    """Feature dict of one limit cycle (the row a learned model sees).

    Parameters
    ----------
    limit_cycle : LimitCycle
        A measured (or simulated) limit cycle, see
        :func:`relaytune.signals.measure_limit_cycle`.
    relay : Relay, optional
        The relay used; its height, bias and hysteresis override the values
        estimated from the data (which is what one knows on a real rig).
    gain : float
        Static gain ``K`` of the plant (given, from a biased relay, or 1).

    Returns
    -------
    dict
        Every name of :data:`FEATURE_NAMES`, plus ``K`` and the closed-form
        estimates in seconds (``fopdt_df_T1`` ...), all finite floats.

    Raises
    ------
    InvalidDataError
        If the limit cycle has a non-positive period or amplitude.

    Examples
    --------
    >>> from relaytune.ml.features import FEATURE_NAMES
    >>> FEATURE_NAMES[:3]
    ('h', 'A_p', 'T')
    """
    gain = as_float("gain", gain)
    if gain == 0 or not math.isfinite(gain):
        raise InvalidDataError(
            f"`gain` must be finite and non-zero; got {gain}. Pass the plant's static gain."
        )
    period = float(limit_cycle.period)
    amplitude = float(limit_cycle.amplitude)
    if not (period > 0 and amplitude > 0 and math.isfinite(period) and math.isfinite(amplitude)):
        raise InvalidDataError(
            f"`limit_cycle` must have a positive period and amplitude; got period={period}, "
            f"amplitude={amplitude}. Measure a sustained oscillation first."
        )
    if relay is not None:
        h = check_positive("relay.amplitude", relay.amplitude)
        bias = float(relay.bias)
        eps = float(relay.hysteresis)
    else:
        h = check_positive("limit_cycle.relay_amplitude", limit_cycle.relay_amplitude)
        bias = float(getattr(limit_cycle, "relay_bias", 0.0) or 0.0)
        eps = float(getattr(limit_cycle, "hysteresis", 0.0) or 0.0)
    kh = abs(gain) * h
    h1, h3, h5 = (_harmonic(limit_cycle, k) for k in (1, 3, 5))
    g1 = complex(h1.G) if h1 is not None else None
    y1 = complex(h1.Y) if h1 is not None else 0j

    def ratio(hk: Any) -> tuple[float, float]:
        if hk is None or abs(y1) == 0:
            return 0.0, 0.0
        y = complex(hk.Y)
        return abs(y) / abs(y1), _wrap(
            math.atan2(y.imag, y.real) - hk.k * math.atan2(y1.imag, y1.real)
        )

    r3, p3 = ratio(h3)
    r5, p5 = ratio(h5)
    t_high = float(getattr(limit_cycle, "half_period_high", period / 2))
    t_low = float(getattr(limit_cycle, "half_period_low", period / 2))
    tpeak = float(getattr(limit_cycle, "time_to_peak", math.nan))
    y_mean = float(getattr(limit_cycle, "y_mean", 0.0) or 0.0)
    est = closed_form_estimates(h, amplitude, period, gain=gain, hysteresis=eps, g1=g1)
    if g1 is not None and abs(g1) > 0:
        g1_mag, g1_phase = abs(g1) / abs(gain), _phase_below_zero(g1)
    else:
        g1_mag, g1_phase = math.pi * amplitude / (4.0 * kh), -math.pi
    feats = {
        "h": h,
        "A_p": amplitude,
        "T": period,
        "log_T": math.log(period),
        "a_norm": amplitude / kh,
        "bias_ratio": bias / h,
        "hyst_ratio": eps / amplitude,
        "asymmetry": (t_high - t_low) / period,
        "peak_time_ratio": tpeak / period if math.isfinite(tpeak) else 0.25,
        "mean_norm": y_mean / kh,
        "y3_ratio": r3,
        "y5_ratio": r5,
        "y3_phase": p3,
        "y5_phase": p5,
        "g1_mag_norm": g1_mag,
        "g1_phase": g1_phase,
    }
    for s, m in CLOSED_FORM_METHODS:
        for p in ("T1", "D"):
            feats[f"{s}_{m}_{p}_ratio"] = est[f"{s}_{m}_{p}"] / period
    feats["K"] = float(gain)
    feats.update(est)
    return feats


def experiment_features(experiment: Any, *, gain: float) -> dict[str, float]:
    """Features of a relay experiment, measured exactly as ``identify`` measures it.

    Training rows and a served prediction go through this one function, so a
    learned model sees the same segmentation, settling test and relay estimate
    (height and hysteresis resolved from ``u`` and the sidecar) that it is
    later asked about; there is no second, faster summary to drift from it.

    Parameters
    ----------
    experiment : Recording or MeasuredExperiment or Problem
        A recorded experiment (measured here with
        :func:`relaytune.identification.measure_experiment`), or an object
        already measured that has ``cycle``, ``relay_height`` and ``hysteresis``.
    gain : float
        Static gain ``K`` the closed-form features use.

    Returns
    -------
    dict
        As :func:`extract_features`.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import Relay, simulate_relay_experiment
    >>> exp = simulate_relay_experiment(FOPDT(1.0, 3.0, 1.0), Relay(), dt=0.01, duration=60.0)
    >>> f = experiment_features(exp.to_recording(), gain=1.0)
    >>> round(f["fopdt_harmonic_T1"], 2), round(f["fopdt_harmonic_D"], 2)
    (3.0, 1.0)
    """
    if not hasattr(experiment, "cycle"):
        from relaytune.identification.experiment import measure_experiment

        experiment = measure_experiment(experiment)
    cycle = replace(experiment.cycle, relay_amplitude=experiment.relay_height,
                    hysteresis=experiment.hysteresis)
    return extract_features(cycle, None, gain=gain)
