"""The model a controller is designed on, and what is predicted and warned about afterwards.

Three design decisions live here, each stated in the tuning's notes or warnings:

* **Reverse action.** A process whose output falls when its input rises (cooling, a level
  drained by the manipulated outflow) needs a controller of the opposite sign. The design
  is made on the *mirror* ``-G`` (with the actuator's headroom mirrored too) and the gains
  negated, so a reverse-acting plant gets exactly the mirror of the direct-acting
  controller, whatever the rule.
* **Delay-free models.** A model whose phase never reaches -180 deg (no dead time, at most
  two lags, or an integrator and one lag) lets a PI/PID be arbitrarily fast on paper: the
  optimum runs off to infinite gain. Every real loop has some delay the model does not
  show (sampling, computation, actuator, sensor filter), so the design assumes one: a dead
  time of :data:`ASSUMED_DELAY_SHARE` of the model's lags (a lag-dominant design,
  normalised dead time 0.09), less what a given sample time already contributes (``h/2``).
  The margins and responses reported are those on the model as given.
* **Sampling for the rules.** The tuning rules are stated for continuous loops; with a
  sample time they are applied to the model with ``h/2`` added to its dead time (the
  classic allowance for the zero-order hold), while 'auto'/'optimal' design the sampled
  loop exactly (:mod:`relaytune.tuning.sampled`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import replace

from relaytune.exceptions import NoCrossoverError, NotApplicableError
from relaytune.plants import Plant, TransferFunctionPlant
from relaytune.tuning.conditions import LoopConditions

__all__ = ["ASSUMED_DELAY_SHARE", "assumed_dead_time", "mirrored", "mirrored_conditions",
           "with_dead_time"]

#: assumed dead time of a delay-free model, as a share of the sum of its lags
ASSUMED_DELAY_SHARE = 0.1


def _fields(plant: Plant) -> set[str]:
    return {f.name for f in dataclasses.fields(plant)} if dataclasses.is_dataclass(plant) else set()


def _as_rational(plant: Plant, *, negate: bool = False, dead_time: float | None = None) -> Plant:
    num, den = plant._polynomials()
    return TransferFunctionPlant(num=tuple(-num if negate else num), den=tuple(den),
                                 dead_time=plant.dead_time if dead_time is None else dead_time)


def mirrored(plant: Plant) -> Plant:
    """The plant with its gain negated, ``-G`` (same structure where it has a gain).

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> mirrored(FOPDT(gain=-2.0, time_constant=5.0, dead_time=1.0)).spec
    'fopdt:K=2,T1=5,D=1'
    """
    gain = getattr(plant, "gain", None) if "gain" in _fields(plant) else None
    if gain is not None:
        return replace(plant, gain=-gain)
    if isinstance(plant, TransferFunctionPlant):
        return replace(plant, num=tuple(-v for v in plant.num))
    return _as_rational(plant, negate=True)


def with_dead_time(plant: Plant, dead_time: float) -> Plant:
    """The plant with dead time `dead_time` seconds (same structure where it has one).

    Examples
    --------
    >>> from relaytune.plants import SOPDT
    >>> with_dead_time(SOPDT(gain=1.0, time_constant=2.0), 0.5).spec
    'sopdt:K=1,T1=2,D=0.5'
    """
    if "dead_time" in _fields(plant):
        return replace(plant, dead_time=dead_time)
    return _as_rational(plant, dead_time=dead_time)


def mirrored_conditions(cond: LoopConditions) -> LoopConditions:
    """Conditions for the mirrored design: headroom and load step mirrored about ``u_op``.

    The mirrored controller's output moves the other way, so the limits it meets are the
    actual ones reflected about the operating input; a load step at the input of ``-G``
    has the opposite sign of the same disturbance at the input of ``G``.
    """
    lim = cond.output_limits
    if lim is not None:
        u0 = cond.u_op
        lim = (2.0 * u0 - lim[1], 2.0 * u0 - lim[0])
    return replace(cond, output_limits=lim,
                   operating_input=cond.u_op if lim is not None else cond.operating_input,
                   load_step=None if cond.load_step is None else -cond.load_step)


def _has_phase_crossover(plant: Plant) -> bool:
    try:
        plant.phase_crossover()
    except NoCrossoverError:
        return False
    return True


def assumed_dead_time(plant: Plant, sample_time: float | None) -> tuple[float, str | None]:
    """Dead time (s) to add to a delay-free model for the design, with the sentence saying so.

    Zero (and no sentence) for a model with dead time or with a phase crossover.

    Raises
    ------
    NotApplicableError
        For a delay-free model with no lag at all (a pure integrator has no time scale).

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> assumed_dead_time(FOPDT(gain=1.0, time_constant=5.0), None)[0]
    0.5
    """
    if plant.dead_time > 0 or _has_phase_crossover(plant):
        return 0.0, None
    lags = sum(t for t in plant._time_constants() if t > 0 and math.isfinite(t))
    if lags <= 0:
        raise NotApplicableError(
            f"`model` {plant.spec} has neither dead time nor a lag: it has no time scale to "
            "design for. Give the dead time the loop has (e.g. the sample time)."
        )
    h = 0.0 if sample_time is None else sample_time
    extra = max(ASSUMED_DELAY_SHARE * lags - h / 2.0, 0.0)
    if extra == 0.0:
        return 0.0, None
    note = (f"the model has no dead time, and a delay-free model lets a PID be arbitrarily "
            f"fast on paper: designed for an assumed dead time of {extra:.4g} s "
            f"({100 * ASSUMED_DELAY_SHARE:g} % of its lags"
            + (f", less the hold's h/2 = {h / 2:.4g} s" if h else "")
            + "), the unmodelled delay every real loop has; margins and responses are on the "
            "model as given. Identify the dead time, or give `sample_time`, to design for the "
            "real one")
    return extra, note
