"""The reference FOPDT / SOPDT of any plant: the label of every training row.

Definition (issue 4). For an FOPDT (or SOPDT) plant the reference model is the
plant itself. For any other stable plant it is the model with ``K = G(0)``
whose frequency response best matches the plant's over 60 log-spaced
frequencies from ``0.01 w180`` to ``w180`` (``w180`` = the plant's phase
crossover), in the relative least-squares sense

.. math::  \\min \\sum_i |G(j w_i) - \\hat G(j w_i)|^2 / |G(j w_i)|^2 .

The band ends at ``w180`` because that is where a relay experiment sees the
plant and where a PID tuned from the model has to be right.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from relaytune._validation import check_choice
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import FOPDT, SOPDT, Plant

__all__ = [
    "N_FREQUENCIES",
    "STRUCTURES",
    "reference_cost",
    "reference_frequencies",
    "reference_model",
]

#: model structures a reference model can have
STRUCTURES = ("fopdt", "sopdt")
#: number of log-spaced frequencies of the matching band
N_FREQUENCIES = 60
#: lower end of the band as a fraction of ``w180``
BAND_LOW = 0.01


def reference_frequencies(plant: Plant, *, w180: float | None = None) -> NDArray[np.float64]:
    """The 60 log-spaced frequencies (rad/s) from ``0.01 w180`` to ``w180`` of `plant`.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> w = reference_frequencies(FOPDT(1.0, 1.0, 1.0))
    >>> len(w), round(float(w[-1] / w[0]), 6)
    (60, 100.0)
    """
    if w180 is None:
        w180 = plant.phase_crossover()
    return np.geomspace(BAND_LOW * w180, w180, N_FREQUENCIES)


def _model_response(
    params: NDArray[np.float64], gain: float, w: NDArray[np.float64], structure: str
) -> NDArray[np.complex128]:
    s = 1j * w
    if structure == "fopdt":
        t1, d = params
        return gain * np.exp(-s * d) / (t1 * s + 1.0)
    if structure == "double":
        t1, d = params
        return gain * np.exp(-s * d) / (t1 * s + 1.0) ** 2
    t1, t2, d = params
    return gain * np.exp(-s * d) / ((t1 * s + 1.0) * (t2 * s + 1.0))


def reference_cost(plant: Plant, model: Plant) -> float:
    """The matching cost ``sum |G - G_hat|^2 / |G|^2`` of `model` against `plant` over the band.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> g = FOPDT(1.0, 2.0, 0.5)
    >>> reference_cost(g, g)
    0.0
    """
    w = reference_frequencies(plant)
    g = plant.frequency_response(w)
    gh = model.frequency_response(w)
    return float(np.sum(np.abs(g - gh) ** 2 / np.abs(g) ** 2))


def _starts(g180: complex, w180: float, gain: float, structure: str) -> list[NDArray[np.float64]]:
    """Starting points: the model that passes exactly through the plant's ultimate point, and spreads of it."""
    ratio = max(abs(gain) / abs(g180), 1.0 + 1e-6)
    starts = []
    if structure == "fopdt":
        t1 = np.sqrt(ratio**2 - 1.0) / w180
        d = max((np.pi - np.arctan(w180 * t1)) / w180, 1e-3 / w180)
        for f in (1.0, 3.0):
            starts.append(np.array([t1 * f, d]))
        return starts
    t1 = np.sqrt(ratio - 1.0) / w180
    d = max((np.pi - 2.0 * np.arctan(w180 * t1)) / w180, 1e-3 / w180)
    if structure == "double":
        for f in (1.0, 3.0):
            starts.append(np.array([t1 * f, d]))
    else:
        starts.append(np.array([t1, t1, d]))
        starts.append(np.array([2.0 * t1, 0.3 * t1, d]))
        starts.append(np.array([t1, 0.05 * t1, d]))
    return starts


def reference_model(
    plant: Plant, structure: str = "fopdt", *, double_pole: bool = False, w180: float | None = None
) -> FOPDT | SOPDT:
    """The reference FOPDT or SOPDT of `plant` (the label definition of the ML layer).

    Parameters
    ----------
    plant : Plant
        A stable plant with a non-zero static gain and a phase crossover.
    structure : {'fopdt', 'sopdt'}
        ``'fopdt'``: ``K e^{-Ds}/(T1 s + 1)``. ``'sopdt'``:
        ``K e^{-Ds}/((T1 s + 1)(T2 s + 1))`` with ``T1 >= T2`` (a double pole
        when the best fit has ``T1 = T2``).
    double_pole : bool
        With ``structure='sopdt'``: fit the reference document's
        ``K e^{-Ds}/(T1 s + 1)^2`` (eq. 3.14) instead of two free lags.
    w180 : float, optional
        The plant's phase crossover if already known (saves recomputing it).

    Returns
    -------
    FOPDT or SOPDT
        `plant` itself when it already has the requested structure; otherwise
        the model with ``K = G(0)`` minimising ``sum |G(jw) - G_hat(jw)|^2 / |G(jw)|^2``
        over 60 log-spaced ``w`` in ``[0.01 w180, w180]``, found by
        :func:`scipy.optimize.least_squares` (log-parameters, three starts
        around the model through the plant's ultimate point; the best is kept).

    Raises
    ------
    InvalidParameterError
        For an unknown `structure`, an integrating or unstable plant, or a
        plant without a phase crossover.

    Examples
    --------
    >>> from relaytune.plants import parse_plant_spec
    >>> ref = reference_model(parse_plant_spec("lags:K=1,T=0.1x3+0.001x5,D=0"))
    >>> type(ref).__name__, round(ref.time_constant, 3), round(ref.dead_time, 3)
    ('FOPDT', 0.269, 0.112)
    """
    structure = check_choice("structure", structure, STRUCTURES)
    if not isinstance(plant, Plant):
        raise InvalidParameterError(
            f"`plant` must be a relaytune Plant; got {type(plant).__name__}. Build one with parse_plant_spec()."
        )
    if structure == "fopdt" and isinstance(plant, FOPDT):
        return plant
    if structure == "sopdt" and isinstance(plant, SOPDT) and (plant.double_pole or not double_pole):
        return plant
    if plant.integrating or not plant.stable:
        raise InvalidParameterError(
            f"`plant` must be stable and non-integrating for a reference model; got {plant.spec}. "
            "Use the closed-form identification for integrating or unstable plants."
        )
    gain = plant.static_gain
    if gain == 0.0 or not np.isfinite(gain):
        raise InvalidParameterError(
            f"`plant` must have a finite non-zero static gain; got G(0)={gain} for {plant.spec}."
        )
    w = reference_frequencies(plant, w180=w180)
    g = plant.frequency_response(w)
    w180 = float(w[-1])
    scale = 1.0 / w180

    s = 1j * w
    absg = np.abs(g)

    kind = "double" if structure == "sopdt" and double_pole else structure

    lo, hi = np.log(1e-9 * scale), np.log(1e6 * scale)

    def model(x: NDArray[np.float64]) -> NDArray[np.complex128]:
        # 'lm' has no bounds: clip inside so that a wild step cannot overflow
        return _model_response(np.exp(np.clip(x, lo, hi)), gain, w, kind)

    def residuals(x: NDArray[np.float64]) -> NDArray[np.float64]:
        rel = (g - model(x)) / absg
        return np.concatenate([rel.real, rel.imag])

    def jacobian(x: NDArray[np.float64]) -> NDArray[np.float64]:
        # derivatives with respect to the log-parameters, analytic
        p = np.exp(np.clip(x, lo, hi))
        gh = model(x)
        order = 2.0 if kind == "double" else 1.0
        cols = [-gh * (-order * s * p[i] / (p[i] * s + 1.0)) for i in range(len(p) - 1)]
        cols.append(-gh * (-s * p[-1]))
        jc = np.stack(cols, axis=1) / absg[:, None]
        return np.concatenate([jc.real, jc.imag])

    best = None
    for x0 in _starts(complex(g[-1]), w180, gain, kind):
        sol = least_squares(
            residuals,
            np.clip(np.log(x0), lo, hi),
            jac=jacobian,
            method="lm",
            xtol=1e-11,
            ftol=1e-11,
        )
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None  # _starts always gives starts
    best_x = np.clip(best.x, lo, hi)
    p = np.exp(best_x)
    if kind == "fopdt":
        return FOPDT(gain=gain, time_constant=float(p[0]), dead_time=float(p[1]))
    if kind == "double":
        return SOPDT(gain=gain, time_constant=float(p[0]), dead_time=float(p[1]))
    t1, t2 = float(max(p[0], p[1])), float(min(p[0], p[1]))
    if np.isclose(t1, t2, rtol=1e-6):
        return SOPDT(gain=gain, time_constant=t1, dead_time=float(p[2]))
    return SOPDT(gain=gain, time_constant=t1, dead_time=float(p[2]), time_constant2=t2)


#: target columns written by :func:`reference_targets` (structure -> parameter -> column)
TARGET_COLUMNS = {
    "fopdt": {"T1": "fopdt_T1", "D": "fopdt_D"},
    "sopdt": {"T1": "sopdt_T1", "D": "sopdt_D"},
}


def reference_targets(plant: Plant, *, w180: float | None = None) -> dict[str, float]:
    """The training labels of `plant`: reference FOPDT and double-pole SOPDT parameters.

    Returns
    -------
    dict
        ``K`` (``G(0)``), ``w180``, ``fopdt_T1``, ``fopdt_D``, ``sopdt_T1``, ``sopdt_D``
        (the SOPDT is the reference document's ``K e^{-Ds}/(T1 s+1)^2``).

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> t = reference_targets(FOPDT(1.0, 10.0, 1.0))
    >>> t["fopdt_T1"], t["fopdt_D"]
    (10.0, 1.0)
    """
    if w180 is None:
        w180 = plant.phase_crossover()
    f = reference_model(plant, "fopdt", w180=w180)
    s = reference_model(plant, "sopdt", double_pole=True, w180=w180)
    return {
        "K": float(plant.static_gain),
        "w180": float(w180),
        "fopdt_T1": float(f.time_constant),
        "fopdt_D": float(f.dead_time),
        "sopdt_T1": float(s.time_constant),
        "sopdt_D": float(s.dead_time),
    }
