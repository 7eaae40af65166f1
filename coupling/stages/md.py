"""Stages ``md_core``, ``md_handoff``, ``channel_end`` (scene table ``[md]``).

* ``md_core`` — scaled hot-core MD (paper Fig. 5A analogue, ``atomistic.hotcore``): radial P, T,
  rho, v_r profiles over time (``md_core_profiles.csv``), OVITO dumps ``hotcore.<step>.dump``
  (LAMMPS dump custom, named columns), ``fig5a.png`` (disorder and von Mises maps, P(r, t)),
  ``md_core.json`` (peak/residual pressures, disordered region, the scaling).
* ``md_handoff`` — isochoric bulk cells (gamma_eff, fluid isochores), sound speed of the hot
  fluid, melt tensile strength vs T, plus the md_core residual state -> ``handoff.json``
  (schema ``atomistic.handoff.HandoffRecord``); the stage result is the record itself (the slice
  stages read the piston's quantities from it, ``coupling.stages.slice.MD_PISTON``).
* ``channel_end`` — cavitation-before-freezing criterion on the hand-off
  (``atomistic.channel_end``) -> xi threshold and, through Eq. 4, the channel length per pulse;
  the channel radius vs depth by mass conservation of the expanded hot column
  (``channel_radius.csv``, ``fig_channel_radius.png``).

Every number that reaches LAMMPS is validated here (pydantic) and again by
``atomistic.lammps_run.num``; no scene string reaches a LAMMPS command.
"""
from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, Field, field_validator, model_validator

from coupling.errors import FieldError, SceneError, given, scene_keys
from coupling.context import StageContext
from coupling.registry import STRICT, register_key_notes, register_section, register_validator, stage
from coupling.units import Density, EnergyDensity, Length, Temperature, Time, between, int_between, positive

KJCM3 = 1e9


class MdSection(BaseModel):
    model_config = STRICT
    params_file: str = ""                     # "" -> atomistic/data/lif_eq5.json (provisional if absent)
    # --- hot core (scaled Fig. 5A)
    r_system: positive(Length) = "4.5 nm"
    r_hot: positive(Length) = "0.45 nm"
    cells_z: int_between(2, 40) = 3
    T0: positive(Temperature) = "300 K"
    # the paper's ξ1 zone-2 case (Fig. 5A); set here, not derived from [beam] (the result says so)
    peak_temperature: positive(Temperature) = "19000 K"
    heating_time: positive(Time) = "30 fs"
    t_total: positive(Time) = "1.0 ps"
    timestep: positive(Time) = "0.4 fs"
    shell: between(float, 0.0, 0.5, "in [0, 0.5] (absorbing-shell width / r_system)") = 0.15
    profile_every: int_between(1, 10**8) = 25
    dump_every: int_between(1, 10**8) = 500
    n_rings: int_between(1, 10**8) = 30
    seed: int_between(1, 10**8) = 87287
    # --- hand-off bulk cells
    cell_cells: int_between(2, 40) = 3
    gamma_temperatures: list[Temperature] = Field(
        default_factory=lambda: ["3000 K", "6000 K", "10000 K", "15000 K"])
    strength_temperatures: list[Temperature] = Field(
        default_factory=lambda: ["1100 K", "1500 K", "2000 K", "3000 K"])
    strain_rate_per_s: between(float, 1e7, 1e12, "between 1e7 and 1e12 (1/s)") = 5e10
    # the grid must hold the states the channel-end expansion visits (down to ~0.2 g/cm3 and
    # ~10-30 kK for xi of 100-1000 kJ/cm3); P(rho, e) outside it is only extrapolated
    eos_densities: list[Density] = Field(
        default_factory=lambda: ["0.2 g/cm^3", "0.3 g/cm^3", "0.4 g/cm^3", "0.6 g/cm^3", "0.8 g/cm^3",
                                 "1.0 g/cm^3", "1.4 g/cm^3", "1.8 g/cm^3", "2.2 g/cm^3", "2.6 g/cm^3"])
    eos_temperatures: list[Temperature] = Field(
        default_factory=lambda: ["1100 K", "2000 K", "4000 K", "8000 K", "16000 K", "32000 K"])
    # --- channel end
    xi_scan_min: positive(EnergyDensity) = "1 kJ/cm^3"
    xi_scan_max: positive(EnergyDensity) = "1000 kJ/cm^3"

    @field_validator("gamma_temperatures", "strength_temperatures", "eos_temperatures", "eos_densities")
    @classmethod
    def _list(cls, v):
        if len(v) < 2 or any(not (math.isfinite(x) and x > 0) for x in v) or any(b <= a for a, b in zip(v, v[1:])):
            raise ValueError("at least two positive values in increasing order")
        return v

    @model_validator(mode="after")
    def _geom(self):
        # FieldError: the message names the key at fault, not the whole [md] table
        if not (self.r_hot < 0.5 * self.r_system):
            raise FieldError("r_hot", f"must be < r_system / 2 (r_system = {self.r_system * 1e9:.3g} nm)")
        if not (self.T0 < self.peak_temperature <= 1e5):
            raise FieldError("peak_temperature", f"must exceed T0 ({self.T0:.6g} K) and stay ≤ 100000 K")
        if self.dump_every % self.profile_every:
            raise FieldError("dump_every", f"must be a multiple of profile_every ({self.profile_every})")
        if not (1e-17 <= self.timestep <= 2e-15):
            raise FieldError("timestep", "must lie in [0.01 fs, 2 fs]")
        if not (self.heating_time < self.t_total <= 1e-9):
            raise FieldError("t_total", f"must exceed heating_time ({self.heating_time * 1e15:.6g} fs) "
                                        "and stay ≤ 1 ns")
        if not (self.xi_scan_min < self.xi_scan_max):
            raise FieldError("xi_scan_max", f"must exceed xi_scan_min ({self.xi_scan_min / KJCM3:.6g} kJ/cm^3)")
        return self


register_section("md", MdSection)


# the solvers' names of the [md] inputs -> scene keys (InputError -> SceneError, coupling.errors.scene_keys)
SCENE_KEYS = {"HotCoreConfig.r_system": "md.r_system", "HotCoreConfig.r_hot": "md.r_hot",
              "HotCoreConfig.T0": "md.T0", "HotCoreConfig.T_peak": "md.peak_temperature",
              "HotCoreConfig.t_total": "md.t_total", "HotCoreConfig.dt": "md.timestep",
              "HotCoreConfig.shell": "md.shell", "HotCoreConfig.dump_every": "md.dump_every",
              "potential parameter file": "md.params_file", "material name": "material.name"}


def _check_params_file(scene, key: str, path_text: str, default) -> None:
    """The potential file a stage will read: a readable regular file holding Eq. 5 parameters.
    Shared by the [md] and [potential] checks (``coupling.stages.potential``)."""
    from coupling.io import path_problem
    from atomistic import potential as pot
    path = path_text or str(default)
    what = "a fitted Eq. 5 parameter JSON file (python -m atomistic.fit)"
    problem = path_problem(path)
    if problem:
        raise SceneError(key, given(scene, key, path), f"{problem}; expected {what}")
    try:
        pot.load_params(path)
    except (ValueError, KeyError, TypeError, AttributeError, UnicodeDecodeError) as exc:
        reason = str(exc).splitlines()[0][:80] if str(exc) else type(exc).__name__
        raise SceneError(key, given(scene, key, path), f"not {what} ({reason})") from None


def validate(scene, planned) -> None:
    """What the MD stages check, before any stage runs: the potential file, the hot-core set-up."""
    from atomistic import potential as pot
    sec = scene.md
    _check_params_file(scene, "md.params_file", sec.params_file, pot.DEFAULT_PARAMS)
    with scene_keys(SCENE_KEYS, scene):
        _config(sec).validate()


register_validator("md_core", validate)
register_validator("md_handoff", validate)
register_key_notes({k: "at least two values > 0, increasing" for k in
                    ("md.gamma_temperatures", "md.strength_temperatures", "md.eos_temperatures",
                     "md.eos_densities")})
register_key_notes({"md.params_file": "a fitted Eq. 5 parameter JSON file; \"\": atomistic/data/lif_eq5.json",
                    "md.r_hot": "< r_system / 2", "md.peak_temperature": "> T0 and ≤ 100000 K",
                    "md.timestep": "0.01 fs … 2 fs", "md.t_total": "> heating_time and ≤ 1 ns",
                    "md.dump_every": "a multiple of profile_every", "md.xi_scan_max": "> xi_scan_min"})


def _potential(sec: MdSection):
    from atomistic.hotcore import select_potential
    return select_potential(sec.params_file or None)


def _config(sec: MdSection):
    from atomistic.hotcore import HotCoreConfig
    return HotCoreConfig(r_system=sec.r_system, r_hot=sec.r_hot, cells_z=sec.cells_z, T0=sec.T0,
                         T_peak=sec.peak_temperature, t_heat=sec.heating_time, t_total=sec.t_total,
                         dt=sec.timestep, shell=sec.shell, profile_every=sec.profile_every,
                         dump_every=sec.dump_every, keep_every=sec.dump_every, n_rings=sec.n_rings,
                         seed=sec.seed)


def _paper_md() -> dict:
    """The paper's MD numbers (coupling/data/paper_lif.toml [md]): for figures and the scorecard only."""
    from coupling.paper import paper_data
    return dict(paper_data()["md"])


def _paper_beam() -> dict:
    from coupling.paper import paper_data
    return paper_data()["beam"]


def fig5a(out, res):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    R = res["scaling"]["r_system_m"] * 1e9
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.8))
    x = out["snapshot"]["x"] * 1e9
    dis = out["snapshot"]["csp"] > res["csp_cut_A2"]
    order = np.argsort(dis)               # draw disordered atoms on top
    ax[0].scatter(x[order, 0], x[order, 1], c=dis[order], s=0.6,
                  cmap=ListedColormap(["#2ca02c", "#d62728"]), rasterized=True)
    ax[0].set_title(f"centro-symmetry (red: CSP > {res['csp_cut_A2']:.2f} Å²)\n"
                    f"disordered core radius {res['disordered_radius_m'] * 1e9:.2f} nm")
    mp = out["maps"]
    e = mp["edges"] * 1e9
    im = ax[1].pcolormesh(e, e, mp["von_mises"].T / 1e9, cmap="viridis", shading="flat",
                          vmin=0, vmax=np.nanpercentile(mp["von_mises"], 98) / 1e9)
    fig.colorbar(im, ax=ax[1], label="von Mises stress (GPa)")
    n_av = mp.get("n_samples", 1)
    ax[1].set_title(f"von Mises stress, mean tensor over the last {n_av} samples\n"
                    f"({out['times'][-n_av] * 1e12:.2f}-{out['times'][-1] * 1e12:.2f} ps)")
    for a in ax[:2]:
        a.set_aspect("equal")
        a.set_xlim(-R, R)
        a.set_ylim(-R, R)
        a.set_xlabel("x (nm), x ∥ [100]")
        a.set_ylabel("y (nm)")
    t = out["times"]
    rm = 0.5 * (out["edges"][1:] + out["edges"][:-1]) * 1e9
    P = out["profiles"]["P"] / 1e9
    for k in np.unique(np.linspace(0, len(t) - 1, 7).astype(int)):
        ax[2].plot(rm, P[k], label=f"{t[k] * 1e12:.2f} ps")
    ax[2].axhline(0, color="0.6", lw=0.5)
    ax[2].set_xlabel("r (nm)")
    ax[2].set_ylabel("pressure (GPa)")
    ax[2].legend(fontsize=7)
    s = res["scaling"]
    # the paper's MD numbers are for its 19 kK case only
    pm = _paper_md()
    paper19 = abs(res["scaling"]["preserved"]["T_peak_K"] / pm["T_peak_K"] - 1.0) <= 0.02
    ax[2].set_title(f"P(r, t); peak axis {res['p_peak_axis_Pa'] / 1e9:.0f} GPa" + (f" (paper {pm['p_peak_axis_GPa']:g})" if paper19 else "")
                    + f", residual {res['p_residual_Pa'] / 1e9:.1f} GPa" + (" (paper {:g}-{:g})".format(*pm["p_residual_GPa"]) if paper19 else ""),
                    fontsize=9)
    fig.suptitle(f"Hot core, scaled x{s['length_scale_factor']:.3g}: {s['atoms']} atoms, R = {R:.1f} nm, "
                 f"r_hot = {s['r_hot_m'] * 1e9:.2f} nm (R/r_hot = {s['preserved']['R_over_r_hot']:.0f}, paper "
                 f"{s['preserved']['paper_R_over_r_hot']:.0f}), T_peak {s['preserved']['T_peak_K']:.0f} K", fontsize=10)
    fig.tight_layout()
    return fig


@stage(produces=("md_core",), sections=("md",))
@scene_keys(SCENE_KEYS)
def md_core(ctx: StageContext) -> dict:
    from atomistic import hotcore
    sec = ctx.scene.md
    params, prov = _potential(sec)
    cfg = _config(sec)
    a = ctx.memo("md-a-T0", {"params": params, "T0": sec.T0},
                 lambda: {"a_m": hotcore.lattice_constant(params, sec.T0, ctx.comm)})["a_m"]
    out = hotcore.run_hotcore(cfg, params, ctx.workdir, comm=ctx.comm, progress=ctx.progress, a_lat=a)
    res = out["results"]
    t, rm = out["times"], 0.5 * (out["edges"][1:] + out["edges"][:-1])
    T_, R_ = np.meshgrid(t, rm, indexing="ij")
    rows = np.column_stack([T_.ravel() * 1e12, R_.ravel() * 1e9,
                            out["profiles"]["P"].ravel() / 1e9, out["profiles"]["T"].ravel(),
                            out["profiles"]["rho"].ravel(), out["profiles"]["v_r"].ravel()])
    ctx.write_csv("md_core_profiles.csv", ["t_ps", "r_nm", "P_GPa", "T_K", "rho_kg_m3", "v_r_m_s"], rows)
    validity = [f"hot-core MD heated to [md] peak_temperature = {sec.peak_temperature:.0f} K (the paper's ξ1 zone-2 "
                "case is 19000 K): set by the scene, not derived from [beam]",
                f"scaled MD: {res['natoms']} atoms, lengths x{res['scaling']['length_scale_factor']:.3g} of the paper's"]
    fig = fig5a(out, res)
    from coupling.validity import stamp
    stamp(fig, validity)
    ctx.save_figure(fig, "fig5a.png")
    (ctx.workdir / "last_good.data").unlink(missing_ok=True)   # the run finished: nothing to recover
    summary = {
        "p_peak_axis_GPa": res["p_peak_axis_Pa"] / 1e9, "T_peak_axis_K": res["T_peak_axis_K"],
        "p_peak_hot_disc_GPa": res["p_peak_hot_disc_Pa"] / 1e9,
        "p_residual_GPa": res["p_residual_Pa"] / 1e9, "p_residual_std_GPa": res["p_residual_std_Pa"] / 1e9,
        "rho_hot_kg_m3": res["rho_hot_end_kg_m3"], "T_hot_K": res["T_hot_end_K"],
        "flow_stopped": res["flow_stopped"],
        "t_flow_stop_ps": None if res["t_flow_stop_s"] is None else res["t_flow_stop_s"] * 1e12,
        "disordered_radius_nm": res["disordered_radius_m"] * 1e9,
        "disordered_fraction_in_r_hot": res["disordered_fraction_in_r_hot"],
        "paper": _paper_md(),
        "scaling": res["scaling"], "a_lat_A": res["a_lat_m"] * 1e10, "natoms": res["natoms"],
        "provenance": {**prov, "lammps_version": hotcore.lammps_version()},
        "details": {k: v for k, v in res.items() if k != "scaling"},
        "validity": validity,
    }
    ctx.write_json("md_core.json", summary)
    return summary


def _tm(ctx, mat):
    pot = ctx.inputs.get("potential")
    if pot and pot.get("Tm_K"):
        return float(pot["Tm_K"]), "stage potential (solid-liquid coexistence with the Eq. 5 potential)"
    return float(mat["thermal"]["Tm"]), "material data (continuum/data/lif.toml [thermal] Tm): potential stage not run"


@stage(produces=("md_handoff",), needs=("md_core", "potential?"), sections=("md", "material"))
@scene_keys(SCENE_KEYS)
def md_handoff(ctx: StageContext) -> dict:
    from atomistic import handoff as ho, hotcore
    from continuum.materials import load_material
    sec = ctx.scene.md
    mat = load_material(ctx.scene.material.name)
    params, prov = _potential(sec)
    core = ctx.inputs["md_core"]
    a_ref = core["a_lat_A"]
    kw = {"cells": sec.cell_cells, "comm": ctx.comm}
    key = {"params": params, "a": a_ref, "cells": sec.cell_cells}
    n_tot = 3 + len(sec.strength_temperatures)
    ctx.progress(0, n_tot, "reference crystal at T0")
    ref = ctx.memo("md-ref", {**key, "T0": sec.T0}, lambda: ho.isochoric_cell(params, a_ref, sec.T0, **kw))
    rho0 = ref["rho_kg_m3"]
    ctx.progress(1, n_tot, "isochoric heating: gamma_eff")
    g = ctx.memo("md-gamma", {**key, "T": sec.gamma_temperatures},
                 lambda: dict(zip(("gamma", "rows"), ho.gamma_table(params, a_ref, sec.gamma_temperatures, ref, **kw))))
    ctx.progress(2, n_tot, "fluid isochores")
    grid = ctx.memo("md-eos", {**key, "rho": sec.eos_densities, "T": sec.eos_temperatures},
                    lambda: ho.eos_grid(params, a_ref, rho0, sec.eos_densities, sec.eos_temperatures, ref, **kw))
    ctx.progress(3, n_tot, "sound speed of the hot fluid")
    rho_h, T_h = core["rho_hot_kg_m3"], core["T_hot_K"]
    cs = ctx.memo("md-chot", {**key, "rho": round(rho_h, 3), "T": round(T_h, 2)},
                  lambda: ho.sound_speed(params, a_ref, rho0, rho_h, T_h, ref, **kw))
    strength = []
    for i, T in enumerate(sec.strength_temperatures):
        ctx.progress(4 + i, n_tot + 1, f"melt tensile strength at {T:.0f} K")
        strength.append(ctx.memo("md-sigma", {**key, "T": T, "rate": sec.strain_rate_per_s},
                                 lambda T=T: ho.tensile_strength(params, a_ref, T, strain_rate=sec.strain_rate_per_s,
                                                                 cells=sec.cell_cells, comm=ctx.comm)))
    tm, tm_src = _tm(ctx, mat)
    e_rng = (min(r["e_MJ_kg"] for r in g["rows"]), max(r["e_MJ_kg"] for r in g["rows"]))
    record = {
        "gamma_eff": g["gamma"], "gamma_eff_e_range_MJ_kg": e_rng, "gamma_table": g["rows"],
        "rho0_kg_m3": rho0, "p_residual_GPa": core["p_residual_GPa"], "p_peak_axis_GPa": core["p_peak_axis_GPa"],
        "rho_hot_kg_m3": rho_h, "T_hot_K": T_h, "c_hot_m_s": cs["c_m_s"],
        "melt_tensile_strength_GPa": [{"T_K": s["T_K"], "sigma_GPa": s["sigma_Pa"] / 1e9} for s in strength],
        "strain_rate_1_s": sec.strain_rate_per_s, "Tm_K": tm, "Tm_source": tm_src, "eos_grid": grid,
        "scaling": core["scaling"],
        "provenance": {**prov, "lammps_version": hotcore.lammps_version(), "stage_key": ctx.key,
                       "md_core_flow_stopped": core["flow_stopped"], "cells_atoms": 8 * sec.cell_cells ** 3,
                       "strength_cells_atoms": 8 * sec.cell_cells ** 3,
                       "rho_liquid_P0_kg_m3": {f"{s['T_K']:.0f}": s["rho_liquid_P0_kg_m3"] for s in strength},
                       "sound_speed_derivatives": cs},
    }
    rec = ho.load_handoff(record)           # validate before anything downstream sees it
    ctx.write_json("handoff.json", rec.model_dump(mode="json"))
    ctx.progress(n_tot + 1, n_tot + 1, "done")
    return rec.model_dump(mode="json")


@stage(produces=("channel_end",), needs=("md_handoff",), sections=("md", "beam", "material"))
@scene_keys(SCENE_KEYS)
def channel_end(ctx: StageContext) -> dict:
    from atomistic import channel_end as ce
    from atomistic.handoff import load_handoff
    from coupling.stages.deposition import beams_of
    sec = ctx.scene.md
    rec = load_handoff(ctx.input_dir("md_handoff") / "handoff.json")
    th = ce.threshold(rec, sec.xi_scan_min, sec.xi_scan_max)
    xi_t = th["xi_threshold_J_m3"]
    lengths = []
    for b in beams_of(ctx.scene):
        lengths.append({"pulse_energy_uJ": b.pulse_energy * 1e6, "xi0_kJ_cm3": b.xi0 / KJCM3,
                        "channel_length_um": None if xi_t is None else b.depth_where(xi_t) * 1e6})
    rows = np.array([[s["xi_kJ_cm3"], s["rho_f_kg_m3"], s["T_f_K"],
                      np.nan if s["margin_GPa"] is None else s["margin_GPa"], float(s["open"])] for s in th["scan"]])
    ctx.write_csv("channel_end_scan.csv", ["xi_kJ_cm3", "rho_f_kg_m3", "T_f_K", "margin_GPa", "open"], rows)
    res = {"xi_threshold_kJ_cm3": None if xi_t is None else xi_t / KJCM3, "channel_lengths": lengths,
           "monotone_margin": th["monotone"], "note": th.get("note"),
           "state_at_threshold": th.get("state_at_threshold"),
           "paper": {"xi_threshold_kJ_cm3": list(_paper_beam()["xi1_channel_end_kJcm3"]),
                     "channel_length_um_E1": list(_paper_beam()["channel_end_depth_um"])},
           "inputs": {"p_residual_GPa": rec.p_residual_GPa, "Tm_K": rec.Tm_K, "Tm_source": rec.Tm_source,
                      "potential_provisional": rec.provenance.get("potential_provisional")}}
    # sensitivity to the one hand-off number the criterion assumes independent of depth
    sens = []
    for p_res in sorted({1.0, 1.8, round(rec.p_residual_GPa, 3)}):
        r2 = load_handoff({**rec.model_dump(mode="json"), "p_residual_GPa": p_res})
        x2 = ce.threshold(r2, sec.xi_scan_min, sec.xi_scan_max)["xi_threshold_J_m3"]
        sens.append({"p_residual_GPa": p_res, "xi_threshold_kJ_cm3": None if x2 is None else x2 / KJCM3,
                     "channel_length_um": [None if x2 is None else b.depth_where(x2) * 1e6 for b in beams_of(ctx.scene)]})
    res["sensitivity_p_residual"] = sens
    res["channel_radius"] = _channel_radius(ctx, rec, lengths)
    ctx.write_json("channel_end.json", res)
    return res


RADIUS_COLUMNS = ["pulse_energy_uJ", "depth_um", "xi_kJ_cm3", "r_beam_um", "rho_f_kg_m3", "T_f_K",
                  "r_channel_um", "r_void_um", "open", "in_eos_grid"]


def _channel_radius(ctx, rec, lengths) -> dict:
    """Step 5 of ``atomistic.channel_end``: radius vs depth per pulse -> csv, figure, summary."""
    from atomistic import channel_end as ce
    from coupling.stages.deposition import beams_of
    z_end = max([1100.0] + [L["channel_length_um"] or 0.0 for L in lengths])
    depths = np.arange(10.0, 1.2 * z_end + 1e-9, 20.0) * 1e-6
    rows, per_pulse = [], {}
    for b in beams_of(ctx.scene):
        prof = ce.channel_radius(rec, depths, xi_axis=b.xi_axis, r_beam=b.r_beam)
        for r in prof:
            rows.append([b.pulse_energy * 1e6, r["depth_m"] * 1e6, r["xi_J_m3"] / KJCM3, r["r_beam_m"] * 1e6,
                         r["rho_f_kg_m3"], r["T_f_K"], r["r_channel_m"] * 1e6, r["r_void_m"] * 1e6, float(r["open"]),
                         float(r["in_grid"])])
        deep = [r["r_void_m"] * 1e6 for r in prof if 100e-6 <= r["depth_m"] <= 900e-6 and r["open"]]
        at390 = min(prof, key=lambda r: abs(r["depth_m"] - 390e-6))
        per_pulse[f"{b.pulse_energy * 1e6:.1f}"] = {
            "r_void_um_390": at390["r_void_m"] * 1e6,
            "r_void_um_100_900": [min(deep), max(deep)] if deep else None,
            "open_depths_in_100_900_um": len(deep),
            "depths_extrapolated_beyond_eos_grid": int(sum(not r["in_grid"] for r in prof)),
            "depths": len(prof)}
    rows = np.array(rows)
    ctx.write_csv("channel_radius.csv", RADIUS_COLUMNS, rows)
    if ctx.is_root:
        from coupling.paper import paper_match
        beams = beams_of(ctx.scene)
        match = paper_match(beams, ctx.scene.material.name)
        paper = {k: None if i is None else beams[i].pulse_energy * 1e6 for k, i in match.items()}
        ctx.save_figure(_fig_channel_radius(rows, paper), "fig_channel_radius.png")
    return {"per_pulse": per_pulse,
            "model": "mass conservation of the heated column expanded to the residual pressure "
                     "(atomistic.channel_end step 5); walls fixed while it cools"}


def _fig_channel_radius(rows, paper: dict | None = None):
    """``paper``: pulse energies (µJ) of the scene's pulses that are the paper's E1 / E2; the
    paper's measurements are drawn for those only."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from coupling.paper import not_shown, paper_data
    pd = paper_data()
    paper = paper or {"E1": None, "E2": None}
    fig, ax = plt.subplots(figsize=(9.5, 4.8))
    for E, c in zip(sorted(set(rows[:, 0])), ("tab:blue", "k")):
        m = rows[:, 0] == E
        ax.plot(rows[m, 1], rows[m, 7], "-", color=c, lw=2, label=f"open void r_void, E = {E:.1f} µJ")
        ax.plot(rows[m, 1], rows[m, 6], "--", color=c, lw=1, label=f"channel filled with hot fluid r_c, E = {E:.1f} µJ")
    m = rows[:, 0] == rows[0, 0]
    ax.plot(rows[m, 1], rows[m, 3], ":", color="grey", lw=1, label="beam radius r_b (Eq. 3): the heated column")
    if paper["E2"] is not None:
        ax.axhline(pd["fig4d"]["radius_deep_um"], color="tab:red", lw=2, alpha=0.6,
                   label=f"paper (E2): radius ≈ {pd['fig4d']['radius_deep_um']} µm (Fig. 4D)")
    if paper["E1"] is not None:
        ax.axhline(pd["fig3b"]["xi1_diameter_um"] / 2, color="tab:orange", ls="--",
                   label=f"paper (E1): diameter ≈ {pd['fig3b']['xi1_diameter_um']} µm (Fig. 3B)")
        z0, z1 = pd["beam"]["channel_end_depth_um"]
        ax.axvspan(z0, z1, color="tab:orange", alpha=0.15, label=f"paper (E1): channel ends at {z0:g}–{z1:g} µm")
    if paper["E1"] is None and paper["E2"] is None:
        ax.text(0.01, 0.95, not_shown(), transform=ax.transAxes, fontsize=7)
    ax.set_xlabel("depth z (µm)")
    ax.set_ylabel("radius (µm)")
    ax.set_ylim(0.0, None)
    ax.set_title("Channel radius from the MD hand-off: hot column expanded to the residual pressure")
    n_out = int(np.sum(rows[:, 9] < 0.5))
    if n_out:
        ax.text(0.01, 0.01, f"{n_out} of {len(rows)} points: the expansion left the MD EOS grid "
                "(P(ρ, e) extrapolated)", transform=ax.transAxes, fontsize=7, color="tab:red")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    return fig
