"""Stage ``crater_thresholds``: the paper's Fig. 6 (2D HD, Baer–Nunziato) crater / cavity thresholds.

Sweeps ξ over ``[crater] xi`` with the heated-column problem of :mod:`continuum.bn.crater`
(rectangular beam of radius ``beam_radius``, no decay in r or z, low-pressure gas above,
symmetry on the axis, zero-gradient outflow elsewhere) and writes

* ``crater_sweep.csv`` — ``xi_kJcm3,crater,cavity,crater_depth_um,crater_radius_um,
  spall_depth_um,min_pressure_GPa`` (one row per ξ);
* ``crater.json`` — ``xi_crater_kJcm3``, ``xi_cavity_kJcm3`` (lowest swept ξ showing each);
* ``fig6a.png`` (structure, α_LiF, at ``t_end`` for the ξ nearest 14 and 28 kJ/cm³),
  ``fig6bc.png`` (pressure maps at 0.04 and 0.08 ns for the crater-threshold run),
  ``fig6de.png`` (z–t pressure on the axis, r–t pressure at z = −``probe_depth``);
* ``bn_fields.xdmf`` + ``bn_fields.h5`` — time series of α, p, ρ, u_r, u_z, failure flag for ParaView
  (SI, the unit in each name; at most ``[crater] xdmf_frames`` snapshots).

Grid and domain (:func:`crater_domain`, a function of the resolved scene only, so that the stage's
cache key and ``xcav validate --toml`` describe the run):

* ``[crater] n_r`` and ``n_z`` given (both, or neither): that grid, on the table's domain, each of
  ``r_max``, ``z_extent``, ``gas_layer`` as given or else the paper's 5 µm × 30 µm with 2 µm of gas
  (:func:`paper_domain`; the paper's 500 × 300 cells are ``scenes/fig6.toml``);
* not given: ``[resolution] preset`` selects the cells, square, of
  :data:`continuum.bn.crater.CRATER_PRESETS` (fast / standard / converged = 20 / 10 / 5 nm, chosen
  from the accuracy study, docs/BN_CALIBRATION.md), on the table's domain if any of ``r_max``,
  ``z_extent``, ``gas_layer`` is given (the others the paper's), else on the domain the presets were
  measured on, :data:`continuum.bn.crater.PRESET_DOMAIN` (2 µm × 4 µm with 0.5 µm of gas: standard
  = 200 × 400 cells; square 10 nm cells on the paper's 30 µm column would be 1.5 M cells).

"Given" is a resolved value that is not None, so ``xcav validate --toml`` (which writes the resolved
scene) and the stage cache key describe the same grid.

Material numbers: ``continuum/data/lif.toml`` [bn], [calibrated.bn] (see continuum.bn).
"""
from __future__ import annotations

import math

import numpy as np
from typing import Literal

from pydantic import BaseModel, field_validator

from coupling.errors import SceneError, given, scene_keys
from coupling.context import StageContext
from coupling.registry import STRICT, register_key_notes, register_section, register_validator, stage
from coupling.units import EnergyDensity, Length, Pressure, Time, between, fmt_si, int_between, positive

KJCM3 = 1e9


def _paper_thresholds():
    """(xi_crater, xi_cavity) in kJ/cm3 as the paper reports them (coupling/data/paper_lif.toml [fig6])."""
    from coupling.paper import paper_data
    f6 = paper_data()["fig6"]
    return float(f6["xi_crater_kJcm3"]), float(f6["xi_cavity_kJcm3"])


class CraterSection(BaseModel):
    model_config = STRICT
    xi: list[EnergyDensity] = ["10.5 kJ/cm^3", "14 kJ/cm^3", "17.5 kJ/cm^3", "21 kJ/cm^3",
                               "24.5 kJ/cm^3", "28 kJ/cm^3"]
    n_r: int_between(8, 20000) | None = None     # both absent: the [resolution] preset's grid (crater_domain)
    n_z: int_between(8, 20000) | None = None
    r_max: positive(Length) | None = None         # absent: the paper's 5 um x 30 um, 2 um of gas (paper_domain),
    z_extent: positive(Length) | None = None      # or, with the preset's grid and none of the three given, the
    gas_layer: positive(Length) | None = None     # presets' domain (continuum.bn.crater.PRESET_DOMAIN)
    beam_radius: positive(Length) = "205 nm"
    t_end: positive(Time) = "0.5 ns"
    gas_pressure: positive(Pressure) = "101325 Pa"
    order: int_between(1, 2) = 2       # MUSCL: the non-local damage law and K are calibrated with it (docs/BN_CALIBRATION.md)
    rk: int_between(1, 3) = 3
    workers: int_between(1, 64) = 1     # processes, one xi each
    cfl: between(float, 0.0, 0.5, "a Courant number in (0, 0.5]", lo_open=True) = 0.4
    kernel: Literal["numba", "reference"] = "numba"
    probe_depth: positive(Length) = "0.15 um"
    snapshot_times: list[positive(Time)] = ["0.04 ns", "0.08 ns"]
    xdmf_frames: int_between(1, 1000) = 6   # snapshots written to bn_fields.xdmf (evenly spread, t_end last)
    failure: Literal["tuler-butcher", "stress"] = "tuler-butcher"   # loss-of-continuity law (continuum.bn.crater)
    accuracy_grids: list[list[int]] | None = None   # [[n_r, n_z], ...] of `xcav study accuracy --model crater`
                                                    # (None: the scene grid / 4, / 2, / 1; coupling.studies.crater_accuracy)

    @field_validator("xi")
    @classmethod
    def _xi(cls, v):
        if not v or any(not (math.isfinite(x) and x > 0) for x in v):
            raise ValueError("a non-empty list of positive energy densities, e.g. ['14 kJ/cm^3']")
        return sorted(v)

    @field_validator("accuracy_grids")
    @classmethod
    def _grids(cls, v):
        if v is not None and (len(v) < 2 or any(len(g) != 2 or not all(8 <= n <= 20000 for n in g) for g in v)):
            raise ValueError("at least two [n_r, n_z] pairs, each an integer between 8 and 20000")
        return v


register_section("crater", CraterSection)
register_key_notes({"resolution.preset": "also the crater's square cells (20 / 10 / 5 nm) where [crater] n_r, n_z "
                                         "are not given (coupling.stages.crater.crater_domain)",
                    "crater.n_r": "given with n_z; absent (both): the [resolution] preset's grid",
                    "crater.n_z": "given with n_r; absent (both): the [resolution] preset's grid",
                    "crater.r_max": "absent: 5 um (the paper's), or 2 um with the preset's grid when no domain key is given",
                    "crater.z_extent": "absent: 30 um (the paper's), or 4 um with the preset's grid when no domain key is given",
                    "crater.xi": "a non-empty list, each > 0 (sorted)",
                    "crater.gas_layer": "< z_extent, a whole number of z-cells (z_extent / n_z); absent: 2 um, or 0.5 um "
                                        "with the preset's grid when no domain key is given",
                    "crater.beam_radius": "< r_max", "crater.snapshot_times": "each ≤ t_end",
                    "crater.accuracy_grids": "at least two [n_r, n_z] pairs, each 8 … 20000; absent: the grid / 4, / 2, / 1"})


# the crater solver's names of the [crater] inputs it checks itself -> scene keys
SCENE_KEYS = {"CraterSetup.gas_layer": "crater.gas_layer"}


_DOMAIN_KEYS = ("r_max", "z_extent", "gas_layer")
GAS_LAYER = 2e-6     # gas above the surface on the paper's domain (ours: the paper does not give it)


def paper_domain() -> dict:
    """The paper's BN domain (Methods: 5 µm along the radius, 30 µm along the axis;
    coupling/data/paper_lif.toml [fig6] domain_um) with :data:`GAS_LAYER` of the gas, in m."""
    from coupling.paper import paper_data
    r, z = paper_data()["fig6"]["domain_um"]
    return {"r_max": float(r) * 1e-6, "z_extent": float(z) * 1e-6, "gas_layer": GAS_LAYER}


def crater_domain(scene) -> dict:
    """Grid and domain of the crater run (see the module notes): ``{"nr", "nz", "r_max",
    "z_extent", "gas_layer", "source"}`` (m), ``source`` = "scene" (the table's grid) or
    "preset <name>" ([resolution] preset's square cells, :func:`continuum.bn.crater.preset_grid`).
    Reads the resolved values only (never what the file spelled out)."""
    from continuum.bn.crater import PRESET_DOMAIN, preset_grid
    sec = scene.crater
    if (sec.n_r is None) != (sec.n_z is None):
        key, other = ("crater.n_z", "n_r") if sec.n_z is None else ("crater.n_r", "n_z")
        raise SceneError(key, "absent", f"given together with crater.{other} (= {sec.n_r if sec.n_z is None else sec.n_z}), "
                                        "or both absent for the [resolution] preset's grid")
    given_dom = {k: getattr(sec, k) for k in _DOMAIN_KEYS if getattr(sec, k) is not None}
    pd = paper_domain()
    dom = {k: float(given_dom.get(k, pd[k])) for k in _DOMAIN_KEYS}
    if sec.n_r is not None:
        return dict(dom, nr=int(sec.n_r), nz=int(sec.n_z), source="scene")
    if not given_dom:
        dom = dict(PRESET_DOMAIN)
    name = scene.resolution.preset
    nr, nz = preset_grid(name, dom["r_max"], dom["z_extent"])
    if min(nr, nz) < 8:
        raise SceneError("resolution.preset", name,
                         f"a preset whose cells give the crater at least 8 x 8 cells on its domain (here {nr} x {nz}); "
                         "or give crater.n_r and crater.n_z")
    return dict(dom, nr=nr, nz=nz, source=f"preset {name}")


def base_setup(sec: CraterSection, dom: dict):
    """The crater problem of the scene's [crater] table on the grid and domain ``dom``
    (:func:`crater_domain`, the one rule for both). The
    cross-field checks of the domain are here; the solver checks that the surface sits on a cell
    face, SCENE_KEYS maps its error."""
    from continuum.bn.crater import CraterSetup
    if dom["gas_layer"] >= dom["z_extent"]:
        raise SceneError("crater.gas_layer", fmt_si(dom["gas_layer"], "length"),
                         f"less than crater.z_extent = {fmt_si(dom['z_extent'], 'length')}")
    if sec.beam_radius >= dom["r_max"]:
        raise SceneError("crater.beam_radius", fmt_si(sec.beam_radius, "length"),
                         f"less than crater.r_max = {fmt_si(dom['r_max'], 'length')}")
    snaps = tuple(sorted(set(list(sec.snapshot_times) + [sec.t_end])))
    return CraterSetup(xi=sec.xi[0], nr=int(dom["nr"]), nz=int(dom["nz"]), r_max=dom["r_max"],
                       z_extent=dom["z_extent"], gas_layer=dom["gas_layer"], beam_radius=sec.beam_radius, t_end=sec.t_end,
                       gas_pressure=sec.gas_pressure, cfl=sec.cfl, rk=sec.rk, order=sec.order,
                       kernel=sec.kernel, snapshot_times=snaps, probe_depth=sec.probe_depth, failure=sec.failure)


def validate(scene, planned) -> None:
    """What the crater stage checks, before any stage runs: the domain (``base_setup``), the free
    surface on a cell face (the solver's own test), the snapshots inside the run."""
    from continuum.bn.crater import surface_on_cell_face
    sec = scene.crater
    dom = crater_domain(scene)
    with scene_keys(SCENE_KEYS, scene):
        base_setup(sec, dom)
    if not surface_on_cell_face(dom["gas_layer"], dom["z_extent"], dom["nz"]):
        src = "" if dom["source"] == "scene" else f", n_z = {dom['nz']} from [resolution] {dom['source']}"
        raise SceneError("crater.gas_layer", given(scene, "crater.gas_layer", fmt_si(dom["gas_layer"], "length")),
                         f"a whole number of z-cells (z_extent / n_z = {fmt_si(dom['z_extent'] / dom['nz'], 'length')}"
                         f"{src}), so the surface sits on a cell face")
    late = [t for t in sec.snapshot_times if t > sec.t_end]
    if late:
        raise SceneError("crater.snapshot_times", given(scene, "crater.snapshot_times", fmt_si(late[0], "time")),
                         f"each ≤ crater.t_end ({fmt_si(sec.t_end, 'time')})")


register_validator("crater_thresholds", validate)


def _nearest(xis, target):
    return min(xis, key=lambda x: abs(x - target))


@stage(produces=("crater_thresholds",), sections=("crater", "material", "resolution"))
@scene_keys(SCENE_KEYS)
def crater_thresholds(ctx: StageContext) -> dict:
    from continuum.bn.crater import thresholds

    sec = ctx.scene.crater
    dom = crater_domain(ctx.scene)
    base = base_setup(sec, dom)
    xis = list(sec.xi)
    pc, pv = _paper_thresholds()
    keep = {_nearest(xis, pc * KJCM3), _nearest(xis, pv * KJCM3)}
    import time
    t0 = time.perf_counter()
    rows, runs = _sweep(ctx, xis, base, tuple(keep), sec.workers)
    sweep_wall = time.perf_counter() - t0
    xc, xv = thresholds(rows)
    cols = ["xi_kJcm3", "crater", "cavity", "crater_depth_um", "crater_radius_um", "spall_depth_um",
            "min_pressure_GPa"]
    table = np.array([[float(r[c]) for c in cols] for r in rows])
    ctx.write_csv("crater_sweep.csv", header=cols, rows=table)
    summary = {"xi_crater_kJcm3": xc, "xi_cavity_kJcm3": xv,
               "spall_depth_um_at_crater_threshold": next((r["spall_depth_um"] for r in rows
                                                           if xc is not None and r["xi_kJcm3"] == xc), None),
               "paper_xi_crater_kJcm3": pc, "paper_xi_cavity_kJcm3": pv,
               "grid": [base.nr, base.nz], "grid_from": dom["source"],
               "domain_um": [base.r_max * 1e6, base.z_extent * 1e6, base.gas_layer * 1e6],
               "cell_nm": [base.r_max / base.nr * 1e9, base.z_extent / base.nz * 1e9], "sweep_wall_s": sweep_wall, "workers": sec.workers,
               "run_wall_s": [float(r["wall_s"]) for r in rows],
               "filler_energy_removed_frac": [float(r["filler_energy_removed_frac"]) for r in rows],
               "n_positivity_fixes": int(sum(r["n_fixes"] for r in rows)),
               "failure": sec.failure,
               "spall_strength_Pa": rows[0]["sigma"] if sec.failure == "stress" else None,
               "damage_sigma0_Pa_lambda_K": rows[0]["damage"]}
    ctx.write_json("crater.json", summary)
    # the run at the crater threshold (or the one nearest 14 kJ/cm3) drives Fig. 6B–E (rank 0 holds
    # the kept runs and writes the files)
    xi_thr = xc * KJCM3 if xc is not None else _nearest(xis, pc * KJCM3)
    if ctx.is_root:
        if xi_thr not in runs:
            from continuum.bn.crater import CraterSetup, run_crater
            r = run_crater(CraterSetup(**{**base.__dict__, "xi": xi_thr}))
            r.pop("solver", None)
            runs[xi_thr] = r
        _figures(ctx, runs, xi_thr, sec, xc, xv)
        _xdmf(ctx, runs[xi_thr], sec.xdmf_frames, xi_thr)
    ctx.checkpoint()
    return summary


def _sweep(ctx, xis, base, keep, workers):
    """The ξ sweep over the run's MPI ranks: rank k runs every size-th ξ (with its share of the
    ``workers`` processes); every rank gets all rows, rank 0 the kept runs (the figures' data).
    One rank: ``continuum.bn.crater.sweep`` as it is."""
    from continuum.bn.crater import sweep
    comm = ctx.comm
    if comm.size == 1:
        return sweep(xis, base, progress=ctx.progress, keep=keep, workers=workers)
    mine = xis[comm.rank::comm.size]
    rows_m, runs_m = sweep(mine, base, progress=ctx.progress, keep=keep,
                           workers=max(1, workers // comm.size)) if mine else ([], {})
    got = comm.allgather(dict(zip(mine, rows_m)))
    by_xi = {xi: row for d in got for xi, row in d.items()}
    kept = comm.gather(runs_m, root=0)
    runs = {xi: r for d in kept for xi, r in d.items()} if ctx.is_root else {}
    return [by_xi[xi] for xi in xis], runs


def _signed_map(ax, x, y, p_GPa, shading):
    """Pressure map on a colour scale symmetric about zero (tension blue, compression red)."""
    lim = max(abs(p_GPa).max(), 1e-3)
    return ax.pcolormesh(x, y, p_GPa, cmap="RdBu_r", vmin=-lim, vmax=lim, shading=shading)


def _figures(ctx, runs, xi_thr, sec, xc=None, xv=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    um = 1e6
    # Fig. 6A: structure (LiF volume fraction) at t_end, ξ ≈ 14 and ≈ 28
    xs = sorted(runs)
    fig, axes = plt.subplots(len(xs), 1, figsize=(6, 2.6 * len(xs)), squeeze=False)
    for ax, xi in zip(axes[:, 0], xs):
        r = runs[xi]
        snap = r["snaps"][max(r["snaps"])]
        m = ax.pcolormesh(r["rf"] * um, r["zf"] * um, snap["alpha_s"], cmap="gray", vmin=0, vmax=1, shading="flat")
        f = np.ma.masked_where(~snap["failed"], np.ones_like(snap["alpha_s"]))
        ax.pcolormesh(r["rf"] * um, r["zf"] * um, f, cmap="autumn", alpha=0.35, shading="flat")
        ax.set_xlim(0, 2.0)
        ax.set_ylim(-3.0, 1.0)
        ax.set_title(f"ξ = {xi / KJCM3:.1f} kJ/cm³, t = {max(r['snaps']) * 1e9:.2f} ns (orange: failed)")
        ax.set_xlabel("r (µm)")
        ax.set_ylabel("z (µm)")
        fig.colorbar(m, ax=ax, label="α LiF")
    fmt = lambda x: "none swept" if x is None else f"{x:g}"  # noqa: E731
    fig.suptitle(f"model: ξ_crater = {fmt(xc)}, ξ_cavity = {fmt(xv)} kJ/cm³;  paper: "
                 "{:g}, {:g} kJ/cm³".format(*_paper_thresholds()), fontsize=9)
    fig.tight_layout()
    ctx.save_figure(fig, "fig6a.png")
    # Fig. 6B, C: pressure maps at the snapshot times of the threshold run
    r = runs[xi_thr]
    ts = [t for t in sorted(r["snaps"]) if t < max(r["snaps"])] or sorted(r["snaps"])
    fig, axes = plt.subplots(1, len(ts), figsize=(5 * len(ts), 4), squeeze=False)
    for ax, t in zip(axes[0], ts):
        m = _signed_map(ax, r["rf"] * um, r["zf"] * um, r["snaps"][t]["p"] / 1e9, "flat")
        ax.set_xlim(0, 1.0)
        ax.set_ylim(-1.5, 0.5)
        ax.set_title(f"p at t = {t * 1e9:.2f} ns, ξ = {xi_thr / KJCM3:.1f} kJ/cm³")
        ax.set_xlabel("r (µm)")
        ax.set_ylabel("z (µm)")
        fig.colorbar(m, ax=ax, label="p (GPa)")
    fig.tight_layout()
    ctx.save_figure(fig, "fig6bc.png")
    # Fig. 6D, E: z–t on the axis, r–t at the probe depth
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    T = r["t"] * 1e9
    m = _signed_map(a1, r["zc"] * um, T, r["p_axis"] / 1e9, "nearest")
    a1.set_xlim(-3, 0.5)
    a1.set_xlabel("z (µm), r = 0")
    a1.set_ylabel("t (ns)")
    a1.set_title("z–t pressure on the axis")
    fig.colorbar(m, ax=a1, label="p (GPa)")
    m = _signed_map(a2, r["rc"] * um, T, r["p_row"] / 1e9, "nearest")
    a2.set_xlim(0, 2)
    a2.set_xlabel(f"r (µm), z = {r['z_probe'] * um:.2f} µm")
    a2.set_title("r–t pressure")
    fig.colorbar(m, ax=a2, label="p (GPa)")
    fig.tight_layout()
    ctx.save_figure(fig, "fig6de.png")


# the snapshot arrays of the BN run and their units (SI); bn_fields.xdmf names them with the unit
XDMF_FIELDS = {"alpha_s": ("alpha_s", "1"), "p": ("p_Pa", "Pa"), "rho": ("rho_kg_m3", "kg/m^3"),
               "ur": ("u_r_m_s", "m/s"), "uz": ("u_z_m_s", "m/s"), "failed": ("failed", "1")}


def xdmf_times(times, frames: int) -> list:
    """At most ``frames`` of the snapshot ``times``, evenly spread, the last (t_end) always kept."""
    ts = sorted(times)
    if len(ts) <= frames:
        return ts
    idx = np.unique(np.round(np.linspace(len(ts) - 1, 0, frames)).astype(int))
    return [ts[i] for i in sorted(idx)]


def _xdmf(ctx, run, frames: int, xi: float):
    """Snapshots of the threshold run as an XDMF + HDF5 time series on the quads of the (r, z) grid
    (``coupling.fields``): x = r, y = z in m, t in s, at most ``[crater] xdmf_frames`` snapshots."""
    from coupling.fields import write_xdmf_series

    rf, zf = run["rf"], run["zf"]
    R, Z = np.meshgrid(rf, zf)
    pts = np.column_stack([R.ravel(), Z.ravel()])
    nr = len(rf) - 1
    nz = len(zf) - 1
    jj, ii = np.meshgrid(np.arange(nz), np.arange(nr), indexing="ij")
    p0 = (jj * (nr + 1) + ii).ravel()
    quads = np.column_stack([p0, p0 + 1, p0 + nr + 2, p0 + nr + 1])
    steps = [(t, {}, {XDMF_FIELDS[k][0]: np.asarray(run["snaps"][t][k], dtype=float).ravel() for k in XDMF_FIELDS})
             for t in xdmf_times(run["snaps"], frames)]
    if ctx.is_root:
        write_xdmf_series(ctx.path("bn_fields.xdmf"), pts, quads, "quad", steps,
                          units={name: unit for name, unit in XDMF_FIELDS.values()},
                          note=f"Baer-Nunziato crater run at xi = {xi / KJCM3:.4g} kJ/cm^3; "
                               "x = r, y = z (surface at z = 0)")
