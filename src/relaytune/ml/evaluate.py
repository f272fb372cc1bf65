"""Evaluation on held-out plants: leaderboard, closed-form comparison, the reference's tables and figures.

* :func:`split_by_plant`: held-out plants (no plant on both sides).
* :func:`make_leaderboard`: R² and MSE per target per model (reference Figs. 6.1-6.8),
  :func:`plot_leaderboard` draws the bars.
* :func:`compare_methods`: the same held-out rows through the closed forms
  (``df``, ``exact``, ``harmonic``, and ``fit`` on re-simulated experiments) and
  every learned model, median relative errors per ``T1/D`` bin and plant group.
* :func:`data_statistics` (Tables 5.3-5.4) and :func:`plot_scatter` (Figs. 5.3-5.8).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from itertools import pairwise
from typing import Any, NamedTuple, cast

import numpy as np
import pandas as pd

from relaytune._validation import check_choice, check_int
from relaytune.exceptions import InvalidDataError, RelayTuneError
from relaytune.ml.models import MODEL_LABELS, RelayModelRegressor

__all__ = [
    "RATIO_BINS",
    "PlantSplit",
    "compare_methods",
    "data_statistics",
    "format_markdown",
    "make_leaderboard",
    "plot_leaderboard",
    "plot_scatter",
    "split_by_plant",
]

#: bins of the lag-to-delay ratio T1/D of the reference FOPDT
RATIO_BINS = (0.0, 0.5, 2.0, 10.0, np.inf)
#: families whose structure the closed forms assume
STANDARD_FAMILIES = ("fopdt", "sopdt")


class PlantSplit(NamedTuple):
    """The rows of a data set split so that each plant is on one side only."""

    train: pd.DataFrame
    test: pd.DataFrame


def split_by_plant(
    df: pd.DataFrame, *, test_fraction: float = 0.2, rng: Any = 0
) -> PlantSplit:
    """Split rows into train and test so that every plant is on one side only.

    Examples
    --------
    >>> import pandas as pd
    >>> df = pd.DataFrame({"plant_id": [0, 0, 1, 1, 2, 2, 3, 3, 4, 4]})
    >>> tr, te = split_by_plant(df, test_fraction=0.4, rng=1)
    >>> set(tr.plant_id).isdisjoint(te.plant_id), len(te)
    (True, 4)
    """
    if "plant_id" not in df.columns:
        raise InvalidDataError(
            "`df` needs a plant_id column (from generate_dataset) to split by plant."
        )
    plants = np.unique(df.plant_id.to_numpy())
    gen = np.random.default_rng(rng)
    n_test = max(1, round(test_fraction * len(plants)))
    test_plants = gen.choice(plants, n_test, replace=False)
    mask = df.plant_id.isin(test_plants).to_numpy()
    return PlantSplit(df[~mask], df[mask])


def _targets(structure: str) -> list[str]:
    return [f"{structure}_T1", f"{structure}_D"]


def make_leaderboard(
    models: Mapping[str, RelayModelRegressor], test: pd.DataFrame, *, structure: str = "fopdt"
) -> pd.DataFrame:
    """R², MSE (s²) and RMS log error per target per model on held-out rows.

    Returns
    -------
    DataFrame
        Columns ``model``, ``target``, ``R2``, ``MSE``, ``rms_log_error``, ``n``.

    Examples
    --------
    >>> from relaytune.ml.dataset import generate_dataset
    >>> df = generate_dataset(40, families=("lags",), rng=5, n_jobs=1, progress=False)
    >>> tr, te = split_by_plant(df, rng=0)
    >>> est = RelayModelRegressor("dt", cv=0).fit(tr, tr[["fopdt_T1", "fopdt_D"]])
    >>> list(make_leaderboard({"dt": est}, te).columns)
    ['model', 'target', 'R2', 'MSE', 'rms_log_error', 'n']
    """
    from sklearn.metrics import mean_squared_error, r2_score

    cols = _targets(structure)
    truth = test[cols].to_numpy(dtype=np.float64)
    rows = []
    for name, est in models.items():
        pred = est.predict(test, check_domain=False)
        for j, target in enumerate(("T1", "D")):
            rows.append(
                {
                    "model": name,
                    "target": target,
                    "R2": float(r2_score(truth[:, j], pred[:, j])),
                    "MSE": float(mean_squared_error(truth[:, j], pred[:, j])),
                    "rms_log_error": float(np.sqrt(np.mean(np.log(pred[:, j] / truth[:, j]) ** 2))),
                    "n": len(truth),
                }
            )
    return pd.DataFrame(rows)


def plot_leaderboard(
    board: pd.DataFrame, *, metric: str = "R2", target: str = "D", ax: Any = None
) -> Any:
    """Bar plot of one metric for one target across models (reference Figs. 6.1-6.8)."""
    from relaytune._style import new_figure

    metric = check_choice("metric", metric, ("R2", "MSE", "rms_log_error"))
    sub = board[board.target == target]
    if ax is None:
        ax = new_figure((6.0, 3.5)).subplots()  # not registered with pyplot
    labels = [_label(m) for m in sub.model]
    ax.bar(labels, sub[metric].to_numpy(), color="tab:blue")
    ax.set_ylabel({"R2": "R² score", "MSE": "MSE (s²)", "rms_log_error": "RMS log error"}[metric])
    ax.set_title(f"{metric} for {'delay' if target == 'D' else 'time constant'} ({target})")
    ax.tick_params(axis="x", rotation=45)
    ax.figure.tight_layout()
    return ax


def _label(name: str) -> str:
    base, _, kind = name.partition("-")
    return MODEL_LABELS.get(base, base) + (f" ({kind})" if kind else "")


def _fit_row(row: dict[str, Any], structure: str) -> tuple[float, float]:
    """Re-simulate one dataset row and identify it with ``identify(method='fit')``."""
    from relaytune.identification import identify
    from relaytune.plants import parse_plant_spec
    from relaytune.relay import Relay, simulate_relay_experiment

    relay = Relay(amplitude=row["relay_height"], hysteresis=row["relay_hysteresis"],
                  bias=row["relay_bias"], switching=row["switching"])
    try:
        exp = simulate_relay_experiment(parse_plant_spec(row["plant"]), relay, dt=row["dt"],
                                        duration=row["duration"], noise_std=row["noise_std"],
                                        rng=int(row["seed"]))
        res = identify(exp.to_recording(), model=structure, method="fit", gain=float(row["K"]))
    except RelayTuneError:
        return np.nan, np.nan
    return float(res.parameters["T1"]), float(res.parameters["D"])


def _fit_estimates(rows: pd.DataFrame, structure: str, n_jobs: int = 1) -> np.ndarray:
    """``identify(method='fit')`` on re-simulated rows (slow: about a second per row)."""
    from joblib import Parallel, delayed

    records = cast("list[dict[str, Any]]", rows.to_dict("records"))  # column names are str
    if n_jobs == 1:
        out = [_fit_row(r, structure) for r in records]
    else:
        out = Parallel(n_jobs=n_jobs)(delayed(_fit_row)(r, structure) for r in records)
    return np.array(out, dtype=np.float64).reshape(len(records), 2)


def compare_methods(
    test: pd.DataFrame,
    models: Mapping[str, RelayModelRegressor],
    *,
    structure: str = "fopdt",
    fit_rows: int = 0,
    bins: Sequence[float] = RATIO_BINS,
    rng: Any = 0,
    n_jobs: int = 1,
) -> pd.DataFrame:
    """Median relative error (%) of ``T1`` and ``D`` per method, plant group and ``T1/D`` bin.

    Parameters
    ----------
    test : DataFrame
        Held-out rows (with the closed-form columns of the dataset).
    models : mapping
        Learned models by name.
    structure : {'fopdt', 'sopdt'}
    fit_rows : int
        Also run ``identify(method='fit')``, which needs the signals, on this
        many rows drawn from `test` (re-simulated from their spec and seed,
        about a second each), and then compare *every* method on those rows
        only, so that all columns are medians over the same experiments.
        0 (default) skips ``fit`` and uses every row.
    bins : sequence of float
        Edges of the reference ``T1/D`` bins.
    rng : int or Generator
        Seed of the ``fit_rows`` draw.
    n_jobs : int
        Processes for the ``fit`` re-simulations.

    Returns
    -------
    DataFrame
        Index ``method``; columns ``(group, bin, T1|D)`` with ``group`` in
        ``all``, `structure` (plants of the identified structure, where the
        closed forms are exact) and ``other`` (every family but FOPDT/SOPDT).
    """
    structure = check_choice("structure", structure, ("fopdt", "sopdt"))
    fit_rows = check_int("fit_rows", fit_rows, minimum=0)
    if fit_rows:
        pick = np.random.default_rng(rng).choice(len(test), min(fit_rows, len(test)), replace=False)
        test = test.iloc[np.sort(pick)]
    truth = test[_targets(structure)].to_numpy(dtype=np.float64)
    preds: dict[str, np.ndarray] = {}
    for method in ("df", "exact", "harmonic"):
        cols = [f"{structure}_{method}_T1", f"{structure}_{method}_D"]
        if all(c in test.columns for c in cols):
            preds[method] = test[cols].to_numpy(dtype=np.float64)
    if fit_rows:
        preds["fit"] = _fit_estimates(test, structure, n_jobs=n_jobs)
    for name, model in models.items():
        preds[name] = model.predict(test, check_domain=False)
    ratio = truth[:, 0] / truth[:, 1]
    labels = [f"{lo:g}-{hi:g}" for lo, hi in pairwise(bins)]
    which = np.digitize(ratio, bins[1:-1])
    fam = test.family.to_numpy() if "family" in test.columns else np.full(len(test), structure)
    groups = {
        "all": np.ones(len(test), bool),
        structure: fam == structure,
        "other": ~np.isin(fam, STANDARD_FAMILIES),
    }
    table = {}
    for method, p in preds.items():
        rel = np.abs(p / truth - 1.0) * 100.0
        row = {}
        for g, gmask in groups.items():
            for b, label in enumerate([*labels, "any"]):
                m = (
                    gmask
                    & (which == b if label != "any" else True)
                    & np.all(np.isfinite(rel), axis=1)
                )
                for j, t in enumerate(("T1", "D")):
                    row[(g, label, t)] = float(np.median(rel[m, j])) if m.any() else np.nan
        table[method] = row
    out = pd.DataFrame.from_dict(table, orient="index")
    out.columns = pd.MultiIndex.from_tuples([tuple(c) for c in out.columns], names=["group", "T1/D", "target"])
    out.index.name = "method"
    return out


def data_statistics(df: pd.DataFrame, *, structure: str = "fopdt") -> pd.DataFrame:
    """``describe()`` of ``H, A_p, T, T_1, D`` like the reference's Tables 5.3 (FOPDT) and 5.4 (SOPDT).

    Accepts a generated dataset or a table in the reference format.
    """
    if {"H", "A_p", "T", "T_1", "D"} <= set(df.columns):
        frame = df[["H", "A_p", "T", "T_1", "D"]]
    else:
        frame = pd.DataFrame(
            {
                "H": df.h,
                "A_p": df.A_p,
                "T": df["T"],
                "T_1": df[f"{structure}_T1"],
                "D": df[f"{structure}_D"],
            }
        )
    return frame.describe()


def plot_scatter(df: pd.DataFrame, *, structure: str = "fopdt", fig: Any = None) -> Any:
    """Inputs (H, A_p, T) against outputs (T_1, D): the reference's Figs. 5.3-5.8 on one figure."""
    from relaytune._style import new_figure

    if {"H", "A_p", "T", "T_1", "D"} <= set(df.columns):
        x = {"H": df.H, "A_p": df.A_p, "T": df["T"]}
        y = {"T_1": df.T_1, "D": df.D}
    else:
        x = {"H": df.h, "A_p": df.A_p, "T": df["T"]}
        y = {"T_1": df[f"{structure}_T1"], "D": df[f"{structure}_D"]}
    if fig is None:
        fig = new_figure((10.0, 6.0))  # not registered with pyplot
    axes = fig.subplots(2, 3)
    for i, (yn, yv) in enumerate(y.items()):
        for j, (xn, xv) in enumerate(x.items()):
            ax = axes[i, j]
            ax.scatter(xv, yv, s=4, alpha=0.5)
            ax.set_xlabel(xn)
            ax.set_ylabel(yn)
            if yv.min() > 0 and yv.max() / yv.min() > 100:
                ax.set_yscale("log")
    fig.tight_layout()
    return fig


def format_markdown(df: pd.DataFrame, *, digits: int = 4, index: bool = True) -> str:
    """A DataFrame as a GitHub Markdown table (no optional dependency).

    Examples
    --------
    >>> import pandas as pd
    >>> print(format_markdown(pd.DataFrame({"a": [1.23456]}), index=False))
    | a |
    |---|
    | 1.235 |
    """
    frame = df.reset_index() if index else df

    def cell(v: Any) -> str:
        if isinstance(v, float | np.floating):
            return f"{v:.{digits}g}"
        return str(v)

    head = [" / ".join(map(str, c)) if isinstance(c, tuple) else str(c) for c in frame.columns]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += [
        "| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(index=False)
    ]
    return "\n".join(lines)
