"""The registry of tuning rules and controller structures (one home for their names)."""

from __future__ import annotations

__all__ = ["CONTROLLERS", "RULES"]

CONTROLLERS: tuple[str, ...] = ("p", "pi", "pid")

#: every rule name -> one line on what it is
RULES: dict[str, str] = {
    "auto": "recommended: Ms-constrained IAE optimisation on the model, SIMC as fallback",
    "optimal": "least load IAE subject to Ms <= ms_target, by optimisation on the model",
    "simc": "Skogestad (2003) SIMC, tau_c = L",
    "simc-improved": "Grimholt & Skogestad (2018) improved SIMC",
    "amigo": "Åström & Hägglund (2004) AMIGO",
    "imc": "Rivera, Morari & Skogestad (1986) IMC-PID",
    "lambda": "lambda (Dahlin) tuning",
    "cohen-coon": "Cohen & Coon (1953)",
    "zn": "Ziegler & Nichols (1942) from the ultimate point",
    "tl": "Tyreus & Luyben (1992) from the ultimate point",
    "pessen": "Pessen integral rule from the ultimate point",
    "some-overshoot": "'some overshoot' rule from the ultimate point",
    "no-overshoot": "'no overshoot' rule from the ultimate point",
}
