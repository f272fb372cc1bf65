"""The reference document's Examples 1-4 (Section 6.1-6.4) through the ML path, beside its numbers."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["THESIS_EXAMPLES", "run_thesis_examples"]

#: example -> (plant spec, structure, relay h, printed A, printed T, printed DF (T1, D), printed ML (T1, D))
THESIS_EXAMPLES = {
    1: (
        "lags:K=1,T=0.1x3+0.001x5,D=0",
        "fopdt",
        7.0,
        0.162,
        2.1564,
        (18.879, 1.017),
        (18.2042, 1.2101),
    ),
    2: (
        "lags:K=1,T=0.1x3+0.001x5,D=0",
        "sopdt",
        7.0,
        0.162,
        2.1564,
        (0.9025, 0.8925),
        (1.0069, 0.8221),
    ),
    3: (
        "lags:K=1,T=0.1x5+0.001x3,D=0",
        "fopdt",
        11.0,
        0.5135,
        2.9002,
        (12.5818, 1.4134),
        (13.5152, 2.1965),
    ),
    4: (
        "lags:K=1,T=0.1x5+0.001x3,D=0",
        "sopdt",
        11.0,
        0.5135,
        2.9002,
        (1.3705, 1.0944),
        (1.3344, 1.1739),
    ),
}


def run_thesis_examples(*, model_dir: str | Path | None = None) -> pd.DataFrame:
    """Run Examples 1-4: simulate the stated plant under the stated relay, identify with ML and closed forms.

    The printed ``(A, T)`` of the reference document do not belong to the
    stated plants (``1/((0.1s+1)^3 (0.001s+1)^5)`` oscillates at T = 0.39 s
    under any ideal relay, not 2.16 s), so the printed values are also fed to
    the describing-function formula to show which numbers they produce.

    Returns
    -------
    DataFrame
        One row per (example, source): ``thesis DF``, ``thesis ML`` (printed),
        ``df on printed A,T`` (relaytune's eqs. 3.5-3.6 / double-pole DF on the
        printed values), ``simulated A,T``, ``relaytune df``, ``relaytune harmonic``,
        ``relaytune ML`` (default or `model_dir` model) and ``reference model``
        (the label definition), with columns ``T1``, ``D``, ``A``, ``T``.

    Examples
    --------
    >>> table = run_thesis_examples()
    >>> sorted(set(table.example))
    [1, 2, 3, 4]
    """
    from relaytune.identification import identify
    from relaytune.ml.api import identify_ml
    from relaytune.ml.features import closed_form_estimates
    from relaytune.ml.reference import reference_model
    from relaytune.plants import parse_plant_spec
    from relaytune.relay import Relay, simulate_relay_experiment

    rows = []
    for ex, (spec, structure, h, a_p, t_p, df_p, ml_p) in THESIS_EXAMPLES.items():
        plant = parse_plant_spec(spec)
        period = 2 * np.pi / plant.phase_crossover()
        exp = simulate_relay_experiment(
            plant, Relay(h), dt=period / 400, duration=25 * period, rng=0
        )
        rec = exp.to_recording()
        ml = identify_ml(rec, model=structure, model_dir=model_dir, gain=1.0)
        dfm = identify(rec, model=structure, method="df", gain=1.0)
        har = identify(rec, model=structure, method="harmonic", gain=1.0)
        ref = reference_model(plant, structure, double_pole=True)
        printed = closed_form_estimates(h, a_p, t_p, gain=1.0)
        lc = ml.limit_cycle

        base = {"example": ex, "structure": structure, "plant": spec, "h": h}

        def row(
            source: str,
            t1: float,
            d: float,
            a: float = np.nan,
            t: float = np.nan,
            base: dict[str, Any] = base,
        ) -> None:
            rows.append({**base, "source": source, "T1": t1, "D": d, "A": a, "T": t})

        row("thesis DF (printed)", *df_p, a_p, t_p)
        row("thesis ML (printed)", *ml_p, a_p, t_p)
        row(
            "df on printed A,T",
            printed[f"{structure}_df_T1"],
            printed[f"{structure}_df_D"],
            a_p,
            t_p,
        )
        row("relaytune df", dfm.parameters["T1"], dfm.parameters["D"], lc.amplitude, lc.period)
        row(
            "relaytune harmonic", har.parameters["T1"], har.parameters["D"], lc.amplitude, lc.period
        )
        row("relaytune ML", ml.parameters["T1"], ml.parameters["D"], lc.amplitude, lc.period)
        row("reference model", ref.time_constant, ref.dead_time)
    return pd.DataFrame(rows)
