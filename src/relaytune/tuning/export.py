"""Gains in the form the controllers people run expect: Marlin, Klipper, ESPHome, Arduino PID_v1.

relaytune's gains are the continuous parallel form ``C(s) = kp + ki/s + kd s/(tf s + 1)`` in
the units of the model: ``kp`` in plant-input units per output unit, ``ki`` per second, ``kd``
in seconds. Each controller implements a discrete version at its own sample period with its
own output scale; :func:`export_gains` converts, and says what the target's discretisation and
derivative filter do to the robustness (Ms on the model with the controller as it runs).

How each target computes its output (read from the projects' sources; docs/export.md):

* **Marlin** (``Marlin/src/module/temperature.h``, ``PID_t::get_pid_output``; M301 in
  ``Marlin/src/gcode/config/M301.cpp``): ``M301 P I D`` takes per-second gains ("unscaled") on
  an output of 0..``PID_MAX`` (255) PWM counts; ``set_Ki``/``set_Kd`` store ``I * PID_dT`` and
  ``D / PID_dT`` (``scalePID_i``/``scalePID_d``) and the loop sums the error per sample and
  filters ``Kd (y_prev - y)`` with ``work_d += PID_K2 (raw - work_d)``, ``PID_K2 = 1 - PID_K1``
  (0.95 by default): a first-order filter of time constant ``PID_dT K1 / (1 - K1)``.
* **Klipper** (``klippy/extras/heaters.py``, ``ControlPID``): ``pid_Kp``, ``pid_Ki``, ``pid_Kd``
  are divided by ``PID_PARAM_BASE = 255`` and act on a 0..1 power, per second (trapezoidal
  integral); the derivative of the temperature is smoothed with ``smooth = 1 + smooth_time/dt``,
  a first-order filter of time constant ``smooth_time``.
* **ESPHome** (``esphome/components/pid/pid_controller.cpp``, ``PIDController::update``):
  ``kp, ki, kd`` per second on a -1..1 output (1 = full heat), the derivative of the error
  averaged over ``derivative_averaging_samples`` samples.
* **Arduino PID_v1** (br3ttb, ``PID_v1.cpp``, ``SetTunings``/``SetSampleTime``/``Compute``):
  ``Kp, Ki, Kd`` per second; ``SetTunings`` stores ``Ki * SampleTime`` and
  ``Kd / SampleTime``; output 0..255 unless ``SetOutputLimits``; derivative on measurement,
  unfiltered.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from relaytune._validation import as_float, check_choice, check_positive
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import Plant
from relaytune.relay import PID

__all__ = ["EXPORT_FORMATS", "ControllerExport", "export_gains"]

#: format -> (what it targets, its default sample period in s, where that default comes from)
EXPORT_FORMATS: dict[str, tuple[str, float | None, str]] = {
    "marlin": ("Marlin M301 P I D (hotend; M304 for the bed)", 0.16384,
               ("PID_dT = OVERSAMPLENR * ACTUAL_ADC_SAMPLES / TEMP_TIMER_FREQUENCY = 16 * 10 / 976.5625 "
               "on an AVR board")),
    "klipper": ("Klipper [extruder] or [heater_bed] control: pid", 0.3,
                "the report time of Klipper's ADC temperature sensors"),
    "esphome": ("ESPHome climate: platform: pid control_parameters", 1.0,
                "the sensor's update_interval (set it to match)"),
    "arduino-pid": ("Arduino PID_v1 (br3ttb) Kp, Ki, Kd with SetSampleTime", 0.1,
                    "PID_v1's default SampleTime of 100 ms"),
    "json": ("relaytune's parallel gains with the conversions of every format", None, ""),
}
#: Marlin's default derivative smoothing factor (Configuration.h)
MARLIN_PID_K1 = 0.95


@dataclass(frozen=True, slots=True)
class ControllerExport:
    """Gains converted for one controller.

    Attributes
    ----------
    format : str
        A key of :data:`EXPORT_FORMATS`.
    text : str
        What to paste (G-code line, config section, YAML block, C++ lines or JSON).
    gains : dict
        The numbers in the target's own units.
    sample_period : float or None
        The controller's sample period the conversion assumed, seconds.
    output_range : (float, float)
        The plant inputs (model units) that the controller's zero and full output stand for.
    ms_continuous, ms_as_run : float
        Maximum sensitivity on the model of the continuous PID, and of the controller as it
        runs (half a sample of delay for the zero-order hold, its own derivative filter); NaN
        without a model.
    notes : tuple of str
    """

    format: str
    text: str
    gains: dict[str, float]
    sample_period: float | None
    output_range: tuple[float, float]
    ms_continuous: float
    ms_as_run: float
    notes: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"format": self.format, "text": self.text, "gains": dict(self.gains),
                "sample_period": self.sample_period, "output_range": list(self.output_range),
                "ms_continuous": _num(self.ms_continuous), "ms_as_run": _num(self.ms_as_run),
                "notes": list(self.notes)}


def _num(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _gains(source: Any) -> tuple[float, float, float, float]:
    if isinstance(source, Mapping):
        try:
            return tuple(float(source.get(k, 0.0) or 0.0) for k in ("kp", "ki", "kd", "tf"))  # type: ignore[return-value]
        except (TypeError, ValueError):
            raise InvalidParameterError(
                f"`gains` must map kp, ki, kd (and tf) to numbers; got {dict(source)!r}.") from None
    if all(hasattr(source, k) for k in ("kp", "ki", "kd")):
        return (float(source.kp), float(source.ki), float(source.kd), float(getattr(source, "tf", 0.0) or 0.0))
    raise InvalidParameterError(
        f"`gains` must be a Tuning, a PID or a mapping with kp, ki, kd; got {type(source).__name__}.")


def _output_range(value: Any) -> tuple[float, float]:
    if isinstance(value, str):
        parts = value.split(",")
        try:
            value = tuple(float(p) for p in parts)
        except ValueError:
            value = ()
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise InvalidParameterError(
            f"`output_range` must be LO,HI (the plant inputs of zero and full output); got {value!r}.") from None
    lo, hi = as_float("output_range[0]", lo), as_float("output_range[1]", hi)
    if not lo < hi:
        raise InvalidParameterError(f"`output_range` must satisfy LO < HI; got ({lo}, {hi}).")
    return lo, hi


def _ms(model: Plant | None, kp: float, ki: float, kd: float, tf: float, delay: float) -> float:
    """Ms of the PID on `model` with `delay` seconds added (NaN when it cannot be computed)."""
    if model is None or (kp == 0 and ki == 0 and kd == 0):
        return math.nan
    from relaytune.tuning.robustness import robustness

    try:
        plant = dataclasses.replace(model, dead_time=model.dead_time + delay) if delay else model
        return float(robustness(plant, PID(kp=kp, ki=ki, kd=kd, tf=tf)).ms)
    except (TypeError, ValueError, AttributeError):
        return math.nan


def export_gains(gains: Any, format: str, *, sample_period: float | None = None,
                 output_range: Any = (0.0, 1.0), model: Plant | None = None,
                 setpoint: float | None = None) -> ControllerExport:
    """Convert parallel PID gains to what `format` expects, at its sample period.

    Parameters
    ----------
    gains : Tuning, PID or mapping
        ``kp, ki, kd`` (and ``tf``) in the model's units, parallel form.
    format : {'marlin', 'klipper', 'esphome', 'arduino-pid', 'json'}
    sample_period : float, optional
        The controller's sample period in seconds; default the format's usual one
        (:data:`EXPORT_FORMATS`).
    output_range : (float, float) or 'LO,HI'
        The plant inputs, in the model's units, that the controller's zero and full output
        give: (0, 100) when the model's input is heater power in %, (0, 1) for a fraction
        (the default), (0, 255) for PWM counts.
    model : Plant, optional
        When given, the robustness of the controller as it runs is reported.
    setpoint : float, optional
        Written into the ESPHome block as ``default_target_temperature``.

    Returns
    -------
    ControllerExport

    Examples
    --------
    >>> e = export_gains({"kp": 2.0, "ki": 0.05, "kd": 10.0}, "marlin", output_range=(0, 100))
    >>> e.text
    'M301 P5.1 I0.1275 D25.5'
    >>> export_gains({"kp": 2.0, "ki": 0.05, "kd": 10.0}, "arduino-pid", output_range=(0, 100),
    ...              sample_period=0.5).gains
    {'Kp': 5.1, 'Ki': 0.1275, 'Kd': 25.5, 'SampleTime_ms': 500}
    """
    fmt = check_choice("format", format, EXPORT_FORMATS)
    kp, ki, kd, tf = _gains(gains)
    lo, hi = _output_range(output_range)
    span = hi - lo
    dt = EXPORT_FORMATS[fmt][1] if sample_period is None else check_positive(
        "sample_period", sample_period, unit="seconds")
    notes: list[str] = []
    if (lo, hi) == (0.0, 1.0) and output_range == (0.0, 1.0):
        notes.append("assumed the model's plant input is a fraction of full output (0..1); give "
                     "the output range (e.g. 0,100 for percent) if it is not")
    if kp < 0 or ki < 0 or kd < 0:
        notes.append("negative gains (a reverse-acting process): Marlin, Klipper and ESPHome heat "
                     "only; Arduino PID_v1 wants the magnitudes with REVERSE")
    ms0 = _ms(model, kp, ki, kd, tf, 0.0)
    tf_run = tf
    # every controller format has a sample period of its own (json has none: no conversion)
    period = math.nan if dt is None else dt
    if fmt == "marlin":
        s = 255.0 / span
        g = {"P": kp * s, "I": ki * s, "D": kd * s}
        text = f"M301 P{_fmt(g['P'])} I{_fmt(g['I'])} D{_fmt(g['D'])}"
        tf_run = period * MARLIN_PID_K1 / (1.0 - MARLIN_PID_K1)
        notes.append(f"M301 takes per-second gains on 0..255 (PID_MAX) and scales them by PID_dT = "
                     f"{period:g} s itself; its derivative filter (PID_K1 {MARLIN_PID_K1}) has a time "
                     f"constant of {tf_run:.3g} s")
        if kd and tf > 0:
            k1 = tf / (tf + period)
            notes.append(f"for the filter these gains were tuned with (tf {tf:.3g} s) set "
                         f"#define PID_K1 {k1:.3f}")
        notes.append("then M500 to save; M304 with the same numbers for the bed")
    elif fmt == "klipper":
        s = 255.0 / span
        g = {"pid_Kp": kp * s, "pid_Ki": ki * s, "pid_Kd": kd * s}
        lines = ["[extruder]", "control: pid"] + [f"{k}: {_fmt(v)}" for k, v in g.items()]
        if kd and tf > 0:
            lines.append(f"smooth_time: {_fmt(tf)}")
            g["smooth_time"] = tf
        else:
            tf_run = 1.0  # Klipper's default smooth_time
        text = "\n".join(lines)
        notes.append("Klipper divides these by 255 (PID_PARAM_BASE) for a 0..1 power, per second; "
                     "use the section of your heater ([heater_bed] for the bed)")
    elif fmt == "esphome":
        s = 1.0 / span
        g = {"kp": kp * s, "ki": ki * s, "kd": kd * s}
        n = max(1, round(1 + 2 * tf / period)) if kd else 1
        g["derivative_averaging_samples"] = n
        tf_run = n * period / 2
        body = [f"      kp: {_fmt(g['kp'])}", f"      ki: {_fmt(g['ki'])}", f"      kd: {_fmt(g['kd'])}"]
        if n > 1:
            body.append(f"      derivative_averaging_samples: {n}")
        target = f"    default_target_temperature: {_fmt(setpoint)}" if setpoint is not None else \
            "    default_target_temperature: 60°C"
        text = "\n".join(["climate:", "  - platform: pid", "    name: relaytune PID",
                          "    sensor: temperature_sensor", target, "    heat_output: heater_output",
                          "    control_parameters:", *body])
        notes.append(f"ESPHome's output is 0..1 for full heat; gains per second at the sensor's "
                     f"update_interval ({period:g} s assumed); min_integral/max_integral default -1..1")
    elif fmt == "arduino-pid":
        g = {"Kp": kp * (255.0 / span), "Ki": ki * (255.0 / span), "Kd": kd * (255.0 / span),
             "SampleTime_ms": round(period * 1000)}
        if abs(g["SampleTime_ms"] / 1000 - period) > 1e-9:
            raise InvalidParameterError(
                f"`sample_period` must be whole milliseconds for PID_v1's SetSampleTime; got {period!r} s.")
        tf_run = period / 2  # an unfiltered difference quotient
        text = "\n".join([
            f"double Kp = {_fmt(abs(g['Kp']))}, Ki = {_fmt(abs(g['Ki']))}, Kd = {_fmt(abs(g['Kd']))};",
            f"PID myPID(&Input, &Output, &Setpoint, Kp, Ki, Kd, {'REVERSE' if kp < 0 else 'DIRECT'});",
            f"myPID.SetSampleTime({g['SampleTime_ms']});",
            "myPID.SetOutputLimits(0, 255);",
        ])
        notes.append("PID_v1 takes per-second gains and scales them by SampleTime itself; its "
                     "derivative is unfiltered: filter a noisy Input, or lower Kd")
    else:
        g = {"kp": kp, "ki": ki, "kd": kd, "tf": tf}
        text = json.dumps({"form": "parallel", "C(s)": "kp + ki/s + kd s/(tf s + 1)",
                           "units": {"kp": "plant input per output unit", "ki": "per second",
                                     "kd": "seconds", "tf": "seconds"},
                           "gains": g, "output_range": [lo, hi],
                           "per_unit_output": {"kp": kp / span, "ki": ki / span, "kd": kd / span}},
                          indent=2, sort_keys=True)
        tf_run = tf
    delay = dt / 2 if dt else 0.0
    ms_run = _ms(model, kp, ki, kd, tf_run, delay)
    if math.isfinite(ms0) and math.isfinite(ms_run) and ms_run > 1.1 * ms0:
        notes.append(f"at a sample period of {dt:g} s the loop is less robust than designed: Ms "
                     f"{ms_run:.3g} instead of {ms0:.3g}; sample faster or retune with a lower "
                     "--ms-target")
    return ControllerExport(format=fmt, text=text, gains=g, sample_period=dt, output_range=(lo, hi),
                            ms_continuous=ms0, ms_as_run=ms_run, notes=tuple(notes))


def _fmt(x: float | None) -> str:
    """Four significant digits without trailing zeros (what a user pastes)."""
    if x is None:
        return ""
    return f"{x:.4g}"
