"""Stage ``potential``: properties of the fitted Eq. 5 LiF potential, measured by MD in LAMMPS.

Scene table ``[potential]`` (all optional)::

    [potential]
    params_file = ""              # "" = the project's fitted atomistic/data/lif_eq5.json
    coexistence_cells = [3, 3, 10] # two-phase box (cubic cells of 8 ions; z = long axis)
    coexistence_time = "24 ps"     # NPH run of the two-phase box
    tm_guess = "1100 K"            # start of both halves (search: ∓120 K, then halved); a start above
                                   # Tm converges from above (the crystal melts until T = Tm)
    timestep = "2 fs"
    seed = 1121

Measured (``atomistic.properties``): a0 at 0 K (box relaxation), a0 at 300 K (NPT), B0, C11, C12,
C44 (±strain at 0 K), Tm (solid–liquid coexistence, NPH, P = 0; ``properties.md_melting_point``,
each try cached), melt density drop
(ρ_s − ρ_l)/ρ_s from NPT of each phase at Tm. Output ``potential.json`` (keys ``a0_A``,
``a0_300K_A``, ``B0_GPa``, ``C11_GPa``, ``C12_GPa``, ``C44_GPa``, ``Tm_K``, ``melt_density_drop``
plus the details) and ``fig_cold_curve.png`` (fitted cold curve vs the Vinet target, compression
and tension, with the static MD points). Targets: a0 at 300 K ±0.5 % of the measured 4.026 Å
(lif.toml; the 0 K value is also checked against the fit's static target), B0 ±5 %, Tm ±5 % of
1121 K (NIST), density drop 20–30 %.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from pydantic import BaseModel, field_validator

from coupling.errors import RunError, SceneError
from coupling.context import StageContext
from coupling.registry import STRICT, register_key_notes, register_section, register_validator, stage
from coupling.units import Temperature, Time, between, int_between


class PotentialSection(BaseModel):
    model_config = STRICT
    params_file: str = ""
    coexistence_cells: list[int] = [3, 3, 10]
    coexistence_time: between(Time, 5e-12, 2e-9, "between '5 ps' and '2 ns'") = "24 ps"
    tm_guess: between(Temperature, 300.0, 5000.0, "between '300 K' and '5000 K'") = "1100 K"
    timestep: between(Time, 1e-16, 3e-15, "between '0.1 fs' and '3 fs' (Li is light)") = "2 fs"
    seed: int_between(1, 2**30 - 1) = 1121

    @field_validator("coexistence_cells")
    @classmethod
    def _cells(cls, v):
        if len(v) != 3 or any((not isinstance(n, int)) or n < 3 or n > 40 for n in v) or v[2] < 6:
            raise ValueError("three integers, 3..40 cells each, the long z axis at least 6")
        return v


register_section("potential", PotentialSection)
register_key_notes({"potential.coexistence_cells": "three integers 3 … 40, the last (z) at least 6",
                    "potential.params_file": "a fit record JSON (python -m atomistic.fit); \"\": atomistic/data/lif_eq5.json"})


def md_targets(record: dict) -> dict:
    """What the potential's MD properties are held to (this stage's checks, the scorecard):
    ``key -> [reference, relative tolerance]``, the melt density drop -> its band
    (``atomistic.fit.DROP_RANGE``), C11/C12/C44 -> the measured constants (a prediction, not
    checked). a0 at 300 K and Tm against the measurements in lif.toml, a0 at 0 K and B0 against
    the fit record's targets (the 0 K lattice derived from the 300 K one, B0 = lif.toml K_S)."""
    from atomistic.fit import DROP_RANGE
    from continuum.materials import load_material
    lif = load_material("LiF")
    t = record["targets"]
    return {"a0_A": [t["a0_A"], 0.005], "a0_300K_A": [lif["reference"]["a0_m"] * 1e10, 0.005],   # 4.026 Å at 293 K
            "B0_GPa": [t["B0_GPa"], 0.05], "Tm_K": [lif["thermal"]["Tm"], 0.05],                  # 1121 K, NIST
            "melt_density_drop": list(DROP_RANGE), "C11_GPa": 111.0, "C12_GPa": 42.0, "C44_GPa": 63.0}


def _load_params(sec: PotentialSection):
    from atomistic import potential as pot
    from coupling.io import path_problem
    path = Path(sec.params_file) if sec.params_file else pot.DEFAULT_PARAMS
    problem = path_problem(path)
    if problem:
        raise SceneError("potential.params_file", sec.params_file or str(path),
                         f"{problem}; expected an existing fitted-potential JSON file")
    try:
        record = json.loads(path.read_text())
        params = pot.load_params(path)
    except (ValueError, KeyError, TypeError, AttributeError, UnicodeDecodeError) as exc:
        reason = (str(exc).splitlines() or [type(exc).__name__])[0][:80]
        raise SceneError("potential.params_file", sec.params_file, f"a valid Eq. 5 parameter file ({reason})") from None
    if not isinstance(record, dict):
        raise SceneError("potential.params_file", sec.params_file, "a fit record: a JSON object with targets")
    # checked before any MD runs: the checks at the end compare with the fit record's targets
    missing = [k for k in ("a0_A", "B0_GPa", "B0p") if k not in record.get("targets", {})]
    if missing:
        raise SceneError("potential.params_file", sec.params_file,
                         "a fit record (python -m atomistic.fit) with targets " + ", ".join(missing))
    return path, record, params


# the file is read before any stage runs (xcav validate, and run before the first stage)
register_validator("potential", lambda scene, planned: _load_params(scene.potential))


def cold_curve_figure(record: dict, params: dict, md_static: dict):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from atomistic import properties as props
    t = record["targets"]
    x = np.linspace(0.55, 1.32, 200)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    p_fit, _ = props.cold_curve(x, t["a0_A"], params)
    p_t = props.vinet_pressure(x, t["B0_GPa"], t["B0p"])
    rho0 = 4 * 25.939 / 6.02214076e23 / (t["a0_A"] * 1e-8) ** 3
    for a, sl, title in ((ax[0], x <= 1.0, "compression"), (ax[1], x >= 0.97, "tension")):
        a.plot(rho0 / x[sl], p_t[sl], "k-", lw=2, label=f"target: Vinet B0={t['B0_GPa']:.0f} GPa, B0'={t['B0p']}")
        a.plot(rho0 / x[sl], p_fit[sl], "r--", lw=1.5, label="Eq. 5 fit (lattice sums)")
        xf = np.array(t["x_range"])
        a.axvspan(rho0 / min(xf[1], x[sl].max()), rho0 / max(xf[0], x[sl].min()), color="0.93", zorder=0)
        a.set_xlabel("density (g/cm³)")
        a.set_ylabel("P at T = 0 (GPa)")
        a.set_title(f"LiF cold curve, {title}")
        a.axhline(0, color="0.6", lw=0.5)
        a.grid(alpha=0.3)
    rho_md = 4 * 25.939 / 6.02214076e23 / (md_static["a0_A"] * 1e-8) ** 3
    ax[1].plot([rho_md], [0.0], "bo", label=f"MD a0 = {md_static['a0_A']:.4f} Å")
    ax[0].legend(fontsize=8)
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    return fig


@stage(produces=("potential",), sections=("potential",))
def potential(ctx: StageContext) -> dict:
    from atomistic import properties as props
    sec = ctx.scene.potential
    path, record, params = _load_params(sec)
    dt_ps = sec.timestep * 1e12
    key = {"params": params, "dt": dt_ps}

    ctx.progress(0, 5, "static: a0, B0, Cij at 0 K")
    st = ctx.memo("potential-static", key, lambda: props.md_static(params, comm=ctx.comm))
    ctx.progress(1, 5, "NPT 300 K: a0(300 K)")
    s300 = ctx.memo("potential-a300", key, lambda: props.md_npt_density(
        params, 300.0, liquid=False, a_guess=st["a0_A"], dt_ps=dt_ps, comm=ctx.comm))

    cells = tuple(sec.coexistence_cells)
    t_ps = sec.coexistence_time * 1e12
    a_t = s300["a_A"]          # start lattice; md_coexistence relaxes it by NPT at the start T

    def one_try(T):
        ctx.progress(2, 5, f"coexistence, start {T:.0f} K")
        return ctx.memo("potential-coex2", {**key, "cells": cells, "t": t_ps, "T": round(T, 3), "seed": sec.seed},
                        lambda: props.md_coexistence(params, T, a_t, reps=cells, dt_ps=dt_ps, t_run_ps=t_ps,
                                                     seed=sec.seed, comm=ctx.comm))

    co = props.md_melting_point(params, float(sec.tm_guess), a_t, reps=cells, dt_ps=dt_ps, t_run_ps=t_ps,
                                seed=sec.seed, run=one_try)
    tries = co["tries"]
    if not co["coexisting"]:
        raise RunError(f"solid-liquid coexistence not reached after {len(tries)} tries: "
                       f"{[(round(r['T_start_K']), round(r['T_end_K']), r['solid_fraction']) for r in tries]}")
    tm, tm_err, method = co["Tm_K"], co["Tm_sem_K"], "NPH two-phase coexistence"
    ctx.progress(3, 5, f"NPT solid and liquid at Tm = {tm:.0f} K")
    sol = ctx.memo("potential-solTm", {**key, "T": round(tm, 1)}, lambda: props.md_npt_density(
        params, tm, liquid=False, a_guess=s300["a_A"], dt_ps=dt_ps, comm=ctx.comm))
    liq = ctx.memo("potential-liqTm", {**key, "T": round(tm, 1)}, lambda: props.md_npt_density(
        params, tm, liquid=True, a_guess=s300["a_A"], dt_ps=dt_ps, comm=ctx.comm))
    drop = (sol["rho_g_cm3"] - liq["rho_g_cm3"]) / sol["rho_g_cm3"]

    tg = md_targets(record)
    res = {
        "a0_A": st["a0_A"], "a0_300K_A": s300["a_A"], "B0_GPa": st["B0_GPa"],
        "C11_GPa": st["C11_GPa"], "C12_GPa": st["C12_GPa"], "C44_GPa": st["C44_GPa"],
        "Tm_K": tm, "Tm_uncertainty_K": tm_err, "Tm_method": method, "melt_density_drop": drop,
        "rho_solid_Tm_g_cm3": sol["rho_g_cm3"], "rho_liquid_Tm_g_cm3": liq["rho_g_cm3"],
        "E_coh_eV_per_fu": st["E_coh_eV_per_fu"],
        "coexistence": {k: co[k] for k in ("natoms", "cells", "t_nph_ps", "dt_ps", "T_start_K", "solid_fraction_start",
                                           "solid_fraction", "T_drift_K", "p_end_GPa", "order_profile",
                                           "T_history_K")},
        "coexistence_tries": tries,
        "targets": tg,
        "params_file": str(path),
        "params": params,
    }
    # a0: the must-hold comparison is with the measured room-temperature lattice (the 0 K target of the
    # fit is itself derived from it, so "0 K MD == 0 K target" only checks the fit's own minimum)
    def within(key):
        ref, rel = tg[key]
        return abs(res[key] / ref - 1) <= rel
    lo, hi = tg["melt_density_drop"]
    res["checks"] = {
        "a0_300K_within_0.5pc_of_measured": within("a0_300K_A"),
        "a0_0K_within_0.5pc_of_static_target": within("a0_A"),
        "B0_within_5pc": within("B0_GPa"),
        "Tm_within_5pc": within("Tm_K"),
        "drop_20_30pc": lo <= drop <= hi,
    }
    ctx.write_json("potential.json", res)
    ctx.save_figure(cold_curve_figure(record, params, st), "fig_cold_curve.png")
    ctx.progress(5, 5, "done")
    return res
