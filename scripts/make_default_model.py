"""Regenerate the model shipped in src/relaytune/data/default_model/ (bit for bit).

    PYTHONPATH=src python scripts/make_default_model.py [--out DIR]

Fixed seed, single-threaded learners, no timestamps in the manifest: running it
twice gives identical files (compare ``sha256sum DIR/*``). The model is small on
purpose (< 2 MB): XGBoost residual models (JSON) for FOPDT and SOPDT, trained on
simulated experiments over all five plant families.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from relaytune.ml.dataset import generate_dataset
from relaytune.ml.models import RelayModelRegressor
from relaytune.ml.persistence import save_models

SEED = 20260413
N_ROWS = 6000
OUT = Path(__file__).resolve().parents[1] / "src" / "relaytune" / "data" / "default_model"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument(
        "--jobs",
        type=int,
        default=None,
        help="dataset worker processes (results do not depend on it)",
    )
    args = parser.parse_args(argv)
    df = generate_dataset(N_ROWS, rng=SEED, n_jobs=args.jobs, progress=False)
    models = {}
    for structure in ("fopdt", "sopdt"):
        est = RelayModelRegressor(
            "xgb", structure=structure, residual=True, cv=0, random_state=0, n_jobs=1
        )
        est.fit(df, df[[f"{structure}_T1", f"{structure}_D"]], groups=df.plant_id)
        models[structure] = est
    meta = {
        "default": {"fopdt": "fopdt", "sopdt": "sopdt"},
        "dataset": {
            "rows": len(df),
            "seed": SEED,
            "plants": int(df.plant_id.nunique()),
            "generator": "generate_dataset",
        },
        "script": "scripts/make_default_model.py",
    }
    path = save_models(models, args.out, metadata=meta)
    size = sum(p.stat().st_size for p in args.out.iterdir())
    print(f"wrote {path} ({size / 1e6:.2f} MB, {len(df)} rows)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
