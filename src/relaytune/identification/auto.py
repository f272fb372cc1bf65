"""Method selection for ``method='auto'``: the most accurate method the data allow, and why."""

from __future__ import annotations

__all__ = ["choose_method"]

_REASONS = {
    "df": "describing-function balance (reference eqs. 3.5-3.6 for FOPDT; consistent forms otherwise).",
    "df-thesis": "the reference's SOPDT eqs. 3.12-3.13 exactly as printed.",
    "exact": "exact limit-cycle relations of the relay loop (no describing-function approximation).",
    "harmonic": "least-squares fit of the model to G(jkw) = Y_k/U_k measured over whole periods.",
    "fit": "least-squares fit of the simulated model response to the whole recorded waveform.",
}


def choose_method(
    method: str,
    *,
    structure: str,
    have_wave: bool,
    gain_known: bool,
    at_rest: bool,
    symmetric: bool,
    pid: bool,
) -> tuple[str, str]:
    """Resolve `method` ('auto' or a named method) to ``(method, reason)``.

    Rules for ``auto``:

    * recorded ``u`` and ``y`` with a known gain (given or from a biased relay), or an
      integrating plant (its gain is identifiable at the oscillation frequency):
      ``harmonic`` -- exact for any LTI plant, unbiased by noise, hysteresis,
      chattering and sampling, and the most noise-robust estimator we measured;
    * recorded waveform, gain unknown, symmetric relay, record starting at rest:
      ``fit`` -- the start-up transient carries the static gain, which the
      oscillation alone determines poorly for lag-dominant plants;
    * only the limit cycle's numbers (no waveform): ``exact``.

    Examples
    --------
    >>> from relaytune.identification.auto import choose_method
    >>> choose_method("auto", structure="fopdt", have_wave=True, gain_known=True, at_rest=True,
    ...               symmetric=True, pid=False)[0]
    'harmonic'
    """
    if method != "auto":
        return method, _REASONS[method]
    if have_wave and (gain_known or structure in ("ipdt", "ifopdt") or pid):
        why = ("the plant input u was recorded" + (" (online scheme: u includes the PID output)" if pid else "")
               + " and K is " + ("known" if gain_known else "identifiable at w") + ", so the harmonic "
               "estimate is exact and the most robust to noise")
        return "harmonic", f"auto chose 'harmonic': {why}. Method: {_REASONS['harmonic']}"
    if have_wave and at_rest:
        return "fit", ("auto chose 'fit': K is unknown and the record starts at rest, so the start-up "
                       "transient identifies K together with the lags. Method: " + _REASONS["fit"])
    if have_wave:
        return "harmonic", ("auto chose 'harmonic' with K fitted from the 3rd harmonic: K is unknown "
                            "and the record does not start at rest (K is poorly determined for "
                            "lag-dominant plants; see the uncertainty). Method: " + _REASONS["harmonic"])
    return "exact", ("auto chose 'exact': no plant input u was recorded, so only the limit cycle's "
                     "amplitude and period (and relay settings) are available. Method: " + _REASONS["exact"])
