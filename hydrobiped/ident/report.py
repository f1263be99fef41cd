"""Text reports of a diagnosis: one dataset, and the summary table of a
folder of datasets (batch mode)."""

from __future__ import annotations

import math

from hydrobiped.ident.calibration import NUISANCES
from hydrobiped.ident.effects import get_effect

__all__ = ["format_report", "format_batch"]


def _residual_lines(d) -> list[str]:
    L = ["1. what the nominal model gets wrong (whole record)",
         f"   {'channel':<16}{'RMS':>10}{'max':>10}{'noise':>10}"]
    for r in d.residual_table:
        L.append(f"   {r['channel']:<16}{r['rms']:>10.4g}{r['max']:>10.4g}{r['noise']:>10.3g}")
    conc = sorted(d.concentration, key=lambda c: -c["factor"])
    if any(c["factor"] > 1.2 for c in conc):
        L.append("   residual concentrates: " + "; ".join(
            f"{c['where']} x{c['factor']:.1f} ({100 * c['residual_share']:.0f} % of the "
            f"residual in {100 * c['time_share']:.0f} %)" for c in conc[:3]
            if c["factor"] > 1.2))
    else:
        L.append("   residual spread evenly")
    return L


def _ranking_lines(d) -> list[str]:
    L = ["2. cause: ranking by the validation criterion (BIC of the whitened residual)",
         f"   {'candidate':<36}{'rms':>8}{'BIC':>12}  parameters"]
    for c in d.ranking:
        ps = ", ".join(f"{k} = {v:.4g} ± {c.uncertainty.get(k, float('nan')):.2g}"
                       for k, v in c.params.items())
        L.append(f"   {c.effect:<36}{c.heldout_rmse:>8.4g}{c.criterion:>12.1f}  {ps}")
    if d.rejected:
        L.append("   not fitted further (the added effect switched off on the first horizon): "
                 + ", ".join(d.rejected))
    L.append(f"   => cause: {d.cause}")
    for name in d.causes:
        for p in get_effect(name).params:
            L.append(f"      {p.name} = {d.best.params[p.name]:.4g} ± "
                     f"{d.best.uncertainty[p.name]:.2g} {p.unit}")
    if d.equivalent:
        L.append("      equivalent explanation(s): " + "; ".join(
            c.effect + " (" + ", ".join(f"{k} = {v:.4g}" for k, v in c.params.items())
            + f", BIC {c.criterion - d.best.criterion:+.1f})" for c in d.equivalent))
    return L


def _nuisance_lines(d) -> list[str]:
    b = d.best
    L = ["3. calibration nuisances (fitted with the cause)"]
    for nu in NUISANCES:
        if nu.name in d.held or nu.name not in b.scale_sd:
            why = "held at nominal" if nu.name in d.held else "not acting in this scenario"
            L.append(f"   {nu.doc:<40} x1 ({why})")
            continue
        L.append(f"   {nu.doc:<40} x{b.scales[nu.name]:.4f} ± {b.scale_sd[nu.name]:.2g}"
                 f" (range ±{100 * nu.rel_range:g} %)")
    for c, v in b.offsets.items():
        L.append(f"   {c + ' offset':<40} {v:+.4f} ± {b.offset_sd[c]:.2g} MPa")
    return L


def format_report(d) -> str:
    """Human-readable report (the CLI's default output)."""
    L = [f"scenario (from the valve commands): {d.scenario}; training until "
         f"t = {d.split_time:.2f} s, validation until {d.test_time:.2f} s, then test", ""]
    L += _residual_lines(d) + [""] + _ranking_lines(d) + [""] + _nuisance_lines(d) + [""]
    L.append("4. gain on the test part (RMS, file units; the forecast restarted from the "
             "measurements every window, as the criterion)")
    L.append(f"   {'channel':<16}{'nominal':>10}{'extended':>10}{'reduction':>11}")
    for c in d.channels:
        L.append(f"   {c:<16}{d.nominal_rmse[c]:>10.4g}{d.extended_rmse[c]:>10.4g}"
                 f"{100 * d.gain_channels[c]:>10.1f}%")
    L.append(f"   overall (noise-normalised): {100 * d.gain:.1f} % reduction against the "
             f"nominal model, {100 * d.effect_gain:.1f} % against calibrated 'none'")
    ol = d.open_loop
    if ol:
        L.append(f"   simulated open loop from the record's start instead: {100 * ol['gain']:.1f} % "
                 f"against the nominal model, {100 * ol['effect_gain']:.1f} % against "
                 f"calibrated 'none'")
    L.append(f"   ({d.seconds:.1f} s, {d.workers} worker process(es))")
    return "\n".join(L)


def format_batch(rows: list[dict]) -> str:
    """One line per dataset: file, cause, parameters, K factor, gain, time."""
    L = [f"{'dataset':<32}{'cause':<36}{'gain':>7}{'K x':>8}{'s':>7}  parameters"]
    for r in rows:
        if "error" in r:
            L.append(f"{r['dataset']:<32}error: {r['error']}")
            continue
        ps = ", ".join(f"{k}={v:.3g}" for k, v in r["parameters"].items())
        k = r["nuisance"]["bulk_modulus_scale"]
        g = r["gain"]
        L.append(f"{r['dataset']:<32}{r['cause']:<36}"
                 f"{(100 * g if math.isfinite(g) else float('nan')):>6.1f}%{k:>8.4f}"
                 f"{r['seconds']:>7.1f}  {ps}")
    return "\n".join(L)
