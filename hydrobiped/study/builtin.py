"""The shipped studies behind ``bench robustness`` and ``bench tune-v0k``:
``studies/robustness.toml`` and ``studies/v0k.toml`` with the command's
options applied, and their rows shaped as those commands print them."""

from __future__ import annotations

import dataclasses

import numpy as np

from hydrobiped.study.engine import run_study
from hydrobiped.study.spec import load_study, studies_dir

__all__ = ["robustness", "tune_v0k"]


def _on_row(progress, label: str, total: int):
    if progress is None:
        return None
    done = [0]
    every = max(1, total // 10)

    def f(row):
        done[0] += 1
        if done[0] % every == 0 or done[0] == total:
            progress(f"{label} {done[0]}/{total} runs")
    return f


def robustness(samples: int = 20, seed: int = 1, cases=None, controllers=None, model=None,
               progress=None, workers: int | None = 0) -> dict:
    """``studies/robustness.toml`` with ``samples``, ``seed`` (draws and
    sensor-noise seeds), cases, controllers and the nominal model given."""
    st = load_study(studies_dir() / "robustness.toml")
    st = dataclasses.replace(st, samples=samples, draw_seed=seed,
                             cases=tuple(cases or st.cases),
                             controllers=tuple(controllers or st.controllers), base_model=model)
    n = samples * len(st.cases) * len(st.controllers)
    run = run_study(st, None, workers=workers, on_row=_on_row(progress, "robustness", n))
    if run.interrupted:
        raise KeyboardInterrupt
    out = {}
    for c in st.cases:
        out[c] = {}
        for k in st.controllers:
            rs = [r for r in run.rows if r["case"] == c and r["controller"] == k]
            _raise_failed(rs)
            a = np.array([r["max_err_deg"] for r in rs])
            b = np.array([r["rms_err_deg"] for r in rs])
            out[c][f"{k}_max_err_deg_median"] = float(np.median(a))
            out[c][f"{k}_max_err_deg_worst"] = float(np.max(a))
            out[c][f"{k}_rms_err_deg_median"] = float(np.median(b))
            out[c][f"{k}_rms_err_deg_worst"] = float(np.max(b))
    spread = st.draws[0].args[1] - 1.0
    noise = dict((t.key, v) for t, v in st.fixed)["sensors.pressure_noise_mpa"]
    return {"samples": samples, "seed": seed, "spread": round(spread, 12),
            "pressure_noise_mpa": noise, "cases": out}


def _raise_failed(rows) -> None:
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        raise RuntimeError(f"sample {bad[0]['sample']} failed: {bad[0]['error']}")


def tune_v0k(values=None, case: str = "sine-0.25", controller: str = "proposed", model=None,
             progress=None, workers: int | None = 0) -> dict:
    """``studies/v0k.toml`` (or the V0/K ``values`` given, mm^3/MPa)."""
    st = load_study(studies_dir() / "v0k.toml")
    axis = st.grid[0]
    if values is not None:
        axis = dataclasses.replace(axis, values=tuple(float(v) for v in values))
    st = dataclasses.replace(st, grid=(axis,), cases=(case,), controllers=(controller,),
                             base_model=model)
    run = run_study(st, None, workers=workers,
                    on_row=_on_row(progress, "tune-v0k", len(axis.values)))
    if run.interrupted:
        raise KeyboardInterrupt
    _raise_failed(run.rows)
    key = axis.target.key
    curve = [{"v0_over_k_mm3_per_mpa": float(r[key]), "max_err_deg": r["max_err_deg"],
              "rms_err_deg": r["rms_err_deg"]} for r in run.rows]
    best = min(curve, key=lambda c: c["max_err_deg"])
    return {"case": case, "controller": controller, "curve": curve,
            "optimum_v0_over_k_mm3_per_mpa": best["v0_over_k_mm3_per_mpa"],
            "optimum_max_err_deg": best["max_err_deg"], "paper_optimum": 86.7}
