"""Everything one relay experiment says, in one object: :func:`analyze_experiment`.

The analysis runs the existing layers in order and keeps every intermediate
result, including failures: the limit cycle (:func:`relaytune.signals.measure_limit_cycle`),
every identification method (:func:`relaytune.identification.identify`, and
``relaytune.ml.identify_ml`` when it is installed), every tuning rule on the
recommended model (:func:`relaytune.tuning.tune_pid`), the Ziegler–Nichols
baseline from the classic relay estimate ``Ku = 4h/(pi a)``, and, when the true
plant is known (simulation), each tuning's robustness and load IAE on that plant.
A method or rule that fails is recorded with its error message instead of
stopping the analysis; every warning raised on the way is collected with the
stage it came from. Figures and the HTML page are built from this object by
:mod:`relaytune.reports.figures` and :mod:`relaytune.reports.html`.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np

from relaytune._validation import as_float, check_choice, check_nonnegative, check_positive
from relaytune.exceptions import (
    IdentificationError,
    InvalidDataError,
    InvalidParameterError,
    RelayTuneError,
)
from relaytune.identification import (
    STRUCTURES,
    Identification,
    identify,
    measure_experiment,
    method_names,
)
from relaytune.identification.methods import METHODS as BUILTIN_METHODS
from relaytune.identification.methods import plugin_names
from relaytune.identification.selection import MAX_MISFIT, waveform_misfit
from relaytune.plants import Plant
from relaytune.signals import LimitCycle, Recording
from relaytune.tuning import (
    CONTROLLERS,
    RULES,
    ClosedLoopMetrics,
    Margins,
    Tuning,
    evaluate_closed_loop,
    robustness,
    tune_from_ultimate,
    tune_pid,
    ultimate_from_relay,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "ANALYSIS_METHODS",
    "BASELINE",
    "RECOMMENDATION_ORDER",
    "Analysis",
    "TrueEvaluation",
    "analyze_experiment",
    "operating_output",
]

#: identification methods of a full analysis: every registered one but the reference's
#: invalid SOPDT formula ('ml' needs the [ml] extra and a trained model)
ANALYSIS_METHODS: tuple[str, ...] = (*(m for m in BUILTIN_METHODS if m != "df-thesis"), "auto",
                                     *plugin_names())
#: name of the Ziegler–Nichols baseline from the classic relay estimate
BASELINE = "zn-relay"
#: when 'auto' fails, the first method in this order that worked is recommended
RECOMMENDATION_ORDER: tuple[str, ...] = ("auto", "harmonic", "fit", "exact", "df", "ml")


@dataclass(frozen=True, slots=True)
class TrueEvaluation:
    """A tuning checked on the true plant (known in simulation).

    Attributes
    ----------
    ms : float
        Maximum sensitivity on the true plant (inf if the loop is unstable).
    iae_load : float
        IAE of a unit load step at the plant input, on the true plant.
    margins : Margins
    metrics : ClosedLoopMetrics
        Including the simulated setpoint and load responses.
    """

    ms: float
    iae_load: float
    margins: Margins
    metrics: ClosedLoopMetrics

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready scalars (responses left out)."""
        return {"ms": self.ms, "iae_load": self.iae_load, "margins": self.margins.to_dict(),
                "metrics": self.metrics.to_dict()}


@dataclass(frozen=True)
class Analysis:
    """The full analysis of one relay experiment (result of :func:`analyze_experiment`).

    Attributes
    ----------
    recording : Recording
        The analysed data.
    source : str
        Where the data came from (file name, or the recording's metadata ``source``).
    structure : str
        Model structure identified ('fopdt', 'sopdt', ...).
    controller : str
        'pi' or 'pid'.
    limit_cycle : LimitCycle
        The measured limit cycle.
    identifications : dict
        method -> :class:`~relaytune.identification.Identification`, or the error
        message (str) if the method failed or is not available.
    recommended_method : str
        Key of the identification the tunings are computed on.
    identification_reason : str
        Why that identification was chosen.
    tunings : dict
        rule -> :class:`~relaytune.tuning.Tuning` (with predicted metrics and margins on
        the recommended model), or the error message (str). ``'auto'`` is the
        recommended tuning; :data:`BASELINE` the Ziegler–Nichols PID from the classic
        ``Ku = 4h/(pi sqrt(a^2 - eps^2))``, ``Pu = period``.
    recommended_rule : str
        Key of the recommended tuning in `tunings` (``'auto'`` unless it failed).
    recommendation : str
        The recommendation's reason, as a sentence.
    true_plant : Plant or None
        The true plant when known (simulation).
    true : dict
        rule -> :class:`TrueEvaluation` (or error message) when `true_plant` is known.
    warnings : tuple of str
        Every warning, prefixed by the stage it came from.
    ms_target : float
        Robustness target of the recommendation.
    gain : float or None
        The static gain given by the user (None: measured or assumed by each method).
    model_misfit : float
        How far the recommended model's exact response is from the recorded cycles
        (relative RMS, noise removed; NaN where it cannot be judged).
    """

    recording: Recording
    source: str
    structure: str
    controller: str
    limit_cycle: LimitCycle
    identifications: dict[str, Identification | str]
    recommended_method: str
    identification_reason: str
    tunings: dict[str, Tuning | str]
    recommended_rule: str
    recommendation: str
    true_plant: Plant | None = None
    true: dict[str, TrueEvaluation | str] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    ms_target: float = 1.6
    gain: float | None = None
    model_misfit: float = math.nan

    @property
    def reproduces_data(self) -> bool:
        """The recommended model reproduces the recorded cycles, so its tunings are recommended."""
        return not math.isfinite(self.model_misfit) or self.model_misfit <= MAX_MISFIT

    @property
    def identification(self) -> Identification:
        """The recommended identification."""
        chosen = self.identifications[self.recommended_method]
        assert isinstance(chosen, Identification)  # only a method that produced a model is recommended
        return chosen

    @property
    def model(self) -> Plant:
        """The recommended identified model."""
        return self.identification.model

    @property
    def tuning(self) -> Tuning:
        """The recommended tuning.

        Raises
        ------
        InvalidDataError
            If no tuning rule produced a controller (the reasons are in :attr:`tunings`).
        """
        tuned = self.tunings.get(self.recommended_rule)
        if not isinstance(tuned, Tuning):
            raise InvalidDataError(f"no tuning rule produced a controller ({tuned}); see `tunings`.")
        return tuned

    def successful_identifications(self) -> dict[str, Identification]:
        """The methods that produced a model, in analysis order."""
        return {k: v for k, v in self.identifications.items() if isinstance(v, Identification)}

    def successful_tunings(self) -> dict[str, Tuning]:
        """The rules that produced a controller, in analysis order."""
        return {k: v for k, v in self.tunings.items() if isinstance(v, Tuning)}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (no sample arrays): the report's numbers."""
        return {
            "source": self.source,
            "structure": self.structure,
            "controller": self.controller,
            "samples": int(self.recording.t.size),
            "limit_cycle": self.limit_cycle.to_dict(),
            "identifications": {k: (v.to_dict() if isinstance(v, Identification) else {"error": v})
                                for k, v in self.identifications.items()},
            "recommended_method": self.recommended_method,
            "identification_reason": self.identification_reason,
            "tunings": {k: (v.to_dict() if isinstance(v, Tuning) else {"error": v})
                        for k, v in self.tunings.items()},
            "recommended_rule": self.recommended_rule,
            "recommendation": self.recommendation,
            "true_plant": None if self.true_plant is None else self.true_plant.spec,
            "true": {k: (v.to_dict() if isinstance(v, TrueEvaluation) else {"error": v})
                     for k, v in self.true.items()},
            "warnings": list(self.warnings),
            "ms_target": self.ms_target,
            "gain": self.gain,
            "model_misfit": self.model_misfit,
            "reproduces_data": self.reproduces_data,
        }

    def plot(self, kind: str = "nyquist") -> Figure:
        """One of the report's figures (a key of :data:`relaytune.reports.figures.FIGURES`:
        'data', 'limit_cycle', 'waveforms', 'nyquist', 'bode', 'step', 'closed_loop',
        'closed_loop_load'); returns a :class:`matplotlib.figure.Figure`, not registered
        with pyplot."""
        from relaytune.reports.figures import FIGURES

        kind = check_choice("kind", kind, FIGURES)
        return FIGURES[kind](self)


class _Collector:
    """Runs one stage, recording its warnings (never lets them escape as errors)."""

    def __init__(self) -> None:
        self.messages: list[str] = []

    def run(self, stage: str, fn: Callable[[], Any]) -> Any:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                return fn()
            finally:
                for w in caught:
                    self.add(stage, str(w.message))

    def add(self, stage: str, message: str) -> None:
        text = f"{stage}: {message}"
        if text not in self.messages:
            self.messages.append(text)


def _error(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def _as_recording(recording: Any) -> tuple[Recording, str]:
    if isinstance(recording, Recording):
        info = recording.info
        return recording, info.file or info.source or "in-memory recording"
    if isinstance(recording, (str, os.PathLike)):
        from relaytune.io import read_experiment

        return read_experiment(recording), os.fspath(recording)
    raise InvalidParameterError(
        f"`recording` must be a Recording or a path to a recorded experiment; got "
        f"{type(recording).__name__}."
    )


def _methods(methods: Sequence[str]) -> tuple[str, ...]:
    if isinstance(methods, str):
        methods = (methods,)
    out = tuple(check_choice("methods", m, method_names()) for m in methods)
    if not out:
        raise InvalidParameterError("`methods` must name at least one identification method; got none.")
    return tuple(dict.fromkeys(out))


def _rules(rules: Sequence[str] | None) -> tuple[str, ...]:
    if rules is None:
        return tuple(RULES)
    if isinstance(rules, str):
        rules = (rules,)
    out = tuple(check_choice("rules", r, RULES) for r in rules)
    if "auto" not in out:
        out = ("auto", *out)  # the recommendation is always part of the analysis
    return tuple(dict.fromkeys(out))


def _recommend_identification(idents: dict[str, Identification | str]) -> tuple[str, str]:
    for key in RECOMMENDATION_ORDER:
        res = idents.get(key)
        if isinstance(res, Identification):
            if key == "auto":
                return key, res.reason
            return key, (f"method '{key}' is the most accurate one that worked "
                         f"('auto' failed or was not run): {res.reason}")
    detail = "; ".join(f"{k}: {v}" for k, v in idents.items())
    raise IdentificationError(f"no identification method produced a model ({detail}).")


def _baseline(lc: LimitCycle, model: Plant, controller: str) -> Tuning:
    eps = float(lc.hysteresis) if math.isfinite(lc.hysteresis) else 0.0
    ku, pu = ultimate_from_relay(oscillation_amplitude=lc.amplitude, period=lc.period,
                                 relay_amplitude=lc.relay_amplitude,
                                 hysteresis=min(eps, 0.99 * lc.amplitude))
    ctrl = controller if controller in ("pi", "pid") else "pid"
    return tune_from_ultimate(ku, pu, "zn", ctrl, model=model)


def _contradicts_sidecar(plant: Plant, stated: str | None) -> bool:
    """The plant a sidecar names responds differently from `plant` (beyond rounding)."""
    if stated is None:
        return False
    from relaytune.plants import parse_plant_spec

    try:
        other = parse_plant_spec(stated)
        w0 = other.phase_crossover()
    except RelayTuneError:
        return True
    w = w0 * np.array([0.1, 0.5, 1.0, 2.0])
    a, b = plant.frequency_response(w), other.frequency_response(w)
    return bool(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)) > 1e-6)


def _evaluate_true(plant: Plant, tuning: Tuning) -> TrueEvaluation:
    pid = tuning.pid
    margins = robustness(plant, pid)
    metrics = evaluate_closed_loop(plant, pid)
    ms = margins.ms if margins.stable else math.inf
    return TrueEvaluation(ms=ms, iae_load=metrics.iae_load, margins=margins, metrics=metrics)


def _tune_all(model: Plant, rules: tuple[str, ...], controller: str, ms_target: float,
              col: _Collector, step: Callable[[str], None]) -> dict[str, Tuning | str]:
    out: dict[str, Tuning | str] = {}
    for rule in rules:
        step(f"tuning {rule}")
        try:
            out[rule] = col.run(f"tuning {rule}", partial(
                tune_pid, model, rule, controller=controller, ms_target=ms_target))
        except RelayTuneError as exc:
            out[rule] = _error(exc)
    return out


def analyze_experiment(
    recording: Recording | str | os.PathLike[str],
    *,
    model: str = "fopdt",
    true_plant: Plant | None = None,
    gain: float | None = None,
    relay_height: float | None = None,
    hysteresis: float | None = None,
    methods: Sequence[str] = ANALYSIS_METHODS,
    rules: Sequence[str] | None = None,
    controller: str = "pid",
    ms_target: float = 1.6,
    progress: Callable[[str], None] | None = None,
    operating_point: tuple[float, float] | None = None,
    switching: str | None = None,
    settle_tolerance: float = 0.02,
    min_cycles: int = 3,
    pid: Any = None,
    distinct_poles: bool = False,
) -> Analysis:
    """Analyse a relay experiment: limit cycle, every identification, every tuning rule.

    Parameters
    ----------
    recording : Recording or path
        The experiment (``t``, ``y`` and preferably ``u``), or a file for
        :func:`relaytune.io.read_experiment`.
    model : str
        Model structure: 'fopdt', 'sopdt', 'ipdt', 'ifopdt' or 'ufopdt'.
    true_plant : Plant, optional
        The true plant when it is known (simulation): every tuning is then also
        checked on it (Ms, load IAE) and the figures show it.
    gain : float, optional
        Known static gain K (from a steady-state test); otherwise each method measures
        it (biased relay, fit) or assumes 1 and says so.
    relay_height, hysteresis : float, optional
        Relay height ``h`` (input units) and hysteresis ``eps`` (output units); default
        measured from ``u`` and the switching levels. A record without ``u`` needs
        `relay_height`.
    methods : sequence of str
        Identification methods, among :data:`relaytune.identification.METHODS` and
        'ml'; default all of :data:`ANALYSIS_METHODS`. A method that fails (or 'ml'
        when not installed) is recorded with its reason.
    rules : sequence of str, optional
        Tuning rules among :data:`relaytune.tuning.RULES`; default all. 'auto' (the
        recommendation) is always included.
    controller : {'pid', 'pi'}
        Controller structure.
    ms_target : float
        Robustness target (maximum sensitivity, > 1) of the recommendation.
    progress : callable, optional
        Called with the name of each stage as it starts (e.g. to drive a progress bar).
    operating_point, switching, settle_tolerance, min_cycles : optional
        As for :func:`relaytune.identification.measure_experiment`.
    pid, distinct_poles : optional
        As for :func:`relaytune.identification.identify`.

    Returns
    -------
    Analysis

    Raises
    ------
    InvalidParameterError
        For a bad option.
    LimitCycleNotFoundError
        If the data hold no settled relay oscillation.
    IdentificationError
        If no identification method produced a model.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import Relay, simulate_relay_experiment
    >>> plant = FOPDT(gain=1.0, time_constant=2.0, dead_time=1.0)
    >>> exp = simulate_relay_experiment(plant, Relay(), dt=0.005, duration=60.0)
    >>> a = analyze_experiment(exp.to_recording(), gain=1.0, methods=("exact",),
    ...                        rules=("simc",), true_plant=plant)
    >>> a.recommended_method, round(a.model.time_constant, 3), round(a.model.dead_time, 3)
    ('exact', 2.0, 1.0)
    >>> sorted(a.tunings)
    ['auto', 'simc', 'zn-relay']
    """
    rec, source = _as_recording(recording)
    structure = check_choice("model", model, STRUCTURES)
    controller = check_choice("controller", controller, CONTROLLERS)
    if controller == "p":
        raise InvalidParameterError("`controller` must be 'pi' or 'pid' for an analysis; got 'p'.")
    ms_target = check_positive("ms_target", ms_target)
    if ms_target <= 1.0:
        raise InvalidParameterError(f"`ms_target` must be > 1 (every loop has Ms >= 1); got {ms_target}.")
    if gain is not None:
        gain = as_float("gain", gain)
        if gain == 0.0:
            raise InvalidParameterError("`gain` must be non-zero (negative for a reverse-acting process); got 0.")
    if true_plant is not None and not isinstance(true_plant, Plant):
        raise InvalidParameterError(
            f"`true_plant` must be a relaytune Plant (e.g. parse_plant_spec('fopdt:K=1,T1=5,D=1')); "
            f"got {type(true_plant).__name__}."
        )
    relay: dict[str, Any] = {
        "relay_height": None if relay_height is None else check_positive("relay_height", relay_height),
        "hysteresis": None if hysteresis is None else check_nonnegative("hysteresis", hysteresis),
        "operating_point": operating_point, "switching": switching,
        "settle_tolerance": settle_tolerance, "min_cycles": min_cycles,
    }
    methods_ = _methods(methods)
    rules_ = _rules(rules)

    def step(name: str) -> None:
        if progress is not None:
            progress(name)

    col = _Collector()
    step("limit cycle")
    measured = col.run("limit cycle", lambda: measure_experiment(rec, **relay))
    lc = measured.cycle
    for w in measured.notes:
        col.add("limit cycle", w)
    if true_plant is not None and _contradicts_sidecar(true_plant, rec.info.plant):
        col.add("true plant", f"the true plant given ({true_plant.spec}) differs from the plant the "
                f"recording's sidecar names ({rec.info.plant}); checking against the given one.")

    idents: dict[str, Identification | str] = {}
    for method in methods_:
        step(f"identify {method}")
        stage = f"identification {method}"
        try:
            res = col.run(stage, partial(identify, measured, model=structure, method=method, gain=gain,
                                         pid=pid, distinct_poles=distinct_poles))
        except RelayTuneError as exc:
            idents[method] = _error(exc)
            col.add(stage, f"failed: {_error(exc)}")
            continue
        idents[method] = res
        for w in res.warnings:
            if w not in measured.notes:
                col.add(stage, w)
    rec_method, ident_reason = _recommend_identification(idents)
    chosen = idents[rec_method]
    assert isinstance(chosen, Identification)

    tunings = _tune_all(chosen.model, rules_, controller, ms_target, col, step)
    step(f"tuning {BASELINE}")
    try:
        tunings[BASELINE] = col.run(f"tuning {BASELINE}", lambda: _baseline(lc, chosen.model, controller))
    except RelayTuneError as exc:
        tunings[BASELINE] = _error(exc)
    rec_rule = "auto" if isinstance(tunings.get("auto"), Tuning) else next(
        (k for k, v in tunings.items() if isinstance(v, Tuning)), "auto")
    best = tunings.get(rec_rule)
    misfit = waveform_misfit(measured, chosen)
    if isinstance(best, Tuning):
        recommendation = (f"{best.controller.upper()} by rule '{best.rule}' on the {structure.upper()} "
                          f"model from method '{rec_method}': {best.reason}")
        if rec_rule != "auto":
            recommendation = f"'auto' failed ({tunings.get('auto')}); showing {recommendation}"
    else:
        recommendation = f"no tuning rule produced a controller ({best})"
    if math.isfinite(misfit) and misfit > MAX_MISFIT:
        # a controller is recommended only from a model that reproduces the data
        recommendation = (f"none: the {structure.upper()} model from method '{rec_method}' does not reproduce "
                          f"the recorded cycles (misfit {100 * misfit:.3g} %), so every tuning below is a "
                          "guess; record a longer, cleaner test (a relay hysteresis above the noise, a few "
                          "hundred samples per period), check the operating point, or try another "
                          "structure (--model).")
        col.add("recommendation", recommendation)

    true: dict[str, TrueEvaluation | str] = {}
    if true_plant is not None:
        for rule, tu in tunings.items():
            if not isinstance(tu, Tuning):
                continue
            step(f"true plant {rule}")
            try:
                true[rule] = col.run(f"true plant {rule}", partial(_evaluate_true, true_plant, tu))
            except RelayTuneError as exc:
                true[rule] = _error(exc)
    step("done")
    return Analysis(
        recording=rec, source=source, structure=structure, controller=controller,
        limit_cycle=lc, identifications=idents, recommended_method=rec_method,
        identification_reason=ident_reason, tunings=tunings, recommended_rule=rec_rule,
        recommendation=recommendation, true_plant=true_plant, true=true,
        warnings=tuple(col.messages), ms_target=ms_target, gain=gain, model_misfit=misfit,
    )


def operating_output(analysis_or_recording: Any) -> float:
    """Output at rest ``y0`` of a recording (metadata operating point, else the cycle's mean).

    Used to show measured waveforms as deviations, like the models' predictions.
    """
    rec = getattr(analysis_or_recording, "recording", analysis_or_recording)
    lc = getattr(analysis_or_recording, "limit_cycle", None)
    op = rec.info.operating_point
    if op is not None:
        return op[1]
    if lc is not None and math.isfinite(lc.y_mean):
        return float(lc.y_mean)
    return float(np.mean(rec.y))
