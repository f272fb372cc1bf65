"""Model-based tuning rules: SIMC, improved SIMC, AMIGO, IMC, lambda and Cohen–Coon.

The models are ``K e^{-L s}/(T s + 1)`` (FOPDT), ``K e^{-L s}/((T1 s+1)(T2 s+1))`` (SOPDT,
``T1 >= T2``), ``k e^{-L s}/s`` (IPDT) and ``k e^{-L s}/(s (T2 s+1))`` (IFOPDT). A rule
stated for a simpler structure is applied to a richer one after Skogestad's half rule
(half of the neglected lag goes to the dead time, half to the kept lag), and the returned
notes say so.

Sources (formulas in ``docs/identification.md`` §1.9):

* SIMC: S. Skogestad, J. Process Control 13 (2003) 291-309, eqs. (20)-(27), ``tau_c = L``.
* improved SIMC: C. Grimholt & S. Skogestad, "Optimal PI and PID control of first-order
  plus delay processes and evaluation of the original and improved SIMC rules",
  J. Process Control 70 (2018) 36-46: ``T -> T + L/3`` and, for a PID, ``td = L/3``
  (series form).
* AMIGO: K. J. Åström & T. Hägglund, J. Process Control 14 (2004) 635-650 (PID) and
  *Advanced PID Control* (2006) §7.6 (PI); integrating limits are the same formulas
  with ``T -> inf``, ``K/T = k``.
* IMC-PID: D. E. Rivera, M. Morari & S. Skogestad, Ind. Eng. Chem. Process Des. Dev. 25
  (1986) 252-265 (1/1 Padé of the delay).
* lambda (Dahlin): E. B. Dahlin, Instrum. Control Syst. 41 (1968) 77; integrating form
  ``kc = (2 lam + L)/(k (lam + L)^2)``, ``ti = 2 lam + L``.
* Cohen–Coon: G. H. Cohen & G. A. Coon, Trans. ASME 75 (1953) 827-834.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from relaytune._validation import check_positive
from relaytune.exceptions import NotApplicableError
from relaytune.plants import FOPDT, IFOPDT, IPDT, SOPDT, Plant
from relaytune.tuning._gains import INF, RuleGains, pi_only, undefined_controller

__all__ = ["MODEL_RULES", "ProcessModel", "model_rule_gains", "reduce_model"]


@dataclass(frozen=True, slots=True)
class ProcessModel:
    """A model reduced to the numbers the rules use.

    ``K`` is the static gain (stable) or the integrator gain ``k`` (integrating);
    ``T1 >= T2`` are the lags in seconds (``T1 = inf`` for an integrator, ``T2 = 0``
    for a single lag) and ``L`` the dead time in seconds.
    """

    K: float
    T1: float
    T2: float
    L: float
    integrating: bool
    structure: str


def reduce_model(model: Plant) -> ProcessModel:
    """Read ``K, T1, T2, L`` off an FOPDT, SOPDT, IPDT or IFOPDT model.

    Raises
    ------
    NotApplicableError
        For any other plant type (identify an FOPDT/SOPDT model first, or tune with
        ``rule='optimal'``, which works on any plant).

    Examples
    --------
    >>> from relaytune.plants import SOPDT
    >>> reduce_model(SOPDT(gain=2.0, time_constant=1.0, time_constant2=3.0, dead_time=0.5))
    ProcessModel(K=2.0, T1=3.0, T2=1.0, L=0.5, integrating=False, structure='sopdt')
    """
    if isinstance(model, FOPDT):
        return ProcessModel(model.gain, model.time_constant, 0.0, model.dead_time, False, "fopdt")
    if isinstance(model, SOPDT):
        t1, t2 = sorted(model.lags, reverse=True)
        return ProcessModel(model.gain, t1, t2, model.dead_time, False, "sopdt")
    if isinstance(model, IPDT):
        return ProcessModel(model.gain, INF, 0.0, model.dead_time, True, "ipdt")
    if isinstance(model, IFOPDT):
        return ProcessModel(model.gain, INF, model.time_constant, model.dead_time, True, "ifopdt")
    raise NotApplicableError(
        f"model-based rules need an FOPDT, SOPDT, IPDT or IFOPDT `model`; got {model!r}. "
        "Identify such a model first, or use rule='optimal' (works on any plant)."
    )


def _half_rule(m: ProcessModel) -> tuple[float, float, list[str]]:
    """FOPDT (or IPDT) approximation ``(T, L)`` of a two-lag model (Skogestad 2003, §3.1)."""
    if m.T2 == 0.0:
        return m.T1, m.L, []
    note = (f"second lag T2={m.T2:.4g} s folded in by Skogestad's half rule "
            f"(T = T1 + T2/2, L = L + T2/2)")
    return m.T1 + m.T2 / 2.0, m.L + m.T2 / 2.0, [note]


def _need_dead_time(rule: str, L: float, tau_c: float | None = None) -> None:
    """Refuse a delay-free model unless the rule's time parameter stands in for ``L``."""
    if L <= 0.0 and tau_c is None:
        raise NotApplicableError(
            f"rule {rule!r} needs a model with dead time `L` > 0 seconds; got {L}"
            + (" (or a `closed_loop_time`)" if rule in ("simc", "simc-improved") else "")
            + "."
        )


def _tau_c(value: float | None, default: float) -> float:
    return default if value is None else check_positive("closed_loop_time", value, unit="seconds")


def simc(m: ProcessModel, controller: str, tau_c: float | None = None) -> RuleGains:
    """SIMC (Skogestad 2003): PI for one lag, series PID with ``td = T2`` for two."""
    _need_dead_time("simc", m.L, tau_c)
    src = "SIMC, Skogestad (2003) J. Process Control 13:291"
    notes: list[str] = []
    if controller == "pid" and m.T2 > 0.0:
        tc = _tau_c(tau_c, m.L)
        t1, L = m.T1, m.L
        ti = 4.0 * (tc + L) if t1 == INF else min(t1, 4.0 * (tc + L))
        kc = 1.0 / (m.K * (tc + L)) if t1 == INF else t1 / (m.K * (tc + L))
        return RuleGains(kc=kc, ti=ti, td=m.T2, form="series", source=src,
                         parameters={"tau_c": tc})
    if controller == "pid":
        notes.append("SIMC adds derivative action only for a second lag (td = T2); for a "
                     "single-lag model the SIMC controller is a PI")
    t, L, hn = _half_rule(m)
    notes += hn
    tc = _tau_c(tau_c, L)
    if t == INF:
        kc, ti = 1.0 / (m.K * (tc + L)), 4.0 * (tc + L)
    else:
        kc, ti = t / (m.K * (tc + L)), min(t, 4.0 * (tc + L))
    return pi_only(kc, ti, src, notes=tuple(notes), parameters={"tau_c": tc})


def simc_improved(m: ProcessModel, controller: str, tau_c: float | None = None) -> RuleGains:
    """Improved SIMC (Grimholt & Skogestad 2018): ``T -> T + L/3``; PID adds ``td = L/3``."""
    _need_dead_time("simc-improved", m.L, tau_c)
    src = "improved SIMC, Grimholt & Skogestad (2018) J. Process Control 70:36"
    t, L, notes = _half_rule(m)
    tc = _tau_c(tau_c, L)
    if t == INF:
        notes.append("for an integrating model the improved rule equals SIMC")
        kc, ti, td = 1.0 / (m.K * (tc + L)), 4.0 * (tc + L), 0.0
    else:
        t3 = t + L / 3.0
        kc, ti, td = t3 / (m.K * (tc + L)), min(t3, 4.0 * (tc + L)), 0.0
    if controller == "pid":
        td = L / 3.0
    return RuleGains(kc=kc, ti=ti, td=td, form="series", source=src, notes=tuple(notes),
                     parameters={"tau_c": tc})


def amigo(m: ProcessModel, controller: str, tau_c: float | None = None) -> RuleGains:
    """AMIGO (Åström & Hägglund 2004/2006), ideal form; integrating models as ``T -> inf``."""
    del tau_c
    _need_dead_time("amigo", m.L)
    src = "AMIGO, Åström & Hägglund (2004) J. Process Control 14:635; (2006) §7.6"
    t, L, notes = _half_rule(m)
    K = m.K
    if controller == "pi":
        if t == INF:
            kc, ti = 0.35 / (K * L), 13.35 * L
        else:
            kc = 0.15 / K + (0.35 - L * t / (L + t) ** 2) * t / (K * L)
            ti = 0.35 * L + 13.0 * L * t**2 / (t**2 + 12.0 * L * t + 7.0 * L**2)
        return pi_only(kc, ti, src, notes=tuple(notes))
    if t == INF:
        kc, ti, td = 0.45 / (K * L), 8.0 * L, 0.5 * L
    else:
        kc = (0.2 + 0.45 * t / L) / K
        ti = L * (0.4 * L + 0.8 * t) / (L + 0.1 * t)
        td = 0.5 * L * t / (0.3 * L + t)
    return RuleGains(kc=kc, ti=ti, td=td, form="ideal", source=src, notes=tuple(notes))


def imc(m: ProcessModel, controller: str, tau_c: float | None = None) -> RuleGains:
    """IMC-PID (Rivera, Morari & Skogestad 1986), ideal form.

    The default ``lambda`` is at least ``0.2 T``, so a delay-free model is tuned too.
    """
    if m.integrating:
        raise NotApplicableError(
            "rule 'imc' is stated for self-regulating models; for an integrating `model` use "
            "'simc', 'amigo' or 'lambda'."
        )
    src = "IMC-PID, Rivera, Morari & Skogestad (1986) IEC Process Des. Dev. 25:252"
    K = m.K
    if controller == "pid" and m.T2 > 0.0:
        lam = _tau_c(tau_c, max(m.L, 0.2 * m.T1))
        s = m.T1 + m.T2
        return RuleGains(kc=s / (K * (lam + m.L)), ti=s, td=m.T1 * m.T2 / s, form="ideal",
                         source=src, parameters={"lambda": lam})
    t, L, notes = _half_rule(m)
    if controller == "pi":
        lam = _tau_c(tau_c, max(1.7 * L, 0.2 * t))
        return pi_only((2 * t + L) / (2 * K * lam), t + L / 2.0, src + ", improved PI",
                       notes=tuple(notes), parameters={"lambda": lam})
    lam = _tau_c(tau_c, max(0.8 * L, 0.2 * t))
    return RuleGains(kc=(2 * t + L) / (K * (2 * lam + L)), ti=t + L / 2.0,
                     td=t * L / (2 * t + L), form="ideal", source=src, notes=tuple(notes),
                     parameters={"lambda": lam})


def lambda_tuning(m: ProcessModel, controller: str, tau_c: float | None = None) -> RuleGains:
    """Lambda (Dahlin) tuning: pole cancellation, closed-loop time constant ``lam``."""
    src = "lambda tuning, Dahlin (1968)"
    if m.integrating:
        # the PID keeps the lag (td = T2), so only the PI has the half rule's delay
        L = m.L + m.T2 / 2.0 if controller == "pi" else m.L
        _need_dead_time("lambda", L, tau_c)
        lam = _tau_c(tau_c, 3.0 * L)
        kc, ti = (2 * lam + L) / (m.K * (lam + L) ** 2), 2 * lam + L
        td = m.T2 if controller == "pid" else 0.0
        folded = ("second lag folded in by the half rule",) if (m.T2 and controller == "pi") else ()
        return RuleGains(kc=kc, ti=ti, td=td, form="series", source=src, notes=folded,
                         parameters={"lambda": lam})
    notes: list[str] = []
    if controller == "pid" and m.T2 > 0.0:
        lam = _tau_c(tau_c, max(m.T1, m.L))
        return RuleGains(kc=m.T1 / (m.K * (lam + m.L)), ti=m.T1, td=m.T2, form="series",
                         source=src, parameters={"lambda": lam})
    if controller == "pid":
        notes.append("lambda tuning of a single-lag model is a PI (derivative only for T2)")
    t, L, hn = _half_rule(m)
    lam = _tau_c(tau_c, max(t, L))
    return pi_only(t / (m.K * (lam + L)), t, src, notes=tuple(notes + hn),
                   parameters={"lambda": lam})


def cohen_coon(m: ProcessModel, controller: str, tau_c: float | None = None) -> RuleGains:
    """Cohen–Coon (1953) for FOPDT, ideal form (P, PI, PID)."""
    del tau_c
    _need_dead_time("cohen-coon", m.L)
    if m.integrating:
        raise NotApplicableError(
            "rule 'cohen-coon' is stated for self-regulating models; for an integrating `model` "
            "use 'simc', 'amigo' or 'lambda'."
        )
    src = "Cohen & Coon (1953) Trans. ASME 75:827"
    t, L, notes = _half_rule(m)
    r = L / t
    base = t / (m.K * L)
    if controller == "p":
        return RuleGains(kc=base * (1 + r / 3), ti=INF, td=0.0, form="ideal", source=src,
                         notes=tuple(notes))
    if controller == "pi":
        return pi_only(base * (0.9 + r / 12), L * (30 + 3 * r) / (9 + 20 * r), src,
                       notes=tuple(notes))
    return RuleGains(kc=base * (4 / 3 + r / 4), ti=L * (32 + 6 * r) / (13 + 8 * r),
                     td=4 * L / (11 + 2 * r), form="ideal", source=src, notes=tuple(notes))


#: rule name -> (function, controllers it defines)
MODEL_RULES: dict[str, tuple[Callable[..., RuleGains], tuple[str, ...]]] = {
    "simc": (simc, ("pi", "pid")),
    "simc-improved": (simc_improved, ("pi", "pid")),
    "amigo": (amigo, ("pi", "pid")),
    "imc": (imc, ("pi", "pid")),
    "lambda": (lambda_tuning, ("pi", "pid")),
    "cohen-coon": (cohen_coon, ("p", "pi", "pid")),
}


def model_rule_gains(rule: str, model: Plant, controller: str = "pid",
                     closed_loop_time: float | None = None) -> RuleGains:
    """Gains of a model-based rule (private record; see :func:`relaytune.tuning.tune_pid`)."""
    fn, controllers = MODEL_RULES[rule]
    if controller not in controllers:
        raise undefined_controller(rule, controller, controllers)
    m = reduce_model(model)
    if m.K == 0:
        raise NotApplicableError("`model` gain must be non-zero.")
    return fn(m, controller, closed_loop_time)
