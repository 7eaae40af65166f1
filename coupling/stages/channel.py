"""Stage ``channel``: the axisymmetric (r, z) channel model (continuum.solid.channel) under one pulse.

Scene table ``[channel]`` (all optional)::

    [channel]
    pulse = -1                  # index into [beam].pulse_energies (-1 = the last, ξ2 in the paper's scenes)
    depth = "60 um"             # the modelled part of the channel below the free surface (a roller below)
    outer_radius = "40 um"      # far radial boundary (Lysmer dashpot + the elastic exterior's stiffness)
    t_end = "3.5 ns"
    field_times = ["0.5 ns", "1 ns", "2 ns", "3.5 ns"]
    n_history = 400
    erosion = true              # the crater's ejecta leave the mesh (continuum.solid.channel.Crater)
    rezone = true               # the ALE rezone of the wall layer (continuum.solid.channel_rezone)
    preset = "fast"             # resolution (CHANNEL_PRESETS); absent: [resolution] preset

With ``[effects] deposition_profile`` (on by default, as for the slice) the channel runs on the slice's
end-state hot channel: the wall starts at the melt radius r_m(z) of the Gaussian deposition (Eq. 4),
every wall segment carries the slice's hot-channel piston at its depth (its condensed, crushable stop;
the vapour's E_drive in the gas column), the crystal outside r_m is heated by the profile's tail.
Without it the wall starts at the beam radius r_b(z) (Eq. 3), each wall segment carries ξ(z) on the
axis (Eq. 4) as a top-hat gas with the liquid stop. The hot channel's gas is the quasi-1D gas
column open to vacuum at the mouth (the piston contract of the slice: ``[slice.piston]`` and the MD hand-off with effects.md_piston, the same ``PistonParams``);
the material is the ONE model with the scene's effects (strength, damage, thermal_softening).

Outputs: ``channel_profile.csv`` (``depth_um,r_final_um,r_max_um``: at each row boundary of the
mesh the final wall — with erosion the remaining matter's inner boundary, the ejecta still in
flight taken out (``final_wall``) — its final depth below the original surface, its final radius,
and the largest radius of the wall at that row boundary), ``channel.json`` (cells, ranks, steps, wall
time, energy terms, vented and ejected mass, crater depth), ``fig_channel.png`` (final and
largest wall radius vs depth; the paper's near-surface ξ2 points of Fig. 4D when the beam is the
paper's; the slice's r_final at its depths when the ``radius_vs_depth`` output is in the run) and
``channel_fields.xdmf`` + ``.h5`` (ParaView time series: displacement, velocity, pressure, von
Mises stress, damage, melt, eroded).
"""
from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field, field_validator

from coupling.context import StageContext
from coupling.errors import SceneError, scene_keys
from coupling.registry import STRICT, register_key_notes, register_section, register_validator, stage
from coupling.units import Length, Time, int_between, positive

KJCM3 = 1e9

# preset -> ChannelSettings: elements per initial wall radius at the wall and at the surface
# (n_wall; h_surf = h_wall), radial and axial grading, largest radial / axial element, CFL number.
CHANNEL_PRESETS = {
    "fast": dict(n_wall=3.0, grading=1.1, h_max=2e-6, grading_z=1.1, h_zmax=2e-6, cfl=0.5),
    "standard": dict(n_wall=4.0, grading=1.08, h_max=1.5e-6, grading_z=1.08, h_zmax=1.5e-6, cfl=0.5),
    "converged": dict(n_wall=6.0, grading=1.06, h_max=1e-6, grading_z=1.06, h_zmax=1e-6, cfl=0.5),
}


class ChannelSection(BaseModel):
    model_config = STRICT
    pulse: int = -1
    depth: positive(Length) = "60 um"
    outer_radius: positive(Length) = "40 um"
    t_end: positive(Time) = "3.5 ns"
    field_times: list[Time] = Field(default_factory=lambda: ["0.5 ns", "1 ns", "2 ns", "3.5 ns"])
    n_history: int_between(10, 100000) = 400
    erosion: bool = True
    rezone: bool = True         # the ALE rezone of the wall layer (continuum.solid.channel_rezone)
    shear_viscosity: Literal["off", "tensor", "edge"] = "off"   # with the rezone: the molten wall's shear viscosity
    hourglass_viscosity: bool = False                            # with the rezone: its hourglass resistance
    preset: Literal["fast", "standard", "converged"] | None = None
    accuracy_levels: list[float] | None = None     # n_wall of `xcav study accuracy --model channel`

    @field_validator("field_times")
    @classmethod
    def _times(cls, v):
        if any(not (math.isfinite(t) and t >= 0) for t in v):
            raise ValueError("times >= 0, e.g. ['1 ns', '5 ns']")
        return sorted(v)

    @field_validator("accuracy_levels")
    @classmethod
    def _levels(cls, v):
        if v is not None and (len(v) < 2 or any(not (math.isfinite(x) and 1.0 <= x <= 64.0) for x in v)):
            raise ValueError("at least two element counts per wall radius, each between 1 and 64")
        return v


register_section("channel", ChannelSection)

SCENE_KEYS = {"material name": "material.name", "ChannelProblem.r_out": "channel.outer_radius",
              "ChannelProblem.z_max": "channel.depth", "ChannelMesh.r_out": "channel.outer_radius",
              "ChannelMesh.z_max": "channel.depth"}
_SECTIONS = ("beam", "material", "effects", "resolution", "slice", "channel")


def channel_settings(scene, **over):
    from continuum.solid.channel import ChannelSettings
    name = scene.channel.preset or scene.resolution.preset
    kw = dict(CHANNEL_PRESETS[name])
    kw.update(over)
    kw.setdefault("rezone_wall", bool(scene.channel.rezone))
    kw.setdefault("shear_viscosity", scene.channel.shear_viscosity)
    kw.setdefault("hourglass_viscosity", bool(scene.channel.hourglass_viscosity))
    return ChannelSettings(n_history=scene.channel.n_history, **kw)


def channel_problem(scene, beam, mat: dict, piston, **kw):
    """The channel problem of the scene under ``beam``: wall r_b(z), ξ(z) on the axis, the gas
    column, the scene's effects on the ONE material model; ``kw`` other ``ChannelProblem`` fields."""
    from dataclasses import replace
    from continuum.solid.channel import ChannelProblem
    from continuum.solid.problem import solid_material
    from coupling.stages.slice import _effects
    eff = _effects(scene)
    if not eff.get("unloading", True):
        piston = replace(piston, unloading=False)
    sec = scene.channel
    model = solid_material(mat, eff)
    if eff.get("deposition_profile", False):
        # the slice's end-state hot channel (coupling.stages.slice.slice_problem): the Gaussian across the
        # beam with the 1/e radius r_1e(z) = r_b(z)/√ln 2 (Eq. 4), the channel's thermochemistry of the ONE
        # model; the wall starts at its melt radius r_m(z) (ChannelProblem derives it)
        from continuum.solid.hotcore import core_thermo
        wall = dict(r_1e=beam.r_1e_at, hot_channel=core_thermo(mat, model))
    else:
        wall = dict(r_wall=beam.r_beam)
    args = dict(material=model, piston=piston, xi=beam.xi_axis, **wall,
                z_max=float(sec.depth), r_out=float(sec.outer_radius), gas_column=True,
                erosion=bool(sec.erosion), t_end=float(sec.t_end),
                artificial_viscosity=bool(eff.get("viscosity", True)))
    args.update(kw)
    return ChannelProblem(**args)


def _beam(scene, mat):
    from coupling.beam import Beam
    n = len(scene.beam.pulse_energies)
    i = scene.channel.pulse
    if not -n <= i < n:
        raise SceneError("channel.pulse", i, f"an index into beam.pulse_energies (0..{n - 1}, or -{n}..-1)")
    return Beam.from_scene(scene.beam, mat, i % n)


def validate(scene, planned) -> None:
    """The pulse index, the piston parameters and the channel problem (the solver's own checks,
    mapped to scene keys), the mesh (wall inside the domain), before any stage runs."""
    from continuum.materials import load_material
    mat = load_material(scene.material.name)
    beam = _beam(scene, mat)
    if scene.effects.md_piston and "md_handoff" not in planned:
        raise SceneError("effects.md_piston", True, "needs the md_handoff output (add it to [run] outputs)")
    with scene_keys(SCENE_KEYS, scene):
        from continuum.solid.piston import piston_params
        piston = piston_params(mat, {k: v for k, v in scene.slice.piston.model_dump().items() if v is not None})
        pb = channel_problem(scene, beam, mat, piston)
        st = channel_settings(scene)
        from continuum.solid.channel import mesh_nodes
        mesh_nodes(pb, st)


register_validator("channel", validate)
register_key_notes({"channel.pulse": "an index into beam.pulse_energies (0 … n−1, or −n … −1 from the end)",
                    "channel.depth": "> 0", "channel.outer_radius": "> 0 and > the beam radius + one element",
                    "channel.t_end": "> 0", "channel.field_times": "each ≥ 0",
                    "channel.accuracy_levels": "≥ 2 values, each 1 … 64 elements per wall radius"})


def profile_numbers(res) -> dict:
    """The paper's near-surface statements as numbers from a run: the final wall radius within
    1 µm of the surface (min, max over the wall nodes there), at 21 µm, at 10 µm, whether it
    decreases from the surface to 21 µm (r(≤1 µm) mean > r(10 µm) > r(21 µm))."""
    z, r = final_wall(res)
    order = np.argsort(z)
    z, r, rmax = z[order], r[order], res.r_max[order]
    near = z <= 1e-6
    out = {"r_final_0_1um_um": [float(r[near].min() * 1e6), float(r[near].max() * 1e6)] if near.any() else None,
           "r_final_1um_um": float(np.interp(1e-6, z, r) * 1e6)}
    for zz in (10e-6, 21e-6, 60e-6):
        if z[-1] >= zz:
            out[f"r_final_{zz*1e6:.0f}um_um"] = float(np.interp(zz, z, r) * 1e6)
            out[f"r_max_{zz*1e6:.0f}um_um"] = float(np.interp(zz, z, rmax) * 1e6)
    if near.any() and "r_final_21um_um" in out:
        rs = float(r[near].mean() * 1e6)
        out["decreasing_0_21um"] = bool(rs > out["r_final_10um_um"] > out["r_final_21um_um"])
    return out


def final_wall(res) -> tuple[np.ndarray, np.ndarray]:
    """(z, r) of the final wall at each row boundary of the mesh (the order of ``res.x_wall``): with
    erosion the remaining matter's inner boundary, the crater's ejecta still in flight taken out
    (``ChannelResult.boundary_end``, ``Crater.end_state``): at each row boundary the node of the
    narrower of the two rows; without erosion the wall nodes' final positions."""
    if res.boundary_end is None:
        return res.x_wall[-1, :, 1], res.r_final
    b = res.boundary_end                                  # (n_rows, 2 (top, bottom), 2 (r, z))
    n = len(b)
    cand = np.full((n + 1, 2, 2), np.inf)
    cand[:-1, 0] = b[:, 0]
    cand[1:, 1] = b[:, 1]
    cand[~np.isfinite(cand[:, :, 0])] = np.inf
    pick = np.argmin(cand[:, :, 0], axis=1)
    x = cand[np.arange(n + 1), pick]
    gone = ~np.isfinite(x[:, 0])                          # both rows wholly in flight: the live wall node
    x[gone] = res.x_wall[-1][gone]
    return x[:, 1], x[:, 0]


def wall_radius_at(res, depth: float) -> np.ndarray:
    """(n_hist,) the wall radius at this reference depth (linear between the wall nodes), vs time."""
    Z = res.X_wall[:, 1]
    o = np.argsort(Z)
    return np.array([np.interp(depth, Z[o], x[o, 0]) for x in res.x_wall])


def paper_near_surface() -> dict:
    """The paper's ξ2 near-surface channel (Fig. 4D red points; coupling/data/paper_lif.toml [fig4d]):
    depths (µm) and wall radii (µm) = half the reported widths."""
    from coupling.paper import paper_data
    f = paper_data()["fig4d"]
    w = [float(x) for x in f["width_near_surface_um"]]
    return {"depth_um": [0.0, float(f["near_surface_depth_um"])], "radius_um": [0.5 * x for x in w]}


def _figure(res, beam, paper: bool, slice_rows, validity):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from coupling.paper import not_shown
    from coupling.validity import stamp
    z, r_fin = final_wall(res)
    z = z * 1e6
    o = np.argsort(z)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(z[o], r_fin[o] * 1e6, "-", color="tab:blue",
            label="channel (r, z): final wall radius" + (" (ejecta in flight out)" if res.boundary_end is not None
                                                         else ""))
    ax.plot(z[o], res.r_max[o] * 1e6, "--", color="tab:blue", alpha=0.6, label="channel (r, z): largest wall radius")
    ax.plot(res.X_wall[:, 1] * 1e6, res.X_wall[:, 0] * 1e6, ":", color="0.5", label="initial wall (beam radius)")
    if slice_rows:
        ax.plot([r["depth_um"] for r in slice_rows], [r["r_final_um"] for r in slice_rows], "s", color="tab:green",
                label="depth slice: r_final")
    if paper:
        ps = paper_near_surface()
        ax.plot(ps["depth_um"], ps["radius_um"], "o", color="tab:red", ms=8, label="paper Fig. 4D (ξ2, half width)")
    else:
        ax.text(0.02, 0.02, not_shown(), transform=ax.transAxes, fontsize=7)
    ax.set_xlabel("depth below the surface (µm)")
    ax.set_ylabel("wall radius (µm)")
    ax.set_title(f"channel, ξ0 = {beam.xi0 / KJCM3:.0f} kJ/cm³, t = {res.t[-1] * 1e9:.1f} ns")
    ax.set_ylim(bottom=0.0)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    stamp(fig, validity)
    return fig


def _write_fields(path, res):
    from coupling.fields import write_xdmf_series
    steps = [(f["t"], {"displacement_r_m": f["u"][:, 0], "displacement_z_m": f["u"][:, 1],
                       "velocity_r_m_s": f["v"][:, 0], "velocity_z_m_s": f["v"][:, 1]},
              {"pressure_Pa": f["pressure"], "von_mises_Pa": f["von_mises"], "damage": f["damage"],
               "melt": f["melt"], "eroded": f["eroded"]}, f["X"]) for f in res.fields]
    units = {"displacement_r_m": "m", "displacement_z_m": "m", "velocity_r_m_s": "m/s", "velocity_z_m_s": "m/s",
             "pressure_Pa": "Pa", "von_mises_Pa": "Pa", "damage": "1", "melt": "1", "eroded": "1"}
    return write_xdmf_series(path, res.X_nodes, res.quads_ccw(), "quad", steps, units,
                             note="axisymmetric channel, each frame on its reference (r, z) nodes (the wall-layer "
                                  "rezone moves them); displacement gives the current shape")


def run_scene(scene, handoff=None, progress=None, settings_over=None):
    """Run the scene's channel (one rank: the crater bookkeeping is serial); returns (result, beam)."""
    from mpi4py import MPI
    from continuum.materials import load_material
    from continuum.solid.channel import run_channel
    from coupling.stages.slice import _piston
    mat = load_material(scene.material.name)
    beam = _beam(scene, mat)
    piston = _piston(scene, mat, handoff)
    pb = channel_problem(scene, beam, mat, piston, output_times=tuple(scene.channel.field_times))
    st = channel_settings(scene, **(settings_over or {}))
    return run_channel(pb, st, comm=MPI.COMM_SELF, progress=progress), beam


VALIDITY = ["the crater's ejecta leave the mesh as eroded cells (failed, leaving faster than 2 σ_spall/(ρ0 c0), "
            "connected to the vacuum through failed cells, inverting or thinned to a sheet); no rezoning of the wall "
            "cells unless [channel] rezone (the ALE rezone of the wall layer, first-order remap; at ξ2 the run then stops at "
            "4.55 ns below the crater's floor, during the expansion; with [channel] shear_viscosity = \"tensor\" at 10.03 ns, "
            "not robust: docs/CHANNEL.md); no slow stage (r_final is the radius at t_end, not the "
            "frozen channel's); the final wall is the remaining matter's inner boundary with the ejecta still in "
            "flight taken out (failed cells leaving faster than the detachment speed, connected to the vacuum; "
            "Crater.end_state); the gas column does not follow the wall's axial displacement; a roller below the "
            "modelled depth (the depth slice's plane strain)"]
HOT_VALIDITY = ("the slice's end-state hot channel (effects.deposition_profile): the wall starts at the melt radius "
                "r_m(z), each segment carries the channel's condensed, crushable stop, the gas column the vapour's "
                "E_drive in the area open to it (A − A_off), the tail heats the crystal at t = 0; the crack band of the "
                "slice's spall cracks is not in the channel's general 3×3 path (local criterion)")
TOPHAT_VALIDITY = ("no Gaussian deposition (effects.deposition_profile = false): the top-hat gas in the beam radius "
                   "with the liquid stop of the old piston contract, no tail heating")


@stage(produces=("channel",), needs=("md_handoff?", "radius_vs_depth?"), sections=_SECTIONS)
@scene_keys(SCENE_KEYS)
def channel(ctx: StageContext) -> dict:
    from coupling.paper import paper_match
    scene = ctx.scene
    comm = ctx.comm
    out = None
    if comm.rank == 0:
        def prog(t, t_end, text):
            ctx.progress(min(int(1000 * t / t_end), 1000), 1000, text)
        res, beam = run_scene(scene, ctx.inputs.get("md_handoff"), prog)
        paper = paper_match([beam], scene.material.name)["E2"] is not None
        z, r_fin = final_wall(res)
        o = np.argsort(z)
        ctx.write_csv("channel_profile.csv", ["depth_um", "r_final_um", "r_max_um"],
                      np.column_stack([z[o] * 1e6, r_fin[o] * 1e6, res.r_max[o] * 1e6]))
        E = res.energy
        ctx.write_csv("channel_history.csv", ["t_ns", "r_1um_um", "r_21um_um", "piston_work_J", "kinetic_J",
                                              "internal_J", "remap_J"],
                      np.column_stack([res.t * 1e9, wall_radius_at(res, 1e-6) * 1e6, wall_radius_at(res, 21e-6) * 1e6,
                                       E["piston_work"], E["kinetic"], E["internal"], E["remap"]]))
        pist = res.info["piston"]
        ero = res.info.get("erosion") or {}
        terms = {k: float(E[k][-1]) for k in ("piston_work", "kinetic", "internal", "boundary_outflow", "damping",
                                              "stress_work")}
        for k in ("ejecta_kinetic", "ejecta_internal"):
            if k in E:
                terms[k] = float(E[k][-1])
        xi0 = beam.xi0 / KJCM3
        slice_rows = [r for r in ((ctx.inputs.get("radius_vs_depth") or {}).get("rows") or [])
                      if abs(r.get("xi0_kJcm3", -1) - xi0) < 1e-6 * xi0]
        hot = bool(scene.effects.deposition_profile)
        validity = list(VALIDITY) + [HOT_VALIDITY if hot else TOPHAT_VALIDITY]
        if scene.effects.slow_stage:
            validity.append("effects.slow_stage is the slice's: the channel has no slow stage (mechanical stage only)")
        out = {"xi0_kJcm3": xi0, "depth_um": float(scene.channel.depth) * 1e6, "t_end_ns": float(res.t[-1] * 1e9),
               "cells": int(res.info["n_cells"]), "ranks": 1, "steps": int(res.info["n_steps"]),
               "wall_time_s": float(res.info["wall_time_s"]),
               "timers_s": {k: float(v) for k, v in res.info["timers_s"].items()},
               "energy_J": terms, "energy_balance_error": float(E["balance_error"]),
               "mechanical_balance_error": float(E["mechanical_error"]),
               "vented_mass_kg": float(pist.get("vented_mass_kg", 0.0)),
               "vented_energy_J": float(pist.get("vented_energy_J", 0.0)),
               "gas_mass0_kg": float(pist.get("gas_mass0_kg", 0.0)),
               "ejecta_mass_kg": float(ero.get("ejecta_mass_kg", 0.0)), "cells_eroded": int(ero.get("cells_eroded", 0)),
               "crater_depth_um": float(ero.get("crater_depth_m", 0.0)) * 1e6,
               "crater_radius_um": float(ero.get("crater_radius_m_reference", 0.0)) * 1e6,
               "h_wall_um": float(res.info["h_wall"]) * 1e6,
               "rezones": int((res.info.get("rezone") or {}).get("n_rezone", 0)),
               "shear_viscosity_heat_J": float(res.info.get("shear_viscosity_J", 0.0)),
               "remap_energy_J": float(E["remap"][-1]),
               "preset": scene.channel.preset or scene.resolution.preset,
               "piston_contract": pist.get("contract"), "piston_kind": pist.get("kind"),
               **({"hot_channel_surface": pist["hot_channel_surface"], "hot_channel_bottom": pist["hot_channel_bottom"]}
                  if "hot_channel_surface" in pist else {}),
               **profile_numbers(res), "paper_beam": paper, "validity": validity}
        if paper:
            out["paper_near_surface"] = paper_near_surface()
        ctx.write_json("channel.json", out)
        fig = _figure(res, beam, paper, slice_rows, validity)
        ctx.save_figure(fig, "fig_channel.png")
        if res.fields:
            _write_fields(ctx.path("channel_fields.xdmf"), res)
    out = comm.bcast(out, root=0)
    return out
