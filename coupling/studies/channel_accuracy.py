"""Accuracy vs cost of the (r, z) channel model (issue 18).

    xcav study accuracy scenes/channel.toml --model channel [-o OUT]
    xcav study accuracy scenes/channel.toml --model channel --set "channel.t_end=3 ns" --set "channel.depth=25 um"

The scene's channel (``[channel]``: pulse, depth, t_end, erosion) is run at every resolution of
``[channel] accuracy_levels`` (elements per initial wall radius at the wall and at the surface,
n_wall; default 2, 2√2, 4, 4√2), the other size laws of the scene's preset held. What is measured per
level: the final wall radius at 1 µm below the surface and at 21 µm (the paper's near-surface
points), the crater depth, the energy balance, cells, steps, wall time. Errors are taken against
the finest level; the observed order p from the three finest levels h0 > h1 > h2 with values e0, e1,
e2 (Roache's generalised Richardson relation, any ratios):
(e0 − e1) / (e1 − e2) = (h0^p − h1^p) / (h1^p − h2^p), which for a constant ratio r is
p = ln((e0 − e1)/(e1 − e2)) / ln r. Differences that change sign (oscillatory) give no order. The
default levels are n_wall 2, 2√2, 4, 4√2 (ratio √2). Outputs in OUT:

* ``channel_accuracy.csv`` — ``n_wall,h_wall_nm,cells,steps,wall_s,r_final_1um_um,r_final_21um_um,
  crater_depth_um,energy_error,err_r1um_um,err_r21um_um``;
* ``channel_accuracy.png`` — error vs wall time (log-log);
* ``channel_level_{n_wall}.json`` — each level's numbers, keyed by the code and the scene's channel:
  a later call with the same key reuses it (a long study can be resumed).
"""
from __future__ import annotations

import hashlib
import json
import math
import sys
from pathlib import Path

from coupling.registry import register_study
from coupling.studies.convergence import observed_order

COLUMNS = ["n_wall", "h_wall_nm", "cells", "steps", "wall_s", "r_final_1um_um", "r_final_21um_um",
           "crater_depth_um", "energy_error", "err_r1um_um", "err_r21um_um"]
DEFAULT_LEVELS = (2.0, 2.0 * math.sqrt(2.0), 4.0, 4.0 * math.sqrt(2.0))


def _key(scene, n_wall) -> str:
    from coupling.context import code_hash
    payload = {"code": code_hash(), "channel": scene.channel.model_dump(mode="json"),
               "beam": scene.beam.model_dump(mode="json"), "effects": scene.effects.model_dump(mode="json"),
               "material": scene.material.model_dump(mode="json"), "n_wall": n_wall}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()


def accuracy_study(scene, out_dir, comm=None, *, levels=None, verbose=None) -> dict:
    """Run the study (module notes); returns ``{"table": rows, "order_r1um": p, "order_r21um": p}``.
    Only rank 0 of ``comm`` works (each level is a one-rank channel run)."""
    from coupling.errors import SceneError
    from coupling.io import atomic_write_json
    from coupling.stages.channel import run_scene, profile_numbers

    if comm is not None and comm.rank != 0:
        return {}
    lv = sorted(set(float(x) for x in (levels or scene.channel.accuracy_levels or DEFAULT_LEVELS)))
    if len(lv) < 2:
        raise SceneError("channel.accuracy_levels", lv, "at least two element counts per wall radius")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    verbose = sys.stdout.isatty() if verbose is None else verbose
    table = []
    for n in lv:
        cache = out_dir / f"channel_level_{n:g}.json"
        key = _key(scene, n)
        c = json.loads(cache.read_text()) if cache.is_file() else {}
        if c.get("key") == key:
            row = c["row"]
        else:
            res, _beam = run_scene(scene, settings_over={"n_wall": n})
            pn = profile_numbers(res)
            ero = res.info.get("erosion") or {}
            row = {"n_wall": n, "h_wall_nm": float(res.info["h_wall"]) * 1e9, "cells": int(res.info["n_cells"]),
                   "steps": int(res.info["n_steps"]), "wall_s": float(res.info["wall_time_s"]),
                   "r_final_1um_um": pn["r_final_1um_um"],
                   "r_final_21um_um": pn.get("r_final_21um_um", float("nan")),
                   "crater_depth_um": float(ero.get("crater_depth_m", 0.0)) * 1e6,
                   "energy_error": float(res.energy["balance_error"])}
            atomic_write_json(cache, {"key": key, "row": row})
        table.append(row)
        if verbose:
            print(f"n_wall {n:g}: {row['cells']} cells, {row['steps']} steps, {row['wall_s']:.0f} s, "
                  f"r(1 um) {row['r_final_1um_um']:.4f} um, r(21 um) {row['r_final_21um_um']:.4f} um", flush=True)
    ref = table[-1]
    for row in table:
        row["err_r1um_um"] = abs(row["r_final_1um_um"] - ref["r_final_1um_um"])
        row["err_r21um_um"] = abs(row["r_final_21um_um"] - ref["r_final_21um_um"])
    h = [r["h_wall_nm"] for r in table]
    out = {"table": table,
           "order_r1um": observed_order(h, [r["r_final_1um_um"] for r in table]),
           "order_r21um": observed_order(h, [r["r_final_21um_um"] for r in table]),
           "reference_n_wall": ref["n_wall"]}
    _write(table, out, out_dir)
    atomic_write_json(out_dir / "channel_accuracy.json", out)
    return out


def _write(table, out, out_dir: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from coupling.io import atomic_save_figure, atomic_write_csv
    atomic_write_csv(out_dir / "channel_accuracy.csv", COLUMNS, [[row[c] for c in COLUMNS] for row in table])
    fig, ax = plt.subplots(figsize=(6, 4))
    for k, lab in (("err_r1um_um", "|Δ r_final(1 µm)| (µm)"), ("err_r21um_um", "|Δ r_final(21 µm)| (µm)")):
        x = [r["wall_s"] for r in table[:-1]]
        y = [max(r[k], 1e-4) for r in table[:-1]]
        ax.loglog(x, y, "o-", label=lab)
        for r, yy in zip(table[:-1], y):
            ax.annotate(f"n_wall {r['n_wall']:g}", (r["wall_s"], yy), fontsize=7)
    ax.set_xlabel("wall time (s, one core)")
    ax.set_ylabel(f"error vs n_wall {table[-1]['n_wall']:g} (zero plotted at 1e-4)")
    p1, p2 = out["order_r1um"], out["order_r21um"]
    ax.set_title("channel (r, z): accuracy vs cost; observed order "
                 f"{'—' if p1 is None else f'{p1:.2f}'} (1 µm), {'—' if p2 is None else f'{p2:.2f}'} (21 µm)",
                 fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    atomic_save_figure(fig, out_dir / "channel_accuracy.png", dpi=120)
    plt.close(fig)


register_study("accuracy", "channel", accuracy_study)
