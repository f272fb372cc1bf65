"""The reference's Examples 1–4 (Chapter 6), its printed numbers beside ours: :func:`reproduce_examples`.

Each example gives a "real-time system" ``G(s)``, a limit cycle ``(A, T)`` with
relay height ``h``, the relay-test model ``G1`` (eqs. 6.2, 6.4, 6.7, 6.9) and the
ML model ``G2`` (eqs. 6.3, 6.5, 6.8, 6.10). From the same ``(A, T, h)`` and
``K = 1`` we compute:

* the reference's own formulas with its ``pi = 3.1415``: eqs. 3.5–3.6 (FOPDT) and
  eqs. 3.12–3.13 as printed (SOPDT), :func:`relaytune.identification.df_fopdt`
  and :func:`relaytune.identification.df_thesis_sopdt`;
* the consistent describing-function inversion (``df``) and the exact
  limit-cycle relations (``exact``) of :mod:`relaytune.identification`;
* the exact limit cycle of the stated ``G(s)`` under the stated relay
  (:func:`relaytune.identification.predict_limit_cycle`), to check that the
  example's ``(A, T)`` come from that plant;
* the ML path (``relaytune.ml.identify_ml``) on a simulated relay experiment of
  the stated plant, when it is installed.

Documented discrepancies (``docs/reference-discrepancies.md`` §§3-4; the stated plants'
cycles also in ``docs/ml.md``): the
printed FOPDT dead times (1.017, 1.4134) do not follow from eq. 3.6, which gives
0.5453 and 0.7420 while the printed T1 does follow from eq. 3.5; eqs. 3.12–3.13
reproduce the SOPDT models to the printed digits but are not a valid inversion of
the describing-function balance; and the stated plants oscillate with a much
shorter period and larger amplitude than the ``(A, T)`` given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from relaytune.exceptions import RelayTuneError
from relaytune.identification import (
    THESIS_PI,
    df_fopdt,
    df_sopdt,
    df_thesis_sopdt,
    exact_fopdt,
    exact_sopdt,
    predict_limit_cycle,
)
from relaytune.plants import LagCascade
from relaytune.relay import Relay, simulate_relay_experiment

__all__ = ["EXAMPLES", "ExampleResult", "ThesisExample", "format_examples", "reproduce_examples"]


@dataclass(frozen=True)
class ThesisExample:
    """One of the reference's Examples 1–4 as printed.

    Attributes
    ----------
    number : int
    structure : {'fopdt', 'sopdt'}
    time_constants : tuple of float
        Lags of the stated ``G(s)`` (unit gain, no dead time).
    amplitude, period, relay_height : float
        ``A``, ``T`` and ``h`` as printed.
    g1_equation, g2_equation : str
        Equation numbers of the relay-test model and the ML model.
    g1, g2 : dict
        Printed ``T1`` and ``D`` of those models.
    digits : dict
        Decimals printed for each parameter of ``g1``.
    """

    number: int
    structure: str
    time_constants: tuple[float, ...]
    amplitude: float
    period: float
    relay_height: float
    g1_equation: str
    g2_equation: str
    g1: dict[str, float]
    g2: dict[str, float]
    digits: dict[str, int]

    @property
    def plant(self) -> LagCascade:
        """The stated ``G(s)``."""
        return LagCascade(gain=1.0, time_constants=self.time_constants, dead_time=0.0)


_EX12 = (0.1,) * 3 + (0.001,) * 5   # eq. 6.1
_EX34 = (0.1,) * 5 + (0.001,) * 3   # eq. 6.6
#: the four examples as printed in the reference's Chapter 6
EXAMPLES: tuple[ThesisExample, ...] = (
    ThesisExample(1, "fopdt", _EX12, 0.162, 2.1564, 7.0, "6.2", "6.3",
                  {"T1": 18.879, "D": 1.017}, {"T1": 18.2042, "D": 1.2101}, {"T1": 3, "D": 3}),
    ThesisExample(2, "sopdt", _EX12, 0.162, 2.1564, 7.0, "6.4", "6.5",
                  {"T1": 0.9025, "D": 0.8925}, {"T1": 1.0069, "D": 0.8221}, {"T1": 4, "D": 4}),
    ThesisExample(3, "fopdt", _EX34, 0.5135, 2.9002, 11.0, "6.7", "6.8",
                  {"T1": 12.5818, "D": 1.4134}, {"T1": 13.5152, "D": 2.1965}, {"T1": 4, "D": 4}),
    ThesisExample(4, "sopdt", _EX34, 0.5135, 2.9002, 11.0, "6.9", "6.10",
                  {"T1": 1.3705, "D": 1.0944}, {"T1": 1.3344, "D": 1.1739}, {"T1": 4, "D": 4}),
)


@dataclass(frozen=True)
class ExampleResult:
    """Our numbers for one example.

    Attributes
    ----------
    example : ThesisExample
    reference_formula : dict
        ``T1, D`` from the reference's own formulas with ``pi = 3.1415`` (eqs. 3.5–3.6
        or 3.12–3.13 as printed).
    reference_formula_name : str
    matches : dict
        parameter -> True if `reference_formula` agrees with the printed ``G1`` within
        one unit of its last printed digit.
    df, exact : dict
        ``T1, D`` from the consistent DF inversion and from the exact relations.
    stated_plant_cycle : dict
        ``amplitude`` and ``period`` of the exact limit cycle of the stated ``G(s)``
        under the relay ``h``.
    ml : dict or str
        ``T1, D`` from ``identify_ml`` on a simulated experiment of the stated plant,
        or why not available.
    notes : tuple of str
        The discrepancies found for this example.
    """

    example: ThesisExample
    reference_formula: dict[str, float]
    reference_formula_name: str
    matches: dict[str, bool]
    df: dict[str, float]
    exact: dict[str, float]
    stated_plant_cycle: dict[str, float]
    ml: dict[str, float] | str
    notes: tuple[str, ...] = field(default_factory=tuple)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (the ``relaytune examples --json`` object per example)."""
        ex = self.example
        return {
            "example": ex.number, "structure": ex.structure, "plant": ex.plant.spec,
            "amplitude": ex.amplitude, "period": ex.period, "relay_height": ex.relay_height,
            "thesis": {"G1": {"equation": ex.g1_equation, **ex.g1},
                       "G2_ml": {"equation": ex.g2_equation, **ex.g2}},
            "ours": {"reference_formula": {"name": self.reference_formula_name, **self.reference_formula},
                     "df": dict(self.df), "exact": dict(self.exact),
                     "ml": self.ml if isinstance(self.ml, dict) else {"error": self.ml}},
            "matches": dict(self.matches),
            "stated_plant_cycle": dict(self.stated_plant_cycle),
            "notes": list(self.notes),
        }


def _pair(t1: float, d: float) -> dict[str, float]:
    return {"T1": float(t1), "D": float(d)}


def _ml(ex: ThesisExample, cycle_period: float) -> dict[str, float] | str:
    try:
        from relaytune.ml import identify_ml
    except ImportError as exc:
        return (f"not available: relaytune.ml.identify_ml cannot be imported ({type(exc).__name__}); "
                "install the [ml] extra and a trained model")
    try:
        exp = simulate_relay_experiment(ex.plant, Relay(amplitude=ex.relay_height),
                                        dt=cycle_period / 400.0, duration=25.0 * cycle_period)
        res = identify_ml(exp.to_recording(), model=ex.structure, gain=1.0)
    except RelayTuneError as exc:
        return f"failed: {type(exc).__name__}: {exc}"
    return _pair(res.parameters.get("T1", math.nan), res.parameters.get("D", math.nan))


def _one(ex: ThesisExample, *, with_ml: bool) -> ExampleResult:
    h, a, p = ex.relay_height, ex.amplitude, ex.period
    if ex.structure == "fopdt":
        ref = _pair(*df_fopdt(h, a, p, 1.0, pi=THESIS_PI))
        name = "eqs. 3.5-3.6, pi = 3.1415"
        df = _pair(*df_fopdt(h, a, p, 1.0))
        exact = _pair(*exact_fopdt(h, a, p, 1.0))
    else:
        ref = _pair(*df_thesis_sopdt(h, a, p, 1.0, pi=THESIS_PI))
        name = "eqs. 3.12-3.13 as printed, pi = 3.1415"
        df = _pair(*df_sopdt(h, a, p, 1.0))
        exact = _pair(*exact_sopdt(h, a, p, 1.0))
    matches = {k: abs(ref[k] - ex.g1[k]) <= 10.0 ** -ex.digits[k] for k in ex.g1}
    lc = predict_limit_cycle(ex.plant, Relay(amplitude=h))
    cycle = {"amplitude": lc.amplitude, "period": lc.period}
    notes = []
    for k, ok in matches.items():
        if not ok:
            notes.append(f"printed {k} = {ex.g1[k]:g} (eq. {ex.g1_equation}) does not follow from "
                         f"{name}, which gives {ref[k]:.4f}")
    if ex.structure == "sopdt" and all(matches.values()):
        notes.append("eqs. 3.12-3.13 reproduce the printed model, but they are not a valid inversion "
                     f"of the DF balance: the consistent DF inversion gives T1 = {df['T1']:.4f}, "
                     f"D = {df['D']:.4f}")
    if abs(lc.period / p - 1.0) > 0.05 or abs(lc.amplitude / a - 1.0) > 0.05:
        notes.append(f"the stated G(s) under a relay of {h:g} oscillates with A = {lc.amplitude:.4g}, "
                     f"T = {lc.period:.4g} s, not the printed A = {a:g}, T = {p:g} s")
    ml = _ml(ex, lc.period) if with_ml else "not run"
    if isinstance(ml, dict):
        notes.append("the ML row identifies the stated G(s) from its own simulated limit cycle; "
                     f"it is not comparable with eq. {ex.g2_equation}, which came from the printed (A, T)")
    return ExampleResult(example=ex, reference_formula=ref, reference_formula_name=name,
                         matches=matches, df=df, exact=exact, stated_plant_cycle=cycle, ml=ml,
                         notes=tuple(notes))


def reproduce_examples(*, with_ml: bool = True) -> tuple[ExampleResult, ...]:
    """Recompute the reference's Examples 1–4 from their printed ``(A, T, h)``.

    Parameters
    ----------
    with_ml : bool
        Also run ``relaytune.ml.identify_ml`` (on a simulated experiment of the
        stated plant) when it is installed.

    Returns
    -------
    tuple of ExampleResult

    Examples
    --------
    >>> res = reproduce_examples(with_ml=False)
    >>> r = res[0]
    >>> r.matches, round(r.reference_formula["D"], 4)
    ({'T1': True, 'D': False}, 0.5453)
    >>> res[1].matches
    {'T1': True, 'D': True}
    """
    return tuple(_one(ex, with_ml=with_ml) for ex in EXAMPLES)


def _v(x: Any, digits: int = 4) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return f"{'-':>9}"
    return f"{v:>9.{digits}f}" if math.isfinite(v) else f"{'-':>9}"


def format_examples(results: tuple[ExampleResult, ...]) -> str:
    """Plain-text table: the reference's numbers beside ours, with the discrepancies.

    Examples
    --------
    >>> text = format_examples(reproduce_examples(with_ml=False))
    >>> "Example 1" in text and "18.879" in text
    True
    """
    lines: list[str] = []
    for r in results:
        ex = r.example
        lines += [(f"Example {ex.number}: {ex.structure.upper()} of {ex.plant.spec}, "
                  f"A = {ex.amplitude:g}, T = {ex.period:g} s, h = {ex.relay_height:g}, K = 1"),
                  f"  {'source':<46} {'T1':>9} {'D':>9}  match"]
        rows = [(f"thesis G1, eq. {ex.g1_equation} (relay test)", ex.g1, ""),
                (f"ours: {r.reference_formula_name}", r.reference_formula,
                 " ".join(f"{k}:{'yes' if ok else 'NO'}" for k, ok in r.matches.items())),
                ("ours: describing function, consistent (df)", r.df, ""),
                ("ours: exact limit-cycle relations (exact)", r.exact, ""),
                (f"thesis G2, eq. {ex.g2_equation} (ML)", ex.g2, "")]
        for i, (label, vals, note) in enumerate(rows):
            # the reference's G1 with the digits it prints; everything else to 4 decimals
            dt1, dd = (ex.digits["T1"], ex.digits["D"]) if i == 0 else (4, 4)
            lines.append(f"  {label:<46} {_v(vals.get('T1'), dt1)} {_v(vals.get('D'), dd)}  {note}")
        if isinstance(r.ml, dict):
            lines.append(f"  {'ours: ML (identify_ml, simulated G(s))':<46} {_v(r.ml['T1'])} {_v(r.ml['D'])}")
        else:
            lines.append(f"  {'ours: ML':<46} {r.ml}")
        lines += [f"  note: {n}" for n in r.notes]
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"
