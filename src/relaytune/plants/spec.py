"""Plant spec strings: the compact plant description used on the command line.

Grammar: ``kind:key=value,key=value,...``. Numbers accept SI prefixes where a
unit makes sense (``10k`` ohms, ``10u`` farads, ``100ms``); lists of lags or
components use ``value x count`` (or ``*``) joined by ``+``.

=================================================  ==========================================
spec                                               plant
=================================================  ==========================================
``fopdt:K=1,T1=10,D=1``                            ``K e^{-Ds}/(T1 s+1)``
``sopdt:K=2,T1=3,D=0.5``                           ``K e^{-Ds}/(T1 s+1)^2``
``sopdt:K=1,T1=2,T2=0.5,D=0.3``                    ``K e^{-Ds}/((T1 s+1)(T2 s+1))``
``hopdt:K=1,T1=1,n=3,T0=0.5,D=0.2``                ``K(-T0 s+1)e^{-Ds}/(T1 s+1)^n`` (eq. 3.7)
``ipdt:K=0.5,D=1``                                 ``K e^{-Ds}/s``
``ifopdt:K=1,T1=2,D=1``                            ``K e^{-Ds}/(s(T1 s+1))``
``ufopdt:K=1,T1=5,D=1``                            ``K e^{-Ds}/(T1 s-1)``
``lags:K=1,T=0.1x3+0.001x5,D=0.8``                 ``K e^{-Ds}/prod(T_i s+1)``
``circuit:R=10k,C=10u``                            reference circuit, all eight stages alike
``circuit:R=10k*5+4.7k*3,C=10u*8``                 R1..R8 and C1..C8 given stage by stage
``tf:num=2;1,den=1;3;1,D=0.5``                     ``(2s+1)e^{-0.5s}/(s^2+3s+1)``
=================================================  ==========================================

``K`` defaults to 1 and ``D`` to 0; time constants must be given. ``circuit``
defaults to 10 kΩ and 10 µF per stage.
"""

from __future__ import annotations

import re
from collections.abc import Callable

from relaytune.exceptions import InvalidParameterError
from relaytune.plants.base import Plant
from relaytune.plants.fopdt import FOPDT, UnstableFOPDT
from relaytune.plants.integrating import IFOPDT, IPDT
from relaytune.plants.lags import LagCascade, ReferenceCircuit
from relaytune.plants.rational import TransferFunctionPlant
from relaytune.plants.sopdt import SOPDT, HigherOrderPDT, UnderdampedSOPDT, ZeroSOPDT

__all__ = ["SPEC_KINDS", "format_si", "parse_plant_spec"]

_PREFIX = {"p": -12, "n": -9, "u": -6, "µ": -6, "m": -3, "": 0, "k": 3, "M": 6, "G": 9}
_NUMBER = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*([^\s]*)\s*$")

# unit family of each key: which suffixes are legal
_UNITS = {"time": ("s",), "ohm": ("", "ohm", "Ohm", "Ω", "R"), "farad": ("", "F"), "none": ()}
_KEYS: dict[str, dict[str, str]] = {
    "fopdt": {"K": "none", "T1": "time", "D": "time"},
    "ufopdt": {"K": "none", "T1": "time", "D": "time"},
    "sopdt": {"K": "none", "T1": "time", "T2": "time", "D": "time"},
    "hopdt": {"K": "none", "T1": "time", "n": "int", "T0": "time", "D": "time"},
    "usopdt": {"K": "none", "T1": "time", "zeta": "none", "D": "time"},
    "sopdtz": {"K": "none", "T1": "time", "T2": "time", "T0": "time", "D": "time"},
    "ipdt": {"K": "none", "D": "time"},
    "ifopdt": {"K": "none", "T1": "time", "D": "time"},
    "lags": {"K": "none", "T": "time-list", "D": "time"},
    "circuit": {"R": "ohm-list", "C": "farad-list"},
    "tf": {"num": "coeffs", "den": "coeffs", "D": "time"},
}
_REQUIRED = {
    "fopdt": ("T1",),
    "ufopdt": ("T1",),
    "sopdt": ("T1",),
    "hopdt": ("T1", "n"),
    "usopdt": ("T1", "zeta"),
    "sopdtz": ("T1", "T0"),
    "ipdt": (),
    "ifopdt": ("T1",),
    "lags": ("T",),
    "circuit": (),
    "tf": ("num", "den"),
}
SPEC_KINDS: tuple[str, ...] = tuple(_KEYS)


def parse_plant_spec(text: str) -> Plant:
    """Build a plant from a spec string such as ``'fopdt:K=1,T1=10,D=1'``.

    Parameters
    ----------
    text : str
        The spec; see the module docstring for every form.

    Returns
    -------
    Plant
        The plant. ``parse_plant_spec(p.spec) == p`` for every plant ``p``.

    Raises
    ------
    InvalidParameterError
        Unknown kind or key, a key without a value, a repeated key, a bad
        number or unit, a missing required key, or a non-physical value.

    Examples
    --------
    >>> from relaytune.plants import parse_plant_spec
    >>> parse_plant_spec("fopdt:K=1,T1=10,D=1")
    FOPDT(gain=1.0, time_constant=10.0, dead_time=1.0)
    >>> parse_plant_spec("lags:K=1,T=0.1x3+0.001x5,D=0.8").time_constants[2:4]
    (0.1, 0.001)
    >>> round(parse_plant_spec("circuit:R=10k*5+4.7k*3,C=10u*8").time_constants[-1], 9)
    0.047
    """
    if not isinstance(text, str):
        raise InvalidParameterError(f"`plant` spec must be a string; got {type(text).__name__}.")
    kind, sep, body = text.strip().partition(":")
    kind = kind.strip().lower()
    if kind not in _KEYS:
        raise InvalidParameterError(
            f"unknown plant kind {kind!r} in `plant` spec {text!r}; use one of "
            f"{', '.join(SPEC_KINDS)} (e.g. 'fopdt:K=1,T1=10,D=1')."
        )
    keys = _KEYS[kind]
    values: dict[str, str] = {}
    for raw in list(body.split(",")) if sep and body.strip() else []:
        key, eq, val = raw.partition("=")
        key = key.strip()
        if not eq:
            raise InvalidParameterError(
                f"`{key or raw}` in `plant` spec {text!r} has no '=value'; write key=value pairs "
                "separated by commas."
            )
        if key not in keys:
            raise InvalidParameterError(
                f"unknown key `{key}` for a {kind} plant in {text!r}; valid keys: {', '.join(keys)}."
            )
        if key in values:
            raise InvalidParameterError(f"key `{key}` is given twice in `plant` spec {text!r}.")
        if not val.strip():
            raise InvalidParameterError(f"key `{key}` in `plant` spec {text!r} has no value.")
        values[key] = val.strip()
    missing = [k for k in _REQUIRED[kind] if k not in values]
    if missing:
        raise InvalidParameterError(
            f"a {kind} plant needs {', '.join('`' + m + '`' for m in missing)}; got {text!r}."
        )
    parsed = {k: _parse_value(k, v, keys[k], text) for k, v in values.items()}
    try:
        return _BUILDERS[kind](parsed)
    except InvalidParameterError as exc:
        # the constructors speak of `time_constant`; the user wrote `T1`
        msg = str(exc)
        for arg, key in _ARG_KEYS.items():
            msg = msg.replace(f"`{arg}", f"`{key}")
        raise InvalidParameterError(f"{msg} (in `plant` spec {text!r})") from None


#: constructor argument -> spec key, for error messages
_ARG_KEYS = {
    "time_constant2": "T2", "time_constants": "T", "time_constant": "T1", "dead_time": "D",
    "gain": "K", "zero_time": "T0", "order": "n", "resistances": "R", "capacitances": "C",
    "num": "num", "den": "den",
}


def _parse_value(key: str, value: str, family: str, text: str) -> object:
    if family == "int":
        # at most a few digits: a longer one is out of every range (and int() of thousands of
        # digits raises), so it is refused before any conversion
        if not re.fullmatch(r"\d{1,6}", value):
            raise InvalidParameterError(
                f"`{key}` must be a positive integer of at most 6 digits; got {value!r} in {text!r}."
            )
        return int(value)
    if family == "coeffs":
        coeffs = [v for v in re.split(r"[;\s]+", value) if v]
        _check_size(key, len(coeffs), MAX_COEFFICIENTS, text)
        return [_number(key, v, "none", text) for v in coeffs]
    if family.endswith("-list"):
        unit = family[: -len("-list")]
        out: list[float] = []
        for part in value.split("+"):
            head, count = part, 1
            m = re.fullmatch(r"(.+?)[x*](\d+)", part.strip())
            if m:
                head, digits = m.group(1), m.group(2)
                # the size is checked before the list is built (`0.1x99999999999` would not fit
                # in memory); int() of a long digit string is itself refused by Python
                if len(digits) > 6:
                    raise InvalidParameterError(
                        f"`{key}` in `plant` spec {text[:80]!r} repeats a value {digits[:20]} "
                        f"times; at most {MAX_LIST_ITEMS} values are allowed."
                    )
                count = int(digits)
                if count < 1:
                    raise InvalidParameterError(f"repeat count in `{key}={value}` must be >= 1.")
            _check_size(key, len(out) + count, MAX_LIST_ITEMS, text)
            out.extend([_number(key, head, unit, text)] * count)
        return out
    return _number(key, value, family, text)


#: most values a list key (lags, stages) may hold; the plants allow at most 40 lags
MAX_LIST_ITEMS = 40
#: most polynomial coefficients of a `tf` spec (degree 40)
MAX_COEFFICIENTS = 41


def _check_size(key: str, count: int, limit: int, text: str) -> None:
    if count > limit:
        raise InvalidParameterError(
            f"`{key}` in `plant` spec {text[:80]!r} lists {count} values; at most {limit} are "
            "allowed."
        )


def _number(key: str, token: str, family: str, text: str) -> float:
    m = _NUMBER.match(token)
    if not m:
        raise InvalidParameterError(f"`{key}` must be a number; got {token!r} in {text!r}.")
    mantissa, suffix = m.group(1), m.group(2)
    if family == "none":
        if suffix:
            raise InvalidParameterError(
                f"`{key}` takes a plain number; got unit {suffix!r} in {text!r}."
            )
        return float(mantissa)
    allowed = _UNITS[family]
    for prefix, exp in sorted(_PREFIX.items(), key=lambda kv: -len(kv[0])):
        if suffix.startswith(prefix) and suffix[len(prefix) :] in (*allowed, ""):
            unit = suffix[len(prefix) :]
            if family == "time" and prefix and not unit:
                continue  # '5m' is ambiguous for a time; demand '5ms'
            return float(f"{mantissa}e{exp}") if exp else float(mantissa)
    hint = {"time": "seconds, e.g. 0.5, 0.5s or 500ms", "ohm": "ohms, e.g. 10k or 4.7kohm",
            "farad": "farads, e.g. 10u or 10uF"}[family]
    raise InvalidParameterError(f"bad unit {suffix!r} for `{key}` in {text!r}; give {hint}.")


def format_si(x: float) -> str:
    """Format `x` with an SI prefix so that it parses back exactly (``1e-05`` -> ``'10u'``)."""
    from relaytune.plants._common import fmt

    for prefix, exp in (("G", 9), ("M", 6), ("k", 3), ("", 0), ("m", -3), ("u", -6), ("n", -9), ("p", -12)):
        if abs(x) >= 10.0**exp * (1 - 1e-9) or prefix == "p":
            for digits in range(1, 18):
                mant = f"{x / 10.0**exp:.{digits}g}"
                if "e" not in mant and float(f"{mant}e{exp}") == x:
                    return mant + prefix
            break
    return fmt(x)


def _fopdt_like(cls: type) -> Callable[[dict], Plant]:
    def build(p: dict) -> Plant:
        return cls(gain=p.get("K", 1.0), time_constant=p["T1"], dead_time=p.get("D", 0.0))

    return build


_BUILDERS: dict[str, Callable[[dict], Plant]] = {
    "fopdt": _fopdt_like(FOPDT),
    "ufopdt": _fopdt_like(UnstableFOPDT),
    "ifopdt": _fopdt_like(IFOPDT),
    "sopdt": lambda p: SOPDT(
        gain=p.get("K", 1.0), time_constant=p["T1"], dead_time=p.get("D", 0.0),
        time_constant2=p.get("T2"),
    ),
    "hopdt": lambda p: HigherOrderPDT(
        gain=p.get("K", 1.0), time_constant=p["T1"], order=p["n"], zero_time=p.get("T0", 0.0),
        dead_time=p.get("D", 0.0),
    ),
    "usopdt": lambda p: UnderdampedSOPDT(gain=p.get("K", 1.0), time_constant=p["T1"],
                                         damping=p["zeta"], dead_time=p.get("D", 0.0)),
    "sopdtz": lambda p: ZeroSOPDT(gain=p.get("K", 1.0), time_constant=p["T1"], zero_time=p["T0"],
                                  dead_time=p.get("D", 0.0), time_constant2=p.get("T2")),
    "ipdt": lambda p: IPDT(gain=p.get("K", 1.0), dead_time=p.get("D", 0.0)),
    "lags": lambda p: LagCascade(gain=p.get("K", 1.0), time_constants=p["T"], dead_time=p.get("D", 0.0)),
    "circuit": lambda p: ReferenceCircuit(
        resistances=_stages("R", p.get("R", [10e3])), capacitances=_stages("C", p.get("C", [10e-6]))
    ),
    "tf": lambda p: TransferFunctionPlant(num=p["num"], den=p["den"], dead_time=p.get("D", 0.0)),
}


def _stages(key: str, vals: list[float]) -> tuple[float, ...]:
    if len(vals) == 1:
        return (vals[0],) * ReferenceCircuit.n_stages
    if len(vals) != ReferenceCircuit.n_stages:
        raise InvalidParameterError(
            f"`{key}` of a circuit needs 1 or {ReferenceCircuit.n_stages} values "
            f"(R1..R5 process, R6..R8 delay stages); got {len(vals)}."
        )
    return tuple(vals)
