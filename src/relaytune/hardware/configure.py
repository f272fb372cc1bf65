"""A run in the board's numbers: process units, seconds -> codes, 1/256 codes and samples.

:func:`plan_configuration` turns a :class:`~relaytune.hardware.RigConfig` into the fields of a
CONFIGURE message (docs/protocol.md) for one board, checking everything the board would refuse
(and more: the link's capacity), and returns the run as it will really be made (levels and
limits after rounding to codes) for the sidecar.
"""

from __future__ import annotations

import math

from relaytune.exceptions import HardwareError, InvalidParameterError
from relaytune.hardware.backend import RigConfig, RigSetup, ceil_samples
from relaytune.hardware.protocol import (
    FLAG_REVERSE,
    FLAG_SETPOINT_FROM_FIRST,
    MAX_BATCH,
    MODES,
    HelloAck,
)

__all__ = ["plan_configuration"]


def plan_configuration(c: RigConfig, info: HelloAck, *, ycal: tuple[float, float],
                       ocal: tuple[float, float], uacal: tuple[float, float],
                       baudrate: int) -> tuple[dict[str, int], RigSetup]:
    """CONFIGURE fields and the realised run of `c` on the board `info`.

    `ycal`, `ocal`, `uacal` are ``(offset, scale)`` of y, the output and the u ADC in process
    units per code (the board's calibration times the user's).

    Raises
    ------
    InvalidParameterError
        For a value the board cannot make (a level outside its output range, a period it
        cannot sample at, a stream too fast for the link).
    HardwareError
        For a mode the board does not support.
    """
    mode = c.mode
    if mode != "relay" and {"online": "pid", "logger": "logger", "host": "host"}[mode] not in info.features:
        raise HardwareError(f"the board {info.board!r} does not support mode {mode!r}.")
    period = c.sample_period
    period_us = round(period * 1e6)
    if abs(period_us * 1e-6 - period) > 1e-9 * max(period, 1e-6) + 5e-10:
        raise InvalidParameterError(
            f"`sample_period` must be a whole number of microseconds; got {period!r} s.")
    lo_p, hi_p = info.min_period_us * 1e-6, info.max_period_us * 1e-6
    if not lo_p <= period <= hi_p:
        raise InvalidParameterError(
            f"`sample_period` must lie in {lo_p:g}..{hi_p:g} s for the board {info.board!r}; "
            f"got {period:g} s.")
    spf = max(1, min(MAX_BATCH, round(0.01 / period)))
    bytes_per_s = (10 + 4 * spf) / spf / period + 60  # samples plus events and replies
    if bytes_per_s * 10 > 0.8 * baudrate:
        raise InvalidParameterError(
            f"`sample_period` {period:g} s streams ~{bytes_per_s * 10:.0f} baud, more than "
            f"80 % of the link's {baudrate}; sample slower.")
    ya, yb = ycal
    oa, ob = ocal
    ua, ub = uacal if mode == "logger" else (oa, ob)
    out_codes = (0, info.out_max)
    out_units = sorted((oa + ob * out_codes[0], oa + ob * out_codes[1]))
    lim = c.limits

    def out_code(v: float, what: str) -> int:
        q = round((v - oa) / ob)
        if not 0 <= q <= info.out_max:
            raise InvalidParameterError(
                f"{what} {v:g} lies outside the board's output range "
                f"{out_units[0]:g}..{out_units[1]:g} (check --relay-height, --bias, "
                "--output-limits, --safe-output and --u-calibration).")
        return int(q)

    o_lo, o_hi = lim.output if lim.output is not None else out_units
    omin, omax = sorted((out_code(o_lo, "the output bound"), out_code(o_hi, "the output bound")))
    safe_units = lim.safe_output if lim.safe_output is not None else oa + ob * info.safe_default
    safe = out_code(safe_units, "`safe_output`")
    if mode in ("relay", "online"):
        hi_c = out_code(c.relay.high, "the relay's high level")
        lo_c = out_code(c.relay.low, "the relay's low level")
        if not (omin <= hi_c <= omax and omin <= lo_c <= omax):
            raise InvalidParameterError(
                f"the relay levels {c.relay.low:g} and {c.relay.high:g} must lie within the "
                f"output bounds {o_lo:g}..{o_hi:g} (--output-limits).")
        high, low = oa + ob * hi_c, oa + ob * lo_c
        if ob < 0:
            hi_c, lo_c = lo_c, hi_c  # more input is a lower code: "on" is the low code
    else:
        hi_c = lo_c = 0
        high = low = math.nan
    reverse = c.reverse ^ (yb < 0) ^ (ob < 0 and mode in ("relay", "online"))
    flags = (FLAG_REVERSE if reverse else 0)
    if c.setpoint is None:
        flags |= FLAG_SETPOINT_FROM_FIRST
        sp_q8 = 0
    else:
        sp_q8 = round((c.setpoint - ya) / yb * 256)
    hyst_q8 = round(c.relay.hysteresis / abs(yb) * 256)
    if lim.process_value is not None:
        codes = sorted(((lim.process_value[0] - ya) / yb, (lim.process_value[1] - ya) / yb))
        pv_min, pv_max = max(0, math.ceil(codes[0] - 1e-9)), min(info.y_max, math.floor(codes[1] + 1e-9))
        if pv_min > pv_max:
            raise InvalidParameterError(
                f"`process_value` limits {lim.process_value} lie outside the sensor's range "
                f"{sorted((ya, ya + yb * info.y_max))} (check --pv-limits and --y-calibration).")
    else:
        pv_min, pv_max = 0, info.y_max
    cap32 = 2**32 - 1
    watch = ceil_samples(lim.watch[0] if lim.watch else None, period, cap=cap32)
    watch_delta = min(math.ceil(lim.watch[1] / abs(yb)), 65535) if lim.watch else 0
    u_thr = c.u_threshold if c.u_threshold is not None else (out_units[0] + out_units[1]) / 2
    u_mid = min(max(round((u_thr - ua) / ub), 0), 65535)
    wire = {
        "mode": MODES[mode], "flags": flags, "period_us": period_us, "setpoint_q8": sp_q8,
        "hysteresis_q8": hyst_q8, "out_high": hi_c, "out_low": lo_c, "out_min": omin,
        "out_max": omax, "safe": safe, "pv_min": pv_min, "pv_max": pv_max,
        "max_samples": ceil_samples(lim.max_time, period, cap=cap32),
        "rest": ceil_samples(c.rest, period, cap=cap32),
        "host_timeout": ceil_samples(lim.watchdog, period, cap=cap32), "watch": watch,
        "watch_delta": watch_delta,
        "cycle_timeout": ceil_samples(lim.cycle_timeout, period, cap=cap32),
        "saturation": ceil_samples(lim.saturation, period, cap=65535), "u_mid": u_mid,
        "samples_per_frame": spf, "frozen": ceil_samples(lim.frozen, period, cap=65535),
    }
    applied = {
        **lim.to_dict(), "output": sorted((oa + ob * omin, oa + ob * omax)),
        "safe_output": oa + ob * safe,
        "process_value": None if lim.process_value is None else sorted(
            (ya + yb * pv_min, ya + yb * pv_max)),
        "watch": None if not lim.watch else [watch * period, watch_delta * abs(yb)],
    }
    out_lo, out_hi = sorted((oa + ob * omin, oa + ob * omax))  # a negative scale swaps the ends
    setup = RigSetup(
        config=c, high=high, low=low, hysteresis=hyst_q8 / 256 * abs(yb),
        setpoint=None if c.setpoint is None else ya + yb * sp_q8 / 256, safe_output=oa + ob * safe,
        output=(out_lo, out_hi),
        switching="exact" if mode == "logger" else "sample", limits=applied,
        wire=dict(wire), u_threshold=ua + ub * u_mid,
    )
    return wire, setup
