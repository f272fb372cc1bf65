"""The reference relay rig as parameters and as an ngspice netlist (reference Chapter 4).

The loop is the one of the reference's Fig. 4.7: an op-amp comparator (the
relay, rails ``±Vsat``) drives five RC process stages and three delay stages
(voltage buffer + RC, eq. 4.2); the last stage's output ``y`` is fed back to
the comparator's inverting input. Every stage is isolated by a voltage
buffer, so the loop's linear part is exactly eq. 4.3,
``G(s) = prod 1/(R_i C_i s + 1)``, i.e.
:class:`relaytune.plants.ReferenceCircuit`.

Models (behavioural, no vendor model files):

* comparator: ``u* = Vsat tanh(A (v+ - y)/Vsat)`` (open-loop gain ``A`` around
  the switching point, saturating at the rails), followed by a slew-rate
  limiter ``du/dt = SR tanh((u* - u)/(1e-3 Vsat))``. Hysteresis is the usual
  positive-feedback resistor pair: ``v+ = u Rg/(Rg + Rf)``, which makes the
  comparator switch at ``y = ±eps`` with ``eps = Vsat Rg/(Rg + Rf)``.
* buffers: AD8031-like voltage followers, a single-pole op-amp
  ``A(s) = A0/(1 + s A0/(2π GBW))`` with an optional rail-to-rail output clamp;
  ``None`` gives an ideal unity follower.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from relaytune._validation import as_float, check_nonnegative, check_positive
from relaytune.exceptions import InvalidParameterError
from relaytune.io import atomic_write_text
from relaytune.plants import LagCascade, Plant, ReferenceCircuit

__all__ = [
    "COMPARATOR_PRESETS",
    "N_PROCESS",
    "N_STAGES",
    "CircuitParameters",
    "ladder_denominator",
    "netlist_text",
    "write_netlist",
]

N_STAGES = 8
N_PROCESS = 5
#: comparator models: (open-loop gain V/V, slew rate V/µs). 'ideal' is steep and fast enough
#: that the limit cycle equals the ideal relay's to ~1e-6; 'opamp' is a general-purpose
#: op-amp (µA741 class: 2e5 gain, 0.5 V/µs) wired as a comparator.
COMPARATOR_PRESETS: dict[str, tuple[float, float]] = {
    "ideal": (1e6, 1e4),
    "opamp": (2e5, 0.5),
}
#: AD8031 data-sheet values used by :meth:`CircuitParameters.realistic` (80 dB, 80 MHz)
AD8031_GAIN = 1e4
AD8031_GBW = 80e6
#: the hysteresis divider's ground-side resistor (ohms); Rf follows from eps
HYSTERESIS_RG = 10e3


def _stage_values(name: str, values: Any, unit: str) -> tuple[float, ...]:
    if np.isscalar(values):
        values = (values,) * N_STAGES
    try:
        vals = tuple(values)
    except TypeError:
        raise InvalidParameterError(
            f"`{name}` must be one value or {N_STAGES} values ({unit}); got {values!r}."
        ) from None
    if len(vals) != N_STAGES:
        raise InvalidParameterError(
            f"`{name}` must hold {N_STAGES} values (5 process + 3 delay stages, {unit}); "
            f"got {len(vals)}."
        )
    return tuple(check_positive(f"{name}[{i}]", v, unit=unit) for i, v in enumerate(vals))


def _optional_positive(name: str, value: Any, unit: str) -> float | None:
    return None if value is None else check_positive(name, value, unit=unit)


@dataclass(frozen=True, slots=True)
class CircuitParameters:
    """Component values and op-amp models of the reference relay rig.

    Parameters
    ----------
    vsat : float
        Comparator saturation voltage (V), the relay height ``h``; the reference
        used 6-12 V. Any value > 0 is accepted.
    resistances : float or sequence of 8 float
        ``R1..R8`` in ohms (R1..R5 process, R6..R8 delay stages); default 10 kΩ.
    capacitances : float or sequence of 8 float
        ``C1..C8`` in farads; default 10 µF.
    comparator_gain : float
        Open-loop gain ``A`` of the comparator op-amp (V/V), > 0. Below about
        1.9 the default loop does not oscillate (a linear, damped loop).
    slew_rate : float
        Comparator output slew rate in V/µs, > 0.
    hysteresis : float
        Switching threshold ``eps`` in volts (``0 <= eps < vsat``), made by a
        positive-feedback resistor pair; 0 for the reference's relay.
    buffer_gain : float or None
        Open-loop DC gain of the buffer op-amps; None for ideal followers.
    buffer_gbw : float or None
        Gain-bandwidth product of the buffer op-amps in Hz (AD8031: 80 MHz);
        None for an infinitely fast buffer. Used only with `buffer_gain`.
    buffer_rail : float or None
        Rail-to-rail output limit of the buffers (V, symmetric); None: no clamp.
    noise_std : float
        Standard deviation (V) of white measurement noise added to the sampled
        ``y`` after the simulation (the comparator sees the clean circuit).
    initial_output : float
        Initial voltage (V) of the last capacitor, i.e. ``y(0)``; non-zero so
        the comparator leaves the (unstable) rest point.
    process_buffers : bool
        True (default): a buffer after every process stage, so eq. 4.1 holds.
        False: the five process stages form an unbuffered RC ladder (each stage
        loads the one before, as in a plain cascade of RC sections); stage 5 is
        still buffered before the delay stages. The transfer function is then
        the ladder's, see :attr:`plant`.

    Examples
    --------
    >>> from relaytune.spice import CircuitParameters
    >>> p = CircuitParameters(vsat=10.0)
    >>> p.time_constants[0], p.plant.spec
    (0.1, 'circuit:R=10k*8,C=10u*8')
    >>> CircuitParameters.realistic(vsat=6.0).buffer_gbw
    80000000.0
    """

    vsat: float = 10.0
    resistances: tuple[float, ...] = (10e3,) * N_STAGES
    capacitances: tuple[float, ...] = (10e-6,) * N_STAGES
    comparator_gain: float = COMPARATOR_PRESETS["ideal"][0]
    slew_rate: float = COMPARATOR_PRESETS["ideal"][1]
    hysteresis: float = 0.0
    buffer_gain: float | None = None
    buffer_gbw: float | None = None
    buffer_rail: float | None = None
    noise_std: float = 0.0
    initial_output: float = -0.01
    process_buffers: bool = True

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "vsat", check_positive("vsat", self.vsat, unit="V"))
        set_(self, "resistances", _stage_values("resistances", self.resistances, "ohms"))
        set_(self, "capacitances", _stage_values("capacitances", self.capacitances, "farads"))
        set_(self, "comparator_gain", check_positive("comparator_gain", self.comparator_gain,
                                                     unit="V/V"))
        set_(self, "slew_rate", check_positive("slew_rate", self.slew_rate, unit="V/µs"))
        eps = check_nonnegative("hysteresis", self.hysteresis, unit="V")
        if eps >= self.vsat:
            raise InvalidParameterError(
                f"`hysteresis` must be below `vsat` ({self.vsat:g} V), or the comparator can never "
                f"switch back; got {eps:g} V."
            )
        set_(self, "hysteresis", eps)
        set_(self, "buffer_gain", _optional_positive("buffer_gain", self.buffer_gain, "V/V"))
        set_(self, "buffer_gbw", _optional_positive("buffer_gbw", self.buffer_gbw, "Hz"))
        if self.buffer_gbw is not None and self.buffer_gain is None:
            raise InvalidParameterError(
                "`buffer_gbw` needs `buffer_gain` (the op-amp's DC open-loop gain, e.g. 1e4 for "
                f"the AD8031); got buffer_gbw={self.buffer_gbw:g} Hz with buffer_gain=None."
            )
        set_(self, "buffer_rail", _optional_positive("buffer_rail", self.buffer_rail, "V"))
        set_(self, "noise_std", check_nonnegative("noise_std", self.noise_std, unit="V"))
        y0 = as_float("initial_output", self.initial_output, unit="V")
        if y0 == 0.0 or abs(y0) >= self.vsat:
            raise InvalidParameterError(
                f"`initial_output` must be non-zero (to start the oscillation) and below `vsat` in "
                f"magnitude; got {y0!r} V. Use e.g. -0.01."
            )
        set_(self, "initial_output", y0)
        if not isinstance(self.process_buffers, (bool, np.bool_)):
            raise InvalidParameterError(
                f"`process_buffers` must be True or False; got {self.process_buffers!r}."
            )
        set_(self, "process_buffers", bool(self.process_buffers))

    @classmethod
    def realistic(cls, **kwargs: Any) -> CircuitParameters:
        """The rig with real op-amps: a µA741-class comparator and AD8031 buffers.

        Keyword arguments override the presets (``comparator_gain=2e5``,
        ``slew_rate=0.5`` V/µs, ``buffer_gain=1e4``, ``buffer_gbw=80e6`` Hz,
        ``buffer_rail=vsat``).
        """
        gain, slew = COMPARATOR_PRESETS["opamp"]
        vsat = kwargs.get("vsat", 10.0)
        opts: dict[str, Any] = {"comparator_gain": gain, "slew_rate": slew,
                                "buffer_gain": AD8031_GAIN, "buffer_gbw": AD8031_GBW,
                                "buffer_rail": vsat}
        opts.update(kwargs)
        return cls(**opts)

    @property
    def time_constants(self) -> tuple[float, ...]:
        """``R_i C_i`` in seconds."""
        return tuple(r * c for r, c in zip(self.resistances, self.capacitances, strict=True))

    @property
    def plant(self) -> Plant:
        """The circuit's transfer function as a relaytune plant.

        With buffered process stages this is eq. 4.3, a
        :class:`~relaytune.plants.ReferenceCircuit`. An unbuffered ladder has
        ``1/(A(s) prod_{6..8}(tau_i s+1))`` with ``A(s)`` the ladder's
        chain-matrix entry; an RC ladder's poles are real and negative, so this
        is returned as a :class:`~relaytune.plants.LagCascade` of the ladder's
        own time constants (``-1/roots of A``) and the three delay lags.
        """
        if self.process_buffers:
            return ReferenceCircuit(resistances=self.resistances, capacitances=self.capacitances)
        roots = np.roots(ladder_denominator(self.resistances[:N_PROCESS],
                                            self.capacitances[:N_PROCESS]))
        if np.any(np.abs(roots.imag) > 1e-9 * np.abs(roots)) or np.any(roots.real >= 0):
            raise InvalidParameterError(  # pragma: no cover - impossible for positive R, C
                f"the RC ladder's poles must be real and negative; got {roots!r}."
            )
        taus = sorted((-1.0 / roots.real).tolist(), reverse=True)
        return LagCascade(gain=1.0, time_constants=(*taus, *self.time_constants[N_PROCESS:]))

    @property
    def ideal(self) -> bool:
        """True when the op-amp models are the ideal ones (the eq. 4.3 loop)."""
        return (self.buffer_gain is None and self.hysteresis == 0.0 and self.process_buffers
                and (self.comparator_gain, self.slew_rate) == COMPARATOR_PRESETS["ideal"])

    def replace(self, **changes: Any) -> CircuitParameters:
        """A copy with some fields changed (validated again)."""
        fields = self.to_dict()
        fields.update(changes)
        return CircuitParameters(**fields)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (lists for R and C)."""
        out = asdict(self)
        out["resistances"] = list(self.resistances)
        out["capacitances"] = list(self.capacitances)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> CircuitParameters:
        """Inverse of :meth:`to_dict` (unknown keys are an error)."""
        known = set(cls.__dataclass_fields__)
        extra = sorted(set(data) - known)
        if extra:
            raise InvalidParameterError(
                f"unknown circuit parameter(s) {', '.join(extra)}; valid: {', '.join(sorted(known))}."
            )
        return cls(**data)


def ladder_denominator(resistances: tuple[float, ...],
                       capacitances: tuple[float, ...]) -> np.ndarray:
    """``A(s)`` (descending powers) of an unloaded RC ladder, ``V_out/V_in = 1/A(s)``.

    Each section is a series R followed by a shunt C; the chain (ABCD) matrix
    of the ladder is the product of ``[[1, R], [0, 1]] [[1, 0], [C s, 1]]``.

    Examples
    --------
    >>> ladder_denominator((1.0, 1.0), (1.0, 1.0)).tolist()  # two RC sections: s^2 + 3 s + 1
    [1.0, 3.0, 1.0]
    """
    P = np.polynomial.Polynomial
    m = [[P([1.0]), P([0.0])], [P([0.0]), P([1.0])]]
    for r, c in zip(resistances, capacitances, strict=True):
        sec = [[P([1.0, r * c]), P([r])], [P([0.0, c]), P([1.0])]]  # series R then shunt C
        m = [[m[0][0] * sec[0][0] + m[0][1] * sec[1][0], m[0][0] * sec[0][1] + m[0][1] * sec[1][1]],
             [m[1][0] * sec[0][0] + m[1][1] * sec[1][0], m[1][0] * sec[0][1] + m[1][1] * sec[1][1]]]
    return m[0][0].coef[::-1].copy()


def _num(x: float) -> str:
    """A SPICE number that reads back exactly (no SI suffix ambiguity: 'm' vs 'meg')."""
    return repr(float(x))


def netlist_text(params: CircuitParameters, *, duration: float = 60.0, max_step: float = 1e-3,
                 step: float = 1e-3, output: str = "spice.dat") -> str:
    """The ngspice netlist of the rig, with a batch ``.control`` block writing `output`.

    Parameters
    ----------
    params : CircuitParameters
    duration : float
        Transient stop time (s).
    max_step : float
        Largest internal time step (s); resolve the comparator switching with
        about period/2000.
    step : float
        Output interval (s); results are interpolated onto this grid.
    output : str
        File name ``wrdata`` writes (columns ``t u t y``), relative to the
        working directory of ngspice.

    Returns
    -------
    str
        The netlist; ``.param vsat`` and the component lines are plain SPICE,
        so the file opens in other simulators after removing ``.control``.

    Examples
    --------
    >>> from relaytune.spice import CircuitParameters, netlist_text
    >>> text = netlist_text(CircuitParameters())
    >>> [line for line in text.splitlines() if line.startswith("R1 ")]
    ['R1 u n1 10000.0']
    """
    if not isinstance(params, CircuitParameters):
        raise InvalidParameterError(
            f"`params` must be a CircuitParameters; got {type(params).__name__}."
        )
    duration = check_positive("duration", duration, unit="s")
    max_step = check_positive("max_step", max_step, unit="s")
    step = check_positive("step", step, unit="s")
    if not isinstance(output, str) or not output or any(ch in output for ch in " \n\t"):
        raise InvalidParameterError(f"`output` must be a file name without spaces; got {output!r}.")
    p = params
    vs = _num(p.vsat)
    lines = [
        "* relaytune reference relay rig (comparator + 5 RC process + 3 buffered RC delay stages)",
        f"* parameters: {p.to_dict()}",
        f".param vsat={vs}",
        "* comparator: open-loop gain A, saturating at the rails, then a slew-rate limiter",
    ]
    if p.hysteresis > 0.0:
        rg = HYSTERESIS_RG
        rf = rg * (p.vsat / p.hysteresis - 1.0)
        lines += [f"Rhf u inp {_num(rf)}", f"Rhg inp 0 {_num(rg)}"]
        plus = "v(inp)"
    else:
        plus = "0"
    gain = _num(p.comparator_gain)
    lines += [
        f"Bcmp ucmd 0 V = vsat*tanh({gain}*({plus} - v(y))/vsat)",
        f"Bslew 0 us I = {_num(p.slew_rate * 1e6)}*tanh((v(ucmd) - v(us))/(1e-3*vsat))",
        "Cslew us 0 1",
        "Rslew us 0 1e12",
        "Eout u 0 us 0 1",
        "* RC stages; each stage output is buffered before the next stage"
        + ("" if p.process_buffers else " (process stages 1-4: unbuffered ladder)"),
    ]
    src = "u"
    for i in range(1, N_STAGES + 1):
        node = "y" if i == N_STAGES else f"n{i}"
        kind = "process" if i <= N_PROCESS else "delay"
        lines.append(f"* stage {i} ({kind})")
        lines.append(f"R{i} {src} {node} {_num(p.resistances[i - 1])}")
        lines.append(f"C{i} {node} 0 {_num(p.capacitances[i - 1])}")
        if i < N_STAGES and (p.process_buffers or i >= N_PROCESS):
            lines += _buffer_lines(i, node, f"b{i}", p)
            src = f"b{i}"
        elif i < N_STAGES:
            src = node  # unbuffered ladder: the next R loads this node
    ics = [f"v(us)={vs}", f"v(y)={_num(p.initial_output)}"]
    ics += [f"v(n{i})=0" for i in range(1, N_STAGES)]
    if p.buffer_gain is not None:
        ics += [f"v(a{i})=0" for i in range(1, N_STAGES)
                if p.process_buffers or i >= N_PROCESS]
    lines += [
        f".ic {' '.join(ics)}",
        # tight tolerances: the limit cycle is compared with the exact one to 1e-4
        ".options reltol=1e-6 abstol=1e-12 vntol=1e-9 interp",
        f".tran {_num(step)} {_num(duration)} 0 {_num(max_step)} uic",
        ".control",
        "run",
        "set wr_singlescale",
        "set wr_vecnames",
        "option numdgt=12",
        f"wrdata {output} v(u) v(y)",
        "quit",
        ".endc",
        ".end",
    ]
    return "\n".join(lines) + "\n"


def _buffer_lines(i: int, node: str, out: str, p: CircuitParameters) -> list[str]:
    if p.buffer_gain is None:
        return [f"Ebuf{i} {out} 0 {node} 0 1"]
    a0 = p.buffer_gain
    # single pole: transconductance 1 S into R = A0 || C, pole at GBW/A0
    cap = 1.0 / (2.0 * math.pi * p.buffer_gbw) if p.buffer_gbw is not None else 0.0
    lines = [f"Gbuf{i} 0 a{i} {node} {out} 1", f"Rbuf{i} a{i} 0 {_num(a0)}"]
    if cap > 0.0:
        lines.append(f"Cbuf{i} a{i} 0 {_num(cap)}")
    if p.buffer_rail is not None:
        rail = _num(p.buffer_rail)
        lines.append(f"Bbuf{i} {out} 0 V = max(min(v(a{i}), {rail}), -{rail})")
    else:
        lines.append(f"Ebuf{i} {out} 0 a{i} 0 1")
    return lines


def write_netlist(params: CircuitParameters, path: str | os.PathLike[str], *,
                  duration: float = 60.0, max_step: float = 1e-3, step: float = 1e-3,
                  output: str = "spice.dat") -> Path:
    """Write :func:`netlist_text` to `path` atomically and return the path.

    The keyword arguments are those of :func:`netlist_text`.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from relaytune.spice import CircuitParameters, write_netlist
    >>> path = write_netlist(CircuitParameters(), pathlib.Path(tempfile.mkdtemp()) / "rig.cir")
    >>> path.read_text().splitlines()[-1]
    '.end'
    """
    text = netlist_text(params, duration=duration, max_step=max_step, step=step, output=output)
    return atomic_write_text(path, text)


def stage_values_from_text(name: str, text: str) -> tuple[float, ...]:
    """Parse ``'10k*5+4.7k*3'`` (or one value) into 8 component values, like plant specs."""
    from relaytune.plants import parse_plant_spec

    key = {"R": "R", "C": "C"}.get(name.strip("-").upper()[:1])
    if key is None:
        raise InvalidParameterError(f"`name` must be 'R' or 'C'; got {name!r}.")
    circuit = parse_plant_spec(f"circuit:{key}={text}")
    assert isinstance(circuit, ReferenceCircuit)  # a 'circuit:' spec always builds one
    return circuit.resistances if key == "R" else circuit.capacitances

