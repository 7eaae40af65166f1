"""Stages ``radius_vs_depth`` and ``history``: the DOLFINx depth-slice cavity model.

Scene table ``[slice]`` (all optional)::

    [slice]
    depths = ["50 um", "100 um", ...]     # radius_vs_depth sweep (every pulse of [beam])
    history_depths = ["390 um"]           # history: r(t), v(t), p(t), energies, fields
    history_pulse = -1                    # index into [beam].pulse_energies (-1 = last, ξ2)
    outer_radius = "40 um"
    field_times = ["1 ns", "5 ns", "20 ns", "40 ns"]
    t_relax = "30 ns"                     # simulated time after the cavity pressure has dropped
    [slice.piston]                        # optional overrides of continuum.solid.piston.PistonParams
    gamma = 1.75
    p_residual = "0 GPa"
    ...

Effects (``[effects]``): strength, damage, thermal_softening (melting), artificial_viscosity,
unloading, md_piston (take γ, residual pressure, unloading speed from the MD hand-off record).
Resolution presets (``[resolution] preset``) set the wall element size, grading and CFL number.

Outputs: ``radius_vs_depth.csv`` (xi0_kJcm3, depth_um, r_final_um, r_max_um, t_rmax_ns,
damage_radius_um, melt_radius_um), ``fig4d.png``; ``history_z{depth}um.csv``, ``fig4c.png`` and
``fields_z{depth}um.xdmf`` + ``.h5`` (radial fields at ``field_times``, ParaView, SI with the
unit in each name); ``fig4c.png`` is the first history depth's r, v, p and energy panels. Depths of a sweep are
distributed over the MPI ranks of ``ctx.comm``; each finished depth is memoised.
r_final is the void-equivalent cavity radius at the end (:func:`continuum.solid.slice.cavity_radius`):
a wall layer shed into the cavity is debris, not wall. The innermost node's end radius and
velocity are in summary.json (``r_wall_node_um``, ``v_end_m_s``); in the history ``r_um``, ``v_m_s`` are
that node's and ``r_cavity_um`` the void-equivalent radius.
"""
from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field, field_validator

from coupling.errors import SceneError, given, scene_keys
from coupling.context import StageContext
from coupling.registry import STRICT, register_effects, register_key_notes, register_section, register_validator, stage
from coupling.units import Density, Length, Pressure, Time, Velocity

KJCM3 = 1e9

# preset -> (elements per initial cavity radius at the wall, grading ratio, largest element, CFL),
# as chosen by the accuracy-vs-cost study (coupling/studies/slice_accuracy.py, result in
# coupling/data/slice_accuracy/presets.json, 390 µm, ξ2, ladder n_wall 2..64 + half levels): r_final
# error vs the finest run (n_wall 64; observed order 0.57 < 1, so no Richardson reference — the
# extrapolation at that order puts the finest run itself 0.9 % off): fast 3.7 %, standard 1.9 %
# (≤ 2 %), converged 0.45 % (≤ 0.5 %). Read from that file so the study's choice is the one
# used; the constants are the same numbers, used if it is missing.
PRESETS = {
    "fast": dict(n_wall=3.0, grading=1.12, h_max=1e-6, cfl=0.6),
    "standard": dict(n_wall=8.0 * 2 ** 0.5, grading=1.0 + 0.06 / 2 ** 0.5, h_max=1e-6 / 2 ** 0.5, cfl=0.5),
    "converged": dict(n_wall=32.0, grading=1.015, h_max=0.25e-6, cfl=0.5),
}


def _load_presets():
    import json
    from pathlib import Path
    p = Path(__file__).resolve().parents[1] / "data" / "slice_accuracy" / "presets.json"
    try:
        data = json.loads(p.read_text())["presets"]
        for name in PRESETS:
            PRESETS[name] = {k: float(data[name][k]) for k in ("n_wall", "grading", "h_max", "cfl")}
    except (OSError, KeyError, ValueError, TypeError):
        pass


_load_presets()


class PistonSection(BaseModel):
    model_config = STRICT
    gamma: float | None = None
    p_residual: Pressure | None = None
    c_rarefaction: Velocity | None = None
    tau: Time | None = None
    t_delay0: Time | None = None
    liquid_stop: bool | None = None
    rho_liquid: Density | None = None
    K_liquid: Pressure | None = None


class SlowSection(BaseModel):
    """The slow stage (effects.slow_stage): heat conduction with latent heat, coupled to the solid,
    until the hot channel has frozen."""
    model_config = STRICT
    t_max: Time = "3 us"                       # longest slow stage after the mechanical stage
    tensile_strength: Pressure | None = None   # cavitation strength of the melt (None: the MD hand-off's
                                               # with effects.md_piston, else the material data's σ(T))
    # the landed wall: "held" = quasi-static dynamic relaxation (inertia x 100, damping 2 ns; the wall held
    # like the paper's rigid-walled Fig. 5B MD), "free" = the solid's true inertia, undamped (the cracked
    # zone springs back onto the cooling channel; docs/ENDSTATE.md §6). No measurement decides between them.
    wall: Literal["held", "free"] = "held"

    @field_validator("t_max")
    @classmethod
    def _pos(cls, v):
        if not (math.isfinite(v) and v > 0):
            raise ValueError("must be > 0")
        return v

    @field_validator("tensile_strength")
    @classmethod
    def _nonneg(cls, v):
        if v is not None and not (math.isfinite(v) and v >= 0):
            raise ValueError("must be >= 0")
        return v


class SliceSection(BaseModel):
    model_config = STRICT
    depths: list[Length] = Field(default_factory=lambda: ["390 um"])
    history_depths: list[Length] = Field(default_factory=lambda: ["390 um"])
    history_pulse: int = -1
    outer_radius: Length = "40 um"
    field_times: list[Time] = Field(default_factory=lambda: ["1 ns", "5 ns", "20 ns", "40 ns"])
    t_relax: Time = "30 ns"
    piston: PistonSection = Field(default_factory=PistonSection)
    slow: SlowSection = Field(default_factory=SlowSection)

    @field_validator("depths", "history_depths")
    @classmethod
    def _depths(cls, v):
        if not v:
            raise ValueError("give at least one depth")
        if any(not math.isfinite(z) or z < 0 for z in v):
            raise ValueError("depths must be >= 0")
        return v

    @field_validator("outer_radius", "t_relax")
    @classmethod
    def _pos(cls, v):
        if not (math.isfinite(v) and v > 0):
            raise ValueError("must be > 0")
        return v


register_section("slice", SliceSection)
register_effects(
    {"strength": True, "damage": True, "thermal_softening": True, "artificial_viscosity": True,
     "unloading": True, "md_piston": False, "deposition_profile": True, "slow_stage": True},
    {"strength": "J2 strength of the cold crystal (continuum.material)",
     "damage": "tensile damage: no tension, granular strength after cracking",
     "thermal_softening": "yield falls with temperature and vanishes on melting",
     "artificial_viscosity": "linear + quadratic shock viscosity",
     "unloading": "cavity pressure drops after the depth-dependent delay",
     "md_piston": "piston and melt parameters from the MD hand-off record",
     "deposition_profile": "Gaussian deposition across the beam (Eq. 4): the completely molten matter is the "
                           "hot channel, the tail heats the crystal (off: top-hat of the beam radius)",
     "slow_stage": "heat conduction with latent heat coupled to the solid until the channel has frozen"})

_SECTIONS = ("beam", "material", "effects", "resolution", "slice")


def _effects(scene) -> dict:
    e = scene.effects
    return {"strength": e.strength, "damage": e.damage, "melting": e.thermal_softening,
            "viscosity": e.artificial_viscosity, "unloading": e.unloading,
            "deposition_profile": e.deposition_profile, "slow_stage": e.slow_stage}


# The solver's names of its inputs -> the scene keys that set them (coupling.errors.scene_keys turns
# the solver's InputError into a SceneError). Only what a scene sets one to one: the initial cavity
# radius and ξ are derived from [beam] (Eq. 3, 4) and stay in the solver's terms if refused.
SCENE_KEYS = {"material name": "material.name", "SliceProblem.r_out": "slice.outer_radius",
              "SlowStage.t_max": "slice.slow.t_max", "SlowStage.tensile_strength": "slice.slow.tensile_strength",
              **{f"PistonParams.{k}": f"slice.piston.{k}" for k in PistonSection.model_fields}}
SWEEP_SCENE_KEYS = {**SCENE_KEYS, "SliceProblem.depth": "slice.depths"}
HISTORY_SCENE_KEYS = {**SCENE_KEYS, "SliceProblem.depth": "slice.history_depths"}

# The MD hand-off's quantities (effects.md_piston), each used where its meaning belongs (the one
# place where a hand-off quantity gets its continuum name):
# * gamma_eff, the hot fluid's adiabatic exponent (isochoric heating of bulk cells) -> the γ law of
#   the vapour (PistonParams.gamma);
# * rho_hot_kg_m3 · c_hot_m_s², the hot fluid's adiabatic bulk modulus -> the stiffness of the hot
#   channel's condensed matter (PistonParams.K_liquid);
# * melt_tensile_strength (σ(T)) -> the cavitation strength of the condensed channel in the slow
#   stage (SlowStage.tensile_strength);
# * p_residual_Pa, the fluid's pressure once the MD's radial flow has stopped, is a state of the
#   fluid, not a law: reported beside the slice's own channel pressure (md_check in the result).
MD_PISTON = {"gamma": "gamma_eff", "K_liquid": "rho_hot_kg_m3 * c_hot_m_s**2"}


def md_piston_overrides(rec) -> dict:
    """The ``PistonParams`` overrides of a hand-off record (``atomistic.handoff.HandoffRecord``), SI."""
    return {"gamma": float(rec.gamma_eff), "K_liquid": float(rec.rho_hot_kg_m3) * float(rec.c_hot_m_s) ** 2}


def md_tensile_strength(rec) -> tuple:
    """The melt's cavitation strength σ(T) of a hand-off record, ((T_K, σ_Pa), ...)."""
    pts = sorted((float(p.T_K), float(p.sigma_GPa) * 1e9) for p in rec.melt_tensile_strength_GPa)
    return tuple(pts)


def _handoff(scene, handoff):
    if not scene.effects.md_piston:
        return None
    if not handoff:
        raise SceneError("effects.md_piston", True, "needs the md_handoff output (add it to [run] outputs)")
    from atomistic.handoff import load_handoff
    return load_handoff(handoff)


def _piston(scene, mat, handoff):
    from continuum.solid.piston import piston_params
    over = {k: v for k, v in scene.slice.piston.model_dump().items() if v is not None}
    src = {k: "scene [slice.piston]" for k in over}
    rec = _handoff(scene, handoff)
    if rec is not None:
        md = {k: v for k, v in md_piston_overrides(rec).items() if k not in over}
        over.update(md)
        src.update({k: f"MD hand-off ({MD_PISTON[k]})" for k in md})
    return piston_params(mat, over, src)


def slow_stage(scene, mat: dict, handoff, use_handoff: bool = True) -> tuple:
    """The slow stage's physics (``continuum.solid.problem.SlowStage``) and where each number came
    from: conductivities from the material data; the melt's cavitation strength from the scene,
    else the MD hand-off (effects.md_piston), else the material data's σ(T). ``use_handoff=False``:
    the scene check before any stage ran (no record yet; the record's values are checked when read)."""
    from continuum.solid.problem import SlowStage
    th, liq = mat["thermal"], mat["liquid"]
    sec = scene.slice.slow
    src = {"k_solid_300": "material [thermal] k_solid_300", "k_liquid": "material [thermal] k_liquid"}
    rec = _handoff(scene, handoff) if use_handoff else None
    if sec.tensile_strength is not None:
        ts, src["tensile_strength"] = ((1000.0, float(sec.tensile_strength)),), "scene [slice.slow]"
    elif rec is not None:
        ts, src["tensile_strength"] = md_tensile_strength(rec), "MD hand-off (melt_tensile_strength_GPa)"
    else:
        ts = tuple(zip(map(float, liq["tensile_strength_T"]), map(float, liq["tensile_strength"])))
        src["tensile_strength"] = "material [liquid] tensile_strength"
    return SlowStage(k_solid_300=float(th["k_solid_300"]), k_liquid=float(th["k_liquid"]),
                     tensile_strength=ts, t_max=float(sec.t_max)), src


def validate(scene, planned) -> None:
    """What the slice stages check, before any stage runs (registered for both): the piston
    parameters and the slice problem at the deepest depth of every pulse (the solver's own checks,
    mapped to scene keys), the MD hand-off the piston reads, the history pulse and field times."""
    from continuum.materials import load_material
    from coupling.units import fmt_si
    sl = scene.slice
    if scene.effects.md_piston and "md_handoff" not in planned:
        raise SceneError("effects.md_piston", True, "needs the md_handoff output (add it to [run] outputs)")
    n = len(scene.beam.pulse_energies)
    if not -n <= sl.history_pulse < n:
        raise SceneError("slice.history_pulse", sl.history_pulse,
                         f"an index into beam.pulse_energies (0..{n - 1}, or -{n}..-1 from the end)")
    bad = [t for t in sl.field_times if not (math.isfinite(t) and t >= 0)]
    if bad:
        raise SceneError("slice.field_times", given(scene, "slice.field_times", fmt_si(bad[0], "time")),
                         "times ≥ 0, e.g. ['1 ns', '5 ns']")
    from continuum.solid.piston import piston_params
    mat = load_material(scene.material.name)
    with scene_keys(SCENE_KEYS, scene):
        # the scene's own overrides (an MD hand-off's, if any, are checked when the record is read)
        piston = piston_params(mat, {k: v for k, v in sl.piston.model_dump().items() if v is not None})
        _settings(scene)
        z_deep = max(list(sl.depths) * ("radius_vs_depth" in planned) + list(sl.history_depths) * ("history" in planned)
                     or [0.0])
        for beam in _beams(scene, mat):       # r_b grows with depth (Eq. 3): the deepest slice decides
            _problem(scene, beam, z_deep, mat, piston, slow=slow_stage(scene, mat, None, use_handoff=False)[0])


register_validator("radius_vs_depth", validate)
register_validator("history", validate)
register_key_notes({"slice.depths": "each ≥ 0", "slice.history_depths": "each ≥ 0",
                    "slice.history_pulse": "an index into beam.pulse_energies (0 … n−1, or −n … −1 from the end)",
                    "slice.outer_radius": "> 0 and > 1.5 × the beam radius r_b(z) at the deepest depth",
                    "slice.field_times": "each ≥ 0", "slice.t_relax": "> 0",
                    "slice.piston.gamma": "> 1; absent: the default (1.75)",
                    "slice.piston.p_residual": "≥ 0; absent: 0 or the MD hand-off",
                    "slice.piston.t_delay0": "≥ 0", "slice.piston.liquid_stop": "true/false; absent: the default",
                    **{f"slice.piston.{k}": "> 0; absent: the default" for k in
                       ("c_rarefaction", "tau", "rho_liquid", "K_liquid")}})


def _beams(scene, mat):
    from coupling.beam import Beam
    return [Beam.from_scene(scene.beam, mat, i) for i in range(len(scene.beam.pulse_energies))]


def slice_problem(beam, z: float, material: dict, piston, effects: dict | None = None, slow=None, **kw):
    """The depth-slice problem at depth z under ``beam`` (a ``coupling.beam.Beam``): the beam hands
    the solver plain numbers, the absorbed energy density on the axis ξ(z) (Eq. 4), the initial
    cavity radius r_b(z) (Eq. 3) and, with the deposition profile, the 1/e radius of the Gaussian
    across, r_1e(z) = r_b(z)/√ln 2. ``material`` is the material data, ``piston`` the PistonParams,
    ``effects`` the switches (strength, damage, melting -> the material model; viscosity;
    unloading -> the piston law; deposition_profile, slow_stage -> the hot channel), ``slow`` the
    ``SlowStage`` (used when effects.slow_stage); ``kw`` other ``SliceProblem`` fields."""
    from dataclasses import replace
    from continuum.solid.hotcore import core_thermo
    from continuum.solid.problem import SliceProblem, solid_material
    eff = effects or {}
    if not eff.get("unloading", True):
        piston = replace(piston, unloading=False)
    model = solid_material(material, eff)
    profile = bool(eff.get("deposition_profile", False))
    use_slow = bool(eff.get("slow_stage", False)) and slow is not None
    r_b = float(beam.r_beam(z))
    return SliceProblem(material=model, piston=piston, depth=z, r_wall0=r_b, xi=float(beam.xi_axis(z)),
                        artificial_viscosity=bool(eff.get("viscosity", True)),
                        r_1e=float(beam.r_1e_at(z)) if profile else None,
                        hot_channel=core_thermo(material, model) if (profile or use_slow) else None,
                        slow=slow if use_slow else None, **kw)


def _problem(scene, beam, z, mat, piston, slow=None, **kw):
    return slice_problem(beam, z, mat, piston, _effects(scene), slow=slow, r_out=scene.slice.outer_radius,
                         t_relax=scene.slice.t_relax, **kw)


def _settings(scene):
    from continuum.solid.problem import SlowSettings, SolverSettings
    if scene.slice.slow.wall == "free":
        return SolverSettings(**PRESETS[scene.resolution.preset], slow=SlowSettings(mass_scale=1.0, damping_time=math.inf))
    return SolverSettings(**PRESETS[scene.resolution.preset])


# The paper's Fig. 4 E2/E3 show the damage at t ≈ 1.75 ns after the pulse
T_DAMAGE_PAPER = 1.75e-9


def item_row(r, beam, z) -> dict:
    """One depth's numbers (summary.json row; the CSV takes ``COLUMNS``)."""
    slow = r.info.get("slow") or {}
    hc = r.info["piston"].get("hot_channel") or {}
    return {"xi0_kJcm3": beam.xi0 / KJCM3, "depth_um": z * 1e6, "r_final_um": r.r_final * 1e6,
            "r_max_um": r.r_max * 1e6, "t_rmax_ns": r.t_rmax * 1e9,
            "damage_radius_um": r.damage_radius * 1e6, "melt_radius_um": r.melt_radius * 1e6,
            "r_mech_um": slow["r_mech"] * 1e6 if slow else None,
            "t_frozen_ns": slow["t_frozen"] * 1e9 if slow.get("t_frozen") is not None else None,
            "damage_radius_1p75ns_um": r.damage_radius_at(T_DAMAGE_PAPER) * 1e6 if len(r.t) > 1 else 0.0,
            "r_b_um": r.info["r_b"] * 1e6, "r_beam_um": float(beam.r_beam(z)) * 1e6,
            "r_channel_um": hc.get("r_core_m", 0.0) * 1e6 if hc else None,
            "r_condensed_um": hc.get("r_condensed_m", 0.0) * 1e6 if hc else None,
            "v_end_m_s": float(r.v_wall[-1]),
            "r_liquid_um": (r.info["piston"]["r_liquid_m"] * 1e6
                            if r.info["piston"].get("liquid_stop") else None),
            "r_wall_node_um": r.info["r_wall_node_end"] * 1e6,
            "energy_error": r.energy["balance_error"], "wall_time_s": r.info["wall_time_s"],
            "n_steps": r.info["n_steps"], "stopped": r.info["stopped"],
            "fed": slow.get("fed"), "cavitated": slow.get("cavitated"),
            "T_channel_mech_K": slow.get("T_channel_mech_K"), "timers_s": r.info.get("timers_s")}


def _run_item(scene, beam, z, mat, piston, slow=None) -> dict:
    from continuum.solid.slice import run_slice
    from mpi4py import MPI
    r = run_slice(_problem(scene, beam, z, mat, piston, slow=slow), _settings(scene), comm=MPI.COMM_SELF)
    return item_row(r, beam, z)


# the CSV's columns (the first seven are the contract; the slow stage's added after them)
COLUMNS = ["xi0_kJcm3", "depth_um", "r_final_um", "r_max_um", "t_rmax_ns", "damage_radius_um",
           "melt_radius_um", "r_mech_um", "t_frozen_ns", "damage_radius_1p75ns_um"]


def _setup(ctx: StageContext):
    """What both slice stages start from: scene, material data, piston parameters, beams and the
    slow stage (with where its numbers came from)."""
    from continuum.materials import load_material
    scene = ctx.scene
    mat = load_material(scene.material.name)
    handoff = ctx.inputs.get("md_handoff")
    slow, slow_src = slow_stage(scene, mat, handoff) if scene.effects.slow_stage else (None, {})
    return scene, mat, _piston(scene, mat, handoff), _beams(scene, mat), slow, slow_src


@stage(produces=("radius_vs_depth",), needs=("md_handoff?", "radius_sensitivity?"), sections=_SECTIONS)
@scene_keys(SWEEP_SCENE_KEYS)
def radius_vs_depth(ctx: StageContext) -> dict:
    scene, mat, piston, beams, slow, slow_src = _setup(ctx)
    items = [(ib, z) for ib in range(len(beams)) for z in scene.slice.depths]
    comm = ctx.comm
    mine = {}
    for k, (ib, z) in enumerate(items):
        if k % comm.size != comm.rank:
            continue
        params = {"xi0": beams[ib].xi0, "z": z, "scene": {s: _dump(getattr(scene, s)) for s in _SECTIONS},
                  "piston": {k2: v for k2, v in piston.__dict__.items() if k2 != "sources"},
                  "slow": repr(slow)}
        mine[k] = ctx.memo("slice_depth", params,
                           lambda ib=ib, z=z: _run_item(scene, beams[ib], z, mat, piston, slow))
        ctx.progress(len(mine), max(1, len(items) // comm.size), f"slice z = {z * 1e6:.0f} um")
    gathered = {}
    for d in comm.allgather(mine):
        gathered.update(d)
    rows_d = [gathered[k] for k in range(len(items))]
    rows = np.array([[np.nan if r[c] is None else r[c] for c in COLUMNS] for r in rows_d])
    ctx.write_csv("radius_vs_depth.csv", COLUMNS, rows)
    band = _band(ctx.inputs.get("radius_sensitivity"))
    if ctx.is_root:
        from coupling.paper import paper_match
        match = paper_match(beams, scene.material.name)
    validity = slice_validity(scene, rows_d)
    if ctx.is_root:
        from coupling.paper import paper_match
        from coupling.validity import stamp
        match = paper_match(beams, scene.material.name)
        fig = _fig4d(rows_d, {k: None if i is None else beams[i].xi0 / KJCM3 for k, i in match.items()}, band)
        stamp(fig, validity)
        ctx.save_figure(fig, "fig4d.png")
    return {"rows": rows_d, "effects_ran": _effects(scene), "preset": scene.resolution.preset,
            "validity": validity,
            **dict(zip(("parameters", "parameter_sources"), _provenance(piston, slow, slow_src, mat))),
            "channel_end_um": _channel_end(rows_d)}


def _provenance(piston, slow, slow_src: dict, mat: dict) -> tuple[dict, dict]:
    """(values, sources) of every piston, slow-stage and uncertain constitutive parameter the
    slices used (SI), with the same keys: where each came from (default, material data or
    [calibrated], scene, MD hand-off)."""
    from continuum.material import MaterialModel
    m = MaterialModel(mat)
    val = {f"piston.{k}": v for k, v in piston.__dict__.items() if k != "sources"}
    if slow is not None:
        val["slow.tensile_strength"] = [list(p) for p in slow.tensile_strength]   # ((T_K, σ_Pa), ...)
        val["slow.k_solid_300"], val["slow.k_liquid"] = slow.k_solid_300, slow.k_liquid
    mv = {"strength_HEL": m.HEL, "strength_viscosity": m.eta_v, "damage_spall_strength": m.spall,
          "damage_friction_coefficient": m.friction, "damage_fracture_energy": m.G_f}
    val.update({f"material.{k}": mv[k] for k in m.sources})
    src = {**{f"piston.{k}": v for k, v in piston.sources.items()},
           **{f"slow.{k}": v for k, v in slow_src.items()},
           **{f"material.{k}": v for k, v in m.sources.items()}}
    return val, src


def slice_validity(scene, rows) -> list[str]:
    """What the depth-slice answers are known to assume or miss (``coupling.validity``)."""
    e = scene.effects
    out = ["depth slice: plane strain at each depth, no flow along the channel (melt is not fed from "
           "neighbouring depths; the (r, z) channel model is where that lives)"]
    if not e.slow_stage:
        out.append("slow stage off: r_final is the cavity at the end of the mechanical stage, before the "
                   "channel has cooled and frozen")
    if not e.deposition_profile:
        out.append("deposition profile off: the beam heats a top-hat cylinder of radius r_b (Eq. 3), not "
                   "the Gaussian of Eq. 4")
    if e.slow_stage:
        out.append("slow stage, landed wall " + (
            "held (quasi-static drag, like the paper's rigid-walled Fig. 5B MD): with the cracked zone free "
            "(slice.slow.wall = \"free\") it springs back onto the cooling channel and the deep channels close"
            if scene.slice.slow.wall == "held" else
            "free (true inertia, undamped): the cracked zone follows the cooling channel; nothing in the model "
            "holds it (docs/ENDSTATE.md §6)"))
    fed = [f"{r['depth_um']:.0f} µm (ξ0 {r['xi0_kJcm3']:.0f})" for r in rows if r.get("fed")]
    if fed:
        out.append("closed where the column froze in contact with the wall without cavitating: " + ", ".join(fed))
    return out


def _closed(r) -> bool:
    """No open channel at this depth: no hot channel at all, a channel that froze before it
    cavitated (fed along the channel, Fig. 5B), or a run that stopped on closure. Without the slow
    stage: no open cavity left beyond the initial radius."""
    if r.get("r_channel_um") is not None or r.get("fed") is not None:
        return bool(r.get("fed")) or r["r_final_um"] <= 0.0 or (r.get("r_channel_um") == 0.0)
    return r["r_final_um"] <= 1.0001 * r["r_b_um"] or bool(r["stopped"])


def _channel_end(rows) -> dict:
    """Per pulse: the smallest depth beyond which no open channel remains (see ``_closed``)."""
    out = {}
    for xi0 in sorted({r["xi0_kJcm3"] for r in rows}):
        rr = sorted((r for r in rows if r["xi0_kJcm3"] == xi0), key=lambda r: r["depth_um"])
        closed = [r["depth_um"] for r in rr if _closed(r)]
        out[f"{xi0:.0f}"] = closed[0] if closed else None
    return out


def _dump(section):
    return section.model_dump() if hasattr(section, "model_dump") else section


def _fig4d(rows, paper: dict | None = None, band=None):
    """``paper``: ξ0 (kJ/cm³) of the scene's pulses that are the paper's E1 / E2 (None: not in the
    scene); the paper's measurements are drawn for those only. ``band``: per ξ0 the relative r_final
    change at the low / high ends of the cited input ranges vs depth (``_band``)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from coupling.paper import not_shown, paper_data
    pd = paper_data()
    paper = paper or {"E1": None, "E2": None}
    fig, ax = plt.subplots(figsize=(9.5, 4.8))
    colors = {}
    for xi0 in sorted({r["xi0_kJcm3"] for r in rows}, reverse=True):
        rr = sorted((r for r in rows if r["xi0_kJcm3"] == xi0), key=lambda r: r["depth_um"])
        z = np.array([r["depth_um"] for r in rr])
        c = "k" if not colors else "tab:blue"
        colors[xi0] = c
        rf = np.array([r["r_final_um"] for r in rr])
        ax.plot(z, rf, "o-", color=c, label=f"final radius, ξ0 = {xi0:.0f} kJ/cm³")
        key = f"{xi0:.0f}"
        if band and key in band:
            lo, hi = band[key]
            ax.fill_between(z, rf * (1 + np.interp(z, *lo)), rf * (1 + np.interp(z, *hi)), color=c, alpha=0.15,
                            lw=0, label="band of the cited input ranges (sensitivity study)")
        ax.plot(z, [r["r_max_um"] for r in rr], "o--", color=c, mfc="none", alpha=0.6,
                label=f"maximum radius, ξ0 = {xi0:.0f} kJ/cm³")
        if all(r.get("r_channel_um") is not None for r in rr):
            ax.plot(z, [r["r_channel_um"] for r in rr], ":", color=c, lw=0.8,
                    label="hot channel (completely molten), initial radius")
        else:
            ax.plot(z, [r["r_b_um"] for r in rr], ":", color=c, lw=0.8, label="initial radius (beam)")
    f4 = pd["fig4d"]
    if paper["E2"] is not None:
        zs = f4["near_surface_depth_um"]
        w0, w1 = f4["width_near_surface_um"]
        ax.plot([0, zs], [w0 / 2, w1 / 2], "s-", color="tab:red", label=f"paper (ξ2): radius {w0 / 2:g} → {w1 / 2:g} µm (width {w0:g} → {w1:g}), z ≤ {zs:g} µm")
        ax.axhline(f4["radius_deep_um"], color="tab:red", ls="-", lw=2, alpha=0.6,
                   label=f"paper (ξ2): radius ≈ {f4['radius_deep_um']} µm deeper")
    if paper["E1"] is not None:
        ax.axhline(pd["fig3b"]["xi1_diameter_um"] / 2, color="tab:orange", ls="--",
                   label=f"paper (ξ1): diameter ≈ {pd['fig3b']['xi1_diameter_um']} µm")
    if paper["E1"] is None and paper["E2"] is None:
        ax.text(0.01, 0.01, not_shown("paper widths"), transform=ax.transAxes, fontsize=7)
    ax.set_xlabel("depth z (µm)")
    ax.set_ylabel("cavity radius (µm)")
    ax.set_yscale("log")
    ax.set_title("Depth-slice model: cavity radius vs depth (cf. paper Fig. 4D)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------- sensitivity
class SensitivitySection(BaseModel):
    """``radius_sensitivity``: r_final at these depths with each uncertain cited input at both ends
    of its cited range, one at a time (``SENSITIVITY``); ``fig4d.png`` draws the band it gives."""
    model_config = STRICT
    depths: list[Length] = Field(default_factory=lambda: ["390 um"])
    inputs: list[str] | None = None    # None: every entry of SENSITIVITY

    @field_validator("depths")
    @classmethod
    def _depths(cls, v):
        if not v or any(not math.isfinite(z) or z < 0 for z in v):
            raise ValueError("give at least one depth >= 0")
        return v

    @field_validator("inputs")
    @classmethod
    def _known(cls, v):
        if v is not None:
            bad = [x for x in v if x not in SENSITIVITY]
            if bad or not v:
                raise ValueError(f"unknown input {bad[0] if bad else '(none)'}; allowed: {', '.join(SENSITIVITY)}")
        return v


def _set(path):
    """An edit of the material data at a dotted path ("damage.fracture_toughness")."""
    t, k = path.split(".")

    def f(mat, v):
        mat[t][k] = v
    return f


def _set_cal(name):
    def f(mat, v):
        mat.setdefault("calibrated", {})[name] = {"value": v}
    return f


def _scale_liquid(mat, f):
    mat["thermal"]["rho_liquid_a"] = mat["thermal"]["rho_liquid_a"] * f
    mat["thermal"]["rho_liquid_b"] = mat["thermal"]["rho_liquid_b"] * f


def _flat_strength(mat, v):
    mat["liquid"]["tensile_strength"] = [v for _ in mat["liquid"]["tensile_strength"]]


# name -> (what it is and where the range comes from, (low, high), how it is applied to the data)
SENSITIVITY = {
    "spall_strength": ("spall strength, Grady with K_Ic 0.2-0.3 MPa m^1/2 and 1e7-1e8 1/s (0.25-0.72 GPa)",
                       ((0.2e6, 1e7), (0.3e6, 1e8)),
                       lambda m, v: (_set("damage.fracture_toughness")(m, v[0]), _set("damage.spall_strain_rate")(m, v[1]))),
    "rate_sensitivity": ("Bingham viscosity eta of the intact crystal, cited 1e2-1e4 Pa s", (1e2, 1e4),
                         _set_cal("strength_viscosity")),
    "vapour_species": ("complete-vaporisation energy: dimer 14.80 / monomer 28.08 kJ/cm3 (NIST-JANAF)",
                       ("dimer", "monomer"), _set("vaporisation.species")),
    "melt_tensile_strength": ("cavitation strength of the melt, 0.40-0.73 GPa (CNT, MD)", (0.40e9, 0.73e9),
                              _flat_strength),
    "liquid_density": ("liquid density law (Janz 1988), +-0.63 %", (1 - 0.0063, 1 + 0.0063), _scale_liquid),
    "boiling_point": ("normal boiling point, 1946 K (CRC) - 1992 K (NIST-JANAF)", (1946.0, 1992.0),
                      _set("thermal.T_boil")),
    "melt_bulk_modulus": ("bulk modulus of the melt, 11-27 GPa", (11e9, 27e9), _set("liquid.bulk_modulus")),
    "solid_conductivity": ("conductivity of the solid, 11.3 W/(m K) at 300 K +-30 %", (7.9, 14.7),
                           _set("thermal.k_solid_300")),
    "melt_conductivity": ("conductivity of the melt, 1.0-1.7 W/(m K)", (1.0, 1.7), _set("thermal.k_liquid")),
    "HEL": ("Hugoniot elastic limit of [100] LiF, 0.1-0.5 GPa", (0.1e9, 0.5e9), _set("strength.HEL")),
    "fragment_friction": ("friction of the cracked zone's fragments, 0.38 (LiF on LiF, debris-covered, moist "
                          "air) - 0.85 (Byerlee, normal stress < 200 MPa)", (0.38, 0.85),
                          _set("damage.friction_coefficient")),
}
SENS_COLUMNS = ["input", "end", "xi0_kJcm3", "depth_um", "r_final_um", "r_final_base_um", "rel_change",
                "r_max_um", "t_frozen_ns"]


def sensitivity_rows(scene, handoff, comm, progress=None) -> list[dict]:
    """r_final at the [sensitivity] depths, both pulses, the base case and each input of
    ``SENSITIVITY`` at both ends of its range (one at a time). Runs are spread over ``comm``."""
    import copy
    from continuum.materials import load_material
    mat0 = load_material(scene.material.name)
    beams = _beams(scene, mat0)
    names = scene.sensitivity.inputs or list(SENSITIVITY)
    cases = [("base", "-", None)] + [(n, end, v) for n in names for end, v in zip(("low", "high"), SENSITIVITY[n][1])]
    jobs = [(c, ib, z) for c in cases for ib in range(len(beams)) for z in scene.sensitivity.depths]
    mine = {}
    for k, ((name, end, v), ib, z) in enumerate(jobs):
        if k % comm.size != comm.rank:
            continue
        mat = copy.deepcopy(mat0)
        if name != "base":
            SENSITIVITY[name][2](mat, v)
        slow, _ = slow_stage(scene, mat, handoff) if scene.effects.slow_stage else (None, {})
        row = _run_item(scene, beams[ib], z, mat, _piston(scene, mat, handoff), slow)
        mine[k] = {"input": name, "end": end, "value": v if not isinstance(v, tuple) else list(v), **row}
        if progress:
            progress(len(mine), max(1, len(jobs) // comm.size), f"{name} {end} z = {z * 1e6:.0f} um")
    got = {}
    for d in comm.allgather(mine):
        got.update(d)
    rows = [got[k] for k in range(len(jobs))]
    base = {(r["xi0_kJcm3"], r["depth_um"]): r["r_final_um"] for r in rows if r["input"] == "base"}
    for r in rows:
        b = base[(r["xi0_kJcm3"], r["depth_um"])]
        r["r_final_base_um"] = b
        r["rel_change"] = (r["r_final_um"] - b) / b if b > 0 else float("nan")
    return rows


def _band(sens) -> dict | None:
    """{pulse: ((z, lo), (z, hi))}: the envelope of the one-at-a-time relative changes per depth."""
    if not sens or not sens.get("rows"):
        return None
    out = {}
    rows = sens["rows"]
    for xi0 in sorted({r["xi0_kJcm3"] for r in rows}):
        zs = sorted({r["depth_um"] for r in rows if r["xi0_kJcm3"] == xi0})
        lo = [min([0.0] + [r["rel_change"] for r in rows if r["xi0_kJcm3"] == xi0 and r["depth_um"] == z
                           and math.isfinite(r["rel_change"])]) for z in zs]
        hi = [max([0.0] + [r["rel_change"] for r in rows if r["xi0_kJcm3"] == xi0 and r["depth_um"] == z
                           and math.isfinite(r["rel_change"])]) for z in zs]
        out[f"{xi0:.0f}"] = ((zs, lo), (zs, hi))
    return out


def write_sensitivity(rows, write_csv, save_figure) -> None:
    """sensitivity.csv and sensitivity.png (a tornado chart per pulse) of ``sensitivity_rows``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    table = [[r["input"], r["end"], r["xi0_kJcm3"], r["depth_um"], r["r_final_um"], r["r_final_base_um"],
              r["rel_change"], r["r_max_um"], np.nan if r["t_frozen_ns"] is None else r["t_frozen_ns"]]
             for r in rows]
    write_csv("sensitivity.csv", SENS_COLUMNS, table)
    pulses = sorted({r["xi0_kJcm3"] for r in rows}, reverse=True)
    fig, axes = plt.subplots(1, len(pulses), figsize=(6.0 * len(pulses), 4.6), squeeze=False)
    for ax, xi0 in zip(axes[0], pulses):
        z0 = min(r["depth_um"] for r in rows if r["xi0_kJcm3"] == xi0)
        rr = [r for r in rows if r["xi0_kJcm3"] == xi0 and r["depth_um"] == z0 and r["input"] != "base"]
        names = list(dict.fromkeys(r["input"] for r in rr))
        base = next(r["r_final_base_um"] for r in rr)
        for i, n in enumerate(names):
            for r in (x for x in rr if x["input"] == n):
                ax.barh(i, r["r_final_um"] - base, left=base, color="tab:blue" if r["end"] == "low" else "tab:red",
                        alpha=0.7)
        ax.axvline(base, color="k", lw=1)
        ax.set_yticks(range(len(names)), names, fontsize=7)
        ax.set_xlabel("final radius r_final (µm)")
        ax.set_title(f"ξ0 = {xi0:.0f} kJ/cm³, z = {z0:.0f} µm: low end (blue), high end (red)", fontsize=8)
    fig.tight_layout()
    save_figure(fig, "sensitivity.png")


register_section("sensitivity", SensitivitySection)


@stage(produces=("radius_sensitivity",), needs=("md_handoff?",), sections=_SECTIONS + ("sensitivity",))
@scene_keys(SWEEP_SCENE_KEYS)
def radius_sensitivity(ctx: StageContext) -> dict:
    rows = sensitivity_rows(ctx.scene, ctx.inputs.get("md_handoff"), ctx.comm, ctx.progress)
    write_sensitivity(rows, ctx.write_csv, ctx.save_figure)
    return {"rows": [{k: r[k] for k in SENS_COLUMNS + ["value"]} for r in rows],
            "inputs": {n: SENSITIVITY[n][0] for n in (ctx.scene.sensitivity.inputs or SENSITIVITY)}}


@stage(produces=("history",), needs=("md_handoff?",), sections=_SECTIONS)
@scene_keys(HISTORY_SCENE_KEYS)
def history(ctx: StageContext) -> dict:
    from continuum.solid.slice import run_slice
    from mpi4py import MPI
    scene, mat, piston, beams, slow, slow_src = _setup(ctx)
    try:
        beam = beams[scene.slice.history_pulse]
    except IndexError:
        raise SceneError("slice.history_pulse", scene.slice.history_pulse,
                         f"an index into beam.pulse_energies (0..{len(beams) - 1} or -1)") from None
    out = {"depths": {}, "validity": slice_validity(scene, [])}
    comm = ctx.comm
    from coupling.paper import paper_match
    from coupling.validity import stamp
    paper = paper_match([beam], scene.material.name)["E2"] is not None   # Fig. 4C is the ξ2 pulse
    for k, z in enumerate(scene.slice.history_depths):
        if k % comm.size != comm.rank:
            continue
        pb = _problem(scene, beam, z, mat, piston, slow=slow, output_times=tuple(scene.slice.field_times))
        r = run_slice(pb, _settings(scene), comm=MPI.COMM_SELF)
        tag = f"{z * 1e6:.0f}"
        E = r.energy
        cols = ["t_ns", "r_um", "v_m_s", "p_GPa", "piston_work_J_m", "kinetic_J_m", "internal_J_m",
                "boundary_outflow_J_m", "remap_J_m", "r_cavity_um", "heat_in_J_m", "damage_radius_um"]
        rows = np.column_stack([r.t * 1e9, r.r_wall * 1e6, r.v_wall, r.p_wall / 1e9, E["piston_work"],
                                E["kinetic"], E["internal"], E["boundary_outflow"], E["remap"],
                                r.r_cavity * 1e6, E["heat_in"], r.r_damage * 1e6])
        # written by the rank that ran this depth (depths are spread over the ranks)
        ctx.write_csv(f"history_z{tag}um.csv", cols, rows, any_rank=True)
        _write_fields(ctx.path(f"fields_z{tag}um.xdmf"), r.fields)
        validity = slice_validity(scene, [])
        fig = _fig4c(r, z, beam, paper)
        stamp(fig, validity)
        ctx.save_figure(fig, f"fig4c_z{tag}um.png", any_rank=True)
        if k == 0:      # the first depth (rank 0): the composite with the p(t) and energy panels
            fig = _fig4c_panels(r, z, beam, paper)
            stamp(fig, validity)
            ctx.save_figure(fig, "fig4c.png", any_rank=True)
        out["depths"][tag] = {"r_max_um": r.r_max * 1e6, "t_rmax_ns": r.t_rmax * 1e9,
                              "r_final_um": r.r_final * 1e6, "energy_error": E["balance_error"],
                              **fig4c_criteria(r), "n_steps": r.info["n_steps"],
                              "damage_radius_1p75ns_um": r.damage_radius_at(T_DAMAGE_PAPER) * 1e6,
                              "slow": r.info.get("slow"),
                              "wall_time_s": r.info["wall_time_s"], "timers_s": r.info["timers_s"]}
    merged = {}
    for d in comm.allgather(out["depths"]):
        merged.update(d)
    out["depths"] = merged
    out["effects_ran"] = _effects(scene)
    out["parameters"], out["parameter_sources"] = _provenance(piston, slow, slow_src, mat)
    return out


def fig4c_criteria(r) -> dict:
    """The paper's Fig. 4C statements as numbers: time of r_max (also when the radius first comes
    within 1 % of it, and when the wall speed first falls below 5 % of its peak, "the growth
    practically stops"), v_r < 0 in 10–20 ns, |v_r| after 30 ns relative to its peak."""
    t, v = r.t, r.v_wall
    av = np.abs(v)
    vpk = float(av.max())
    ipk = int(np.argmax(av))
    stop = np.nonzero((np.arange(len(t)) > ipk) & (av < 0.05 * vpk))[0]
    m1020 = (t >= 10e-9) & (t <= 20e-9)
    m30 = t > 30e-9
    # the radius reaches its maximum on a plateau on which the wall rings by ~0.3 %: the time of the
    # largest sample moves by ±1 ns with round-off-level changes of the input (4.7 vs 5.0 ns at 390 µm,
    # ξ2), so the time the radius first comes within 1 % of r_max is stated beside it
    near = np.asarray(r.r_wall) >= 0.99 * r.r_max      # r_max is the wall's (innermost node)
    t99 = float(t[int(np.argmax(near))]) if near.any() else float(r.t_rmax)
    return {"t_rmax_before_5ns": bool(r.t_rmax < 5e-9),
            "t_r99_ns": t99 * 1e9,
            "t_growth_stops_ns": float(t[stop[0]] * 1e9) if len(stop) else None,
            "v_negative_10_20ns": bool(np.any(v[m1020] < 0)) if m1020.any() else False,
            "v_after_30ns_over_peak": float(np.max(av[m30]) / vpk) if m30.any() else None}


def _draw_rv(ax, r, z, beam, paper: bool = True):
    """r(t) of the cavity and v_r(t) of the innermost node on ``ax`` (+ a twin axis), the paper's
    Fig. 4C time windows shaded if ``paper`` (the scene's pulse is the paper's ξ2)."""
    hot = ((getattr(r, "info", None) or {}).get("piston") or {}).get("hot_channel") is not None
    if hot:
        ax.plot(r.t * 1e9, r.r_wall * 1e6, "k-", label="cavity wall r")
        ax.plot(r.t * 1e9, r.r_cavity * 1e6, "k:", lw=0.9, label="open void (not filled by condensed matter)")
    else:
        ax.plot(r.t * 1e9, r.r_cavity * 1e6, "k-", label="cavity radius r (void-equivalent)")
        if np.max(np.abs(r.r_cavity - r.r_wall)) > 1e-3 * r.r_max:   # a wall layer broke off
            ax.plot(r.t * 1e9, r.r_wall * 1e6, "k:", lw=0.8, label="innermost node (debris)")
    ax.set_xlim(0, min(r.t[-1] * 1e9, 60.0))
    ax.set_xlabel("t (ns)")
    ax.set_ylabel("r (µm)")
    ax2 = ax.twinx()
    ax2.plot(r.t * 1e9, r.v_wall, "tab:red", lw=1, label="$v_r$ of the innermost node")
    ax2.axhline(0, color="tab:red", lw=0.5, ls=":")
    late = np.abs(r.v_wall[r.t > 1e-9]) if np.any(r.t > 1e-9) else np.abs(r.v_wall)
    vlim = 1.2 * max(float(late.max()), 1.0)
    ax2.set_ylim(-vlim, vlim)   # the first ns (shock, km/s) is off scale on purpose
    ax2.set_ylabel("$v_r$ (m/s)", color="tab:red")
    t_hi = ax.get_xlim()[1]          # the slow stage runs for µs: the spans end at the axis' end
    for x0, x1, txt in ((0, 3, "growth stops ≈3 ns"), (10, 20, "paper: v<0, sharp fall"),
                        (30, min(r.t[-1] * 1e9, t_hi), "paper: v→0")) if paper else ():
        ax.axvspan(x0, x1, color="0.85", alpha=0.4)
        ax.text(0.5 * (x0 + x1), ax.get_ylim()[1] * 0.97, txt, ha="center", va="top", fontsize=7)
    if not paper:
        from coupling.paper import not_shown
        ax.text(0.01, 0.01, not_shown("paper time windows (Fig. 4C)"), transform=ax.transAxes, fontsize=7)
    ax.set_title(f"ξ0 = {beam.xi0 / KJCM3:.0f} kJ/cm³, z = {z * 1e6:.0f} µm (cf. paper Fig. 4C)")
    return ax2


def _fig4c(r, z, beam, paper: bool = True):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.5))
    _draw_rv(ax, r, z, beam, paper)
    fig.legend(loc="center right", fontsize=8)
    fig.tight_layout()
    return fig


def _fig4c_panels(r, z, beam, paper: bool = True):
    """Fig. 4C with what the history holds besides r and v: the cavity pressure p(t) and the
    energy terms per unit length (piston work, kinetic, internal, outflow, remap)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(7.5, 10), sharex=True)
    ax2 = _draw_rv(a1, r, z, beam, paper)
    h1, l1 = a1.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    a1.legend(h1 + h2, l1 + l2, fontsize=7, loc="center right")
    a1.set_xlabel("")
    a2.plot(r.t * 1e9, r.p_wall / 1e9, "tab:purple", lw=1)
    a2.set_ylabel("cavity pressure p (GPa)")
    a2.set_yscale("symlog", linthresh=0.1)
    a2.grid(alpha=0.3)
    for name, label in (("piston_work", "piston work"), ("heat_in", "heat conducted in"), ("kinetic", "kinetic"),
                        ("internal", "internal"), ("boundary_outflow", "outflow (outer boundary)"), ("remap", "remap")):
        if name in r.energy:
            a3.plot(r.t * 1e9, np.asarray(r.energy[name]), lw=1, label=label)
    a3.set_ylabel("energy per length (J/m)")
    a3.set_xlabel("t (ns)")
    a3.legend(fontsize=7)
    a3.grid(alpha=0.3)
    a3.set_title(f"energy balance error {r.energy['balance_error']:.2g}", fontsize=8)
    fig.tight_layout()
    return fig


# the slice's cell fields and their units (SI): fields_z*.xdmf names each with its unit
FIELD_UNITS = {"sigma_rr": ("sigma_rr_Pa", "Pa"), "sigma_tt": ("sigma_tt_Pa", "Pa"), "sigma_zz": ("sigma_zz_Pa", "Pa"),
               "pressure": ("pressure_Pa", "Pa"), "rho": ("rho_kg_m3", "kg/m^3"), "eps_p": ("eps_p", "1"),
               "damage": ("damage", "1"), "T": ("T_K", "K"), "r_q": ("r_q_m", "m")}
NODE_UNITS = {"r_m": "m", "R_m": "m", "v_m_s": "m/s"}


def _write_fields(path, fields):
    """Radial fields at the chosen times as an XDMF + HDF5 time series of a line mesh (ParaView,
    ``coupling.fields``; SI, the unit in each name, time in s).

    The mesh points are the nodes at their reference radius R of the first output (x, in m); each
    time carries the current radius ``r_m`` and reference radius ``R_m`` of every node (plot over
    ``r_m``), the nodal velocity ``v_m_s`` and the cell fields (stresses, pressure, density,
    damage, T, ...). Written by the calling rank (the one that ran the depth)."""
    from coupling.fields import write_xdmf_series
    if not fields:
        return
    n = len(fields[0]["r_node"])
    cells = np.column_stack([np.arange(n - 1), np.arange(1, n)])
    steps = []
    for f in fields:
        if len(f["r_node"]) != n:
            continue
        cd = {name: np.asarray(f[k], dtype=float) for k, (name, _u) in FIELD_UNITS.items()
              if k in f and len(f[k]) == n - 1}
        pd = {"r_m": f["r_node"], "R_m": f["R_node"], "v_m_s": f["v_node"]}
        steps.append((f["t"], pd, cd))
    write_xdmf_series(path, fields[0]["R_node"][:, None], cells, "line", steps,
                      units={**NODE_UNITS, **{name: u for name, u in FIELD_UNITS.values()}},
                      note="depth slice (1D radial): x = reference radius R of the nodes")
