"""Hardware-like datasets: component sweeps of the relay rig, like the reference's 196 runs.

The reference (Section 5.1.1) collected its data set by changing the
*process-model* resistors and capacitors (stages 1-5) of its rig at relay
heights (``±Vsat``) from 6 to 12 V, and tabulated ``H, A_p, T`` with the
describing-function FOPDT labels ``T_1, D`` (eqs. 3.5-3.6, ``K = 1``; Table
5.1) and the SOPDT labels of eqs. 3.12-3.13 (Table 5.2). It does not say
which values were used; the default sweep here draws standard E12 parts
(1 kΩ-100 kΩ, 1 µF-100 µF) for R1..R5 and C1..C5, keeps the delay stages at
10 kΩ / 10 µF, and draws ``Vsat`` on a 0.5 V grid.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

import numpy as np
import pandas as pd

from relaytune._validation import as_rng, check_choice, check_int, check_positive
from relaytune.exceptions import IdentificationError, InvalidParameterError, RelayTuneError
from relaytune.identification import df_fopdt, df_thesis_sopdt
from relaytune.signals import Recording, measure_limit_cycle
from relaytune.spice.netlist import N_PROCESS, N_STAGES, CircuitParameters
from relaytune.spice.run import run_spice

__all__ = [
    "E12",
    "THESIS_TABLE_STATISTICS",
    "compare_table_statistics",
    "run_spice_batch",
    "spice_table",
    "sweep_circuits",
    "thesis_labels",
]

#: the E12 preferred-number series (one decade)
E12 = (1.0, 1.2, 1.5, 1.8, 2.2, 2.7, 3.3, 3.9, 4.7, 5.6, 6.8, 8.2)
_STATS = ("count", "mean", "std", "min", "25%", "50%", "75%", "max")
_COMMON = {  # H, A_p, T: identical in both printed tables
    "H": (196, 8.936224, 2.221056, 6.0, 6.75, 8.5, 10.125, 12.0),
    "A_p": (196, 0.268494, 0.161311, 0.047, 0.1215, 0.2295, 0.3925, 0.616),
    "T": (196, 6.056677, 6.097992, 0.45896, 1.9693, 3.5514, 7.7925, 23.6568),
}
#: the reference's printed Tables 5.3 (FOPDT labels) and 5.4 (SOPDT labels), rows as in _STATS
THESIS_TABLE_STATISTICS: dict[str, dict[str, tuple[float, ...]]] = {
    "5.3": {**_COMMON,
            "T_1": (196, 61.837044, 70.916846, 2.228819, 10.336777, 35.762119, 73.763197,
                    298.013355),
            "D": (196, 1.531448, 1.538799, 0.11713, 0.502197, 0.897597, 1.977233, 5.979381)},
    "5.4": {**_COMMON,
            "D": (196, 2.519363, 2.577443, 0.176311, 0.760828, 1.401115, 3.104687, 9.838772),
            "T_1": (196, 2.522897, 2.486277, 0.211973, 0.892959, 1.46992, 3.356139, 9.837909)},
}
#: our column holding each printed table's label
_OUR_COLUMN = {"5.3": {"T_1": "T_1", "D": "D"}, "5.4": {"T_1": "T_1_sopdt", "D": "D_sopdt"}}


def _series_values(lo: float, hi: float, series: str | None) -> np.ndarray | None:
    if series is None:
        return None
    decades = range(math.floor(math.log10(lo)) - 1, math.ceil(math.log10(hi)) + 1)
    vals = np.array([round(m * 10.0**k, 15) for k in decades for m in E12])
    vals = vals[(vals >= lo * (1 - 1e-9)) & (vals <= hi * (1 + 1e-9))]
    if vals.size == 0:
        raise InvalidParameterError(
            f"no E12 value lies in the range [{lo:g}, {hi:g}]; widen it or pass `series=None`."
        )
    return vals


def _check_range(name: str, rng_: Any, unit: str) -> tuple[float, float]:
    try:
        lo, hi = rng_
    except (TypeError, ValueError):
        raise InvalidParameterError(f"`{name}` must be a (low, high) pair in {unit}; got {rng_!r}.") from None
    lo = check_positive(f"{name}[0]", lo, unit=unit)
    hi = check_positive(f"{name}[1]", hi, unit=unit)
    if hi < lo:
        raise InvalidParameterError(f"`{name}` must have low <= high; got ({lo:g}, {hi:g}).")
    return lo, hi


def sweep_circuits(n: int, *, rng: Any, vsat_range: tuple[float, float] = (6.0, 12.0),
                   r_range: tuple[float, float] = (1e3, 100e3),
                   c_range: tuple[float, float] = (1e-6, 100e-6), vary: str = "process",
                   series: str | None = "E12", vsat_step: float | None = 0.5,
                   base: CircuitParameters | None = None) -> list[CircuitParameters]:
    """Draw `n` rigs like the reference's data set (Section 5.1.1).

    Parameters
    ----------
    n : int
        Number of circuits (the reference has 196).
    rng : None, int or numpy Generator
        Source of randomness (required, so every sweep is reproducible).
    vsat_range : (float, float)
        Relay heights in volts (reference: 6-12 V), drawn uniformly on a
        `vsat_step` grid (or continuously when `vsat_step` is None).
    r_range, c_range : (float, float)
        Component ranges (ohms, farads), drawn log-uniformly from the E12
        values inside them (or continuously when `series` is None).
    vary : {'process', 'all'}
        Which stages change: the five process stages (as in the reference; the
        delay stages keep `base`'s values) or all eight.
    series : {'E12'} or None
        Preferred-number series of the parts.
    vsat_step : float or None
        Grid of the relay heights in volts.
    base : CircuitParameters, optional
        Template for everything not swept (op-amp models, noise, delay stages);
        default the ideal rig.

    Returns
    -------
    list of CircuitParameters

    Examples
    --------
    >>> from relaytune.spice import sweep_circuits
    >>> rigs = sweep_circuits(3, rng=1)
    >>> [r.resistances[5] for r in rigs], all(6 <= r.vsat <= 12 for r in rigs)
    ([10000.0, 10000.0, 10000.0], True)
    """
    n = check_int("n", n, minimum=1)
    gen = as_rng(rng)
    vlo, vhi = _check_range("vsat_range", vsat_range, "V")
    rlo, rhi = _check_range("r_range", r_range, "ohms")
    clo, chi = _check_range("c_range", c_range, "farads")
    vary = check_choice("vary", vary, ("process", "all"))
    if series is not None:
        check_choice("series", series, ("E12",))
    base = base if base is not None else CircuitParameters()
    if not isinstance(base, CircuitParameters):
        raise InvalidParameterError(f"`base` must be a CircuitParameters; got {type(base).__name__}.")
    k = N_PROCESS if vary == "process" else N_STAGES
    r_vals, c_vals = _series_values(rlo, rhi, series), _series_values(clo, chi, series)

    def draw(values: np.ndarray | None, lo: float, hi: float) -> np.ndarray:
        if values is not None:
            return gen.choice(values, size=k)
        return np.exp(gen.uniform(math.log(lo), math.log(hi), size=k))

    if vsat_step is not None:
        step = check_positive("vsat_step", vsat_step, unit="V")
        grid = vlo + step * np.arange(int(math.floor((vhi - vlo) / step + 1e-9)) + 1)
    out: list[CircuitParameters] = []
    for _ in range(n):
        vsat = float(gen.choice(grid)) if vsat_step is not None else float(gen.uniform(vlo, vhi))
        r = list(base.resistances)
        c = list(base.capacitances)
        r[:k] = draw(r_vals, rlo, rhi).tolist()
        c[:k] = draw(c_vals, clo, chi).tolist()
        changes: dict[str, Any] = {"vsat": vsat, "resistances": r, "capacitances": c}
        if base.buffer_rail is not None:
            changes["buffer_rail"] = vsat
        out.append(base.replace(**changes))
    return out


def _run_one(job: tuple[CircuitParameters, Any, float | None, float | None, str | None,
                        str]) -> dict[str, Any] | str:
    """Worker: one run, returned as plain arrays + dict (a Recording's mappingproxy does not pickle)."""
    params, seed, duration, step, executable, on_error = job
    try:
        rec = run_spice(params, duration=duration, step=step, rng=seed, executable=executable)
    except RelayTuneError as err:
        if on_error == "raise":
            raise
        return f"{type(err).__name__}: {err}"
    return {"t": rec.t, "u": rec.u, "y": rec.y, "y_true": rec.y_true,
            "metadata": dict(rec.metadata)}


def run_spice_batch(params_list: Sequence[CircuitParameters], *, n_jobs: int | None = None,
                    progress: bool = True, rng: Any = None, duration: float | None = None,
                    step: float | None = None, executable: str | None = None,
                    on_error: str = "raise") -> list[Recording]:
    """Run many rigs in ngspice, in parallel worker processes, with a progress bar.

    Parameters
    ----------
    params_list : sequence of CircuitParameters
    n_jobs : int, optional
        Worker processes; default all cores. 1 runs in this process.
    progress : bool
        Show a tqdm progress bar (on stderr).
    rng : None, int or numpy Generator
        Seed of the measurement noise; each run gets its own spawned stream, so
        results do not depend on `n_jobs`.
    duration, step : float, optional
        Passed to :func:`run_spice` (default: per circuit).
    executable : str, optional
        ngspice binary.
    on_error : {'raise', 'skip'}
        'skip' leaves out runs that fail (e.g. a rig that does not oscillate);
        compare the length of the result with `params_list`.

    Returns
    -------
    list of Recording
        In the order of `params_list` (without the skipped ones).

    Examples
    --------
    >>> from relaytune.spice import run_spice_batch, sweep_circuits
    >>> recs = run_spice_batch(sweep_circuits(2, rng=0), n_jobs=2)  # doctest: +SKIP
    >>> len(recs)  # doctest: +SKIP
    2
    """
    items = list(params_list)
    for i, p in enumerate(items):
        if not isinstance(p, CircuitParameters):
            raise InvalidParameterError(
                f"`params_list[{i}]` must be a CircuitParameters; got {type(p).__name__}."
            )
    on_error = check_choice("on_error", on_error, ("raise", "skip"))
    workers = (os.cpu_count() or 1) if n_jobs is None else check_int("n_jobs", n_jobs, minimum=1)
    seeds = np.random.SeedSequence(as_rng(rng).integers(2**63)).spawn(len(items))
    jobs = [(p, s, duration, step, executable, on_error) for p, s in zip(items, seeds, strict=True)]
    from tqdm.auto import tqdm

    bar = tqdm(total=len(jobs), desc="ngspice", unit="run", disable=not progress)
    results: list[dict[str, Any] | str | None] = [None] * len(jobs)
    try:
        if workers == 1 or len(jobs) == 1:
            for i, job in enumerate(jobs):
                results[i] = _run_one(job)
                bar.update()
        else:
            with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
                futures = {pool.submit(_run_one, job): i for i, job in enumerate(jobs)}
                for fut in as_completed(futures):
                    results[futures[fut]] = fut.result()
                    bar.update()
    finally:
        bar.close()
    return [Recording(**r) for r in results if isinstance(r, dict)]


def thesis_labels(h: float, a: float, period: float) -> dict[str, float]:
    """The reference's labels for one limit cycle (relay height `h`, amplitude `a`, `period`).

    ``T_1, D``: describing-function FOPDT, eqs. 3.5-3.6 with ``K = 1`` (Table
    5.1); ``T_1_sopdt, D_sopdt``: eqs. 3.12-3.13 exactly as printed (Table 5.2;
    not a valid inversion, see :func:`relaytune.identification.df_thesis_sopdt`).
    NaN where a formula has no solution. Computed with the true pi (the
    reference used 3.1415, a 3e-5 relative difference).

    Examples
    --------
    >>> from relaytune.spice import thesis_labels
    >>> {k: round(v, 2) for k, v in thesis_labels(6.0, 0.0655, 2.5988).items()}  # Tables 5.1/5.2 row 0
    {'T_1': 48.24, 'D': 0.65, 'T_1_sopdt': 1.0, 'D_sopdt': 1.15}
    """
    out: dict[str, float] = {}
    for names, fn in ((("T_1", "D"), df_fopdt), (("T_1_sopdt", "D_sopdt"), df_thesis_sopdt)):
        values: tuple[float, float]
        try:
            values = fn(h, a, period)
        except IdentificationError:
            values = (math.nan, math.nan)
        out.update(zip(names, (float(v) for v in values), strict=True))
    return out


def spice_table(recordings: Sequence[Recording]) -> pd.DataFrame:
    """The reference's table columns for ngspice runs, plus the true circuit.

    Columns: ``H`` (relay height = Vsat), ``A_p`` (peak amplitude: median
    (max-min)/2 of the measured y over the settled cycles), ``T`` (period;
    both from :func:`relaytune.signals.measure_limit_cycle`), the FOPDT DF labels ``T_1, D``
    (eqs. 3.5-3.6, K = 1; Table 5.1), the SOPDT labels as printed ``T_1_sopdt,
    D_sopdt`` (eqs. 3.12-3.13; Table 5.2), ``vsat``, ``R1..R8`` (ohms),
    ``C1..C8`` (farads), ``hysteresis`` (V), ``comparator_gain``, ``slew_rate``
    (V/µs), ``plant`` (spec of the true eq. 4.3 transfer function), ``source``.

    Examples
    --------
    >>> from relaytune.spice import run_spice, spice_table, CircuitParameters
    >>> df = spice_table([run_spice(CircuitParameters(vsat=6.0))])  # doctest: +SKIP
    >>> round(df.loc[0, "T"], 3), round(df.loc[0, "A_p"] / 6.0, 3)  # doctest: +SKIP
    (1.511, 0.68)
    """
    rows = []
    for i, rec in enumerate(recordings):
        if not isinstance(rec, Recording) or "circuit" not in rec.metadata:
            raise InvalidParameterError(
                f"`recordings[{i}]` must be a Recording from run_spice (metadata 'circuit'); "
                f"got {type(rec).__name__}."
            )
        params = CircuitParameters.from_dict(dict(rec.metadata["circuit"]))
        lc = measure_limit_cycle(rec, relay_height=params.vsat,
                                 hysteresis=params.hysteresis if params.hysteresis > 0 else None)
        row: dict[str, Any] = {"H": params.vsat, "A_p": lc.amplitude, "T": lc.period}
        row.update(thesis_labels(row["H"], row["A_p"], row["T"]))
        row["vsat"] = params.vsat
        row.update({f"R{k + 1}": v for k, v in enumerate(params.resistances)})
        row.update({f"C{k + 1}": v for k, v in enumerate(params.capacitances)})
        row.update(hysteresis=params.hysteresis, comparator_gain=params.comparator_gain,
                   slew_rate=params.slew_rate, plant=params.plant.spec,
                   source=str(rec.metadata.get("source", "ngspice")))
        rows.append(row)
    return pd.DataFrame(rows)


def compare_table_statistics(df: pd.DataFrame, *, table: str = "5.3") -> pd.DataFrame:
    """Our table statistics next to the reference's printed Table 5.3 or 5.4.

    Parameters
    ----------
    df : DataFrame
        From :func:`spice_table` (or any frame with the columns H, A_p, T, T_1,
        D and, for Table 5.4, T_1_sopdt, D_sopdt).
    table : {'5.3', '5.4'}
        5.3: FOPDT labels (eqs. 3.5-3.6); 5.4: SOPDT labels (eqs. 3.12-3.13).

    Returns
    -------
    DataFrame
        Index: count, mean, std, min, 25%, 50%, 75%, max (pandas ``describe``);
        columns: MultiIndex ``(column, 'printed' | 'ours' | 'ratio')`` with
        ratio = ours/printed.

    Examples
    --------
    >>> import pandas as pd
    >>> from relaytune.spice import compare_table_statistics
    >>> df = pd.DataFrame({"H": [6.0, 12.0], "A_p": [0.1, 0.2], "T": [1.0, 2.0],
    ...                    "T_1": [1.0, 2.0], "D": [0.1, 0.2]})
    >>> float(compare_table_statistics(df).loc["max", ("H", "printed")])
    12.0
    """
    table = check_choice("table", table, tuple(THESIS_TABLE_STATISTICS))
    printed = THESIS_TABLE_STATISTICS[table]
    names = {k: _OUR_COLUMN[table].get(k, k) for k in printed}
    missing = [v for v in names.values() if v not in getattr(df, "columns", ())]
    if missing:
        raise InvalidParameterError(
            f"`df` lacks column(s) {', '.join(missing)} for Table {table}; build it with spice_table."
        )
    cols = {}
    for key, ours_name in names.items():
        ours = df[ours_name].astype(float).describe().reindex(list(_STATS)).to_numpy()
        ref = np.asarray(printed[key], dtype=float)
        cols[(key, "printed")] = ref
        cols[(key, "ours")] = ours
        cols[(key, "ratio")] = ours / ref
    out = pd.DataFrame(cols, index=list(_STATS))
    out.columns = pd.MultiIndex.from_tuples(list(cols), names=["column", "value"])
    return out
