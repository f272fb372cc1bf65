"""Tuning rules from the ultimate point (Ku, Pu): Ziegler–Nichols and its successors.

All rules give the ideal (ISA) form ``kc (1 + 1/(ti s) + td s)`` as multiples of the
ultimate gain ``Ku`` and period ``Pu`` (table in ``docs/identification.md``
§1.9):

==================  ===========  ============  ===========  ===========================
rule                controller   kc / Ku       ti / Pu      td / Pu
==================  ===========  ============  ===========  ===========================
``zn``              P            0.5           --           --
``zn``              PI           0.45          1/1.2        --
``zn``              PID          0.6           0.5          0.125
``tl``              PI           1/3.2         2.2          --
``tl``              PID          1/2.2         2.2          1/6.3
``pessen``          PID          0.7           0.4          0.15
``some-overshoot``  PID          0.33          0.5          0.33
``no-overshoot``    PID          0.2           0.5          0.33
==================  ===========  ============  ===========  ===========================

Sources: Ziegler & Nichols, Trans. ASME 64 (1942) 759; Tyreus & Luyben, Ind. Eng. Chem.
Res. 31 (1992) 2625; Pessen integral and some/no-overshoot as tabulated by McCormack &
Godfrey, IEEE TCST 6(1) (1998), and in the osPID/Arduino PID AutoTune libraries.
"""

from __future__ import annotations

from relaytune._validation import check_choice, check_positive
from relaytune.tuning._gains import INF, RuleGains, undefined_controller

__all__ = ["ULTIMATE_RULES", "ultimate_rule_gains"]

#: rule -> controller -> (kc/Ku, ti/Pu, td/Pu)
ULTIMATE_RULES: dict[str, dict[str, tuple[float, float, float]]] = {
    "zn": {"p": (0.5, INF, 0.0), "pi": (0.45, 1.0 / 1.2, 0.0), "pid": (0.6, 0.5, 0.125)},
    "tl": {"pi": (1.0 / 3.2, 2.2, 0.0), "pid": (1.0 / 2.2, 2.2, 1.0 / 6.3)},
    "pessen": {"pid": (0.7, 0.4, 0.15)},
    "some-overshoot": {"pid": (0.33, 0.5, 0.33)},
    "no-overshoot": {"pid": (0.2, 0.5, 0.33)},
}

_SOURCES = {
    "zn": "Ziegler & Nichols (1942), ultimate-sensitivity method",
    "tl": "Tyreus & Luyben (1992)",
    "pessen": "Pessen integral rule (McCormack & Godfrey 1998)",
    "some-overshoot": "'some overshoot' rule (McCormack & Godfrey 1998)",
    "no-overshoot": "'no overshoot' rule (McCormack & Godfrey 1998)",
}


def ultimate_rule_gains(rule: str, ultimate_gain: float, ultimate_period: float,
                        controller: str = "pid") -> RuleGains:
    """Ideal-form gains of an ultimate-point rule (private record; see :func:`tune_from_ultimate`)."""
    rule = check_choice("rule", rule, ULTIMATE_RULES)
    ku = check_positive("ultimate_gain", ultimate_gain)
    pu = check_positive("ultimate_period", ultimate_period, unit="seconds")
    table = ULTIMATE_RULES[rule]
    if controller not in table:
        raise undefined_controller(rule, controller, table)
    a, b, c = table[controller]
    return RuleGains(
        kc=a * ku, ti=b * pu, td=c * pu, form="ideal", source=_SOURCES[rule],
        parameters={"ultimate_gain": ku, "ultimate_period": pu},
    )
