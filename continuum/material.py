r"""The ONE constitutive model of xcav's continuum solids: EOS, J2 strength, melting, damage.

Every continuum model (the DOLFINx depth slice, the (r, z) channel, the Baer–Nunziato crater
module for its EOS) calls this module at its quadrature points; all material numbers come from
``continuum/data/<material>.toml`` through :func:`continuum.materials.load_material`.

Usage (the interface part A of issue 3 codes against)::

    mat = MaterialModel(data=load_material("LiF"),
                        effects={"strength": True, "damage": True, "melting": True})
    state = mat.init_state(n)                  # dict of (n, ...) arrays
    sigma = mat.update(state, F_new, dt, q)    # Cauchy stress (n, 3, 3), state updated in place
    c = mat.sound_speed(state)                 # (n,) longitudinal wave speed for the CFL step
    mat.rho0, mat.K_S, mat.G                   # at rest: the solid solvers' inertia and outer boundary

The point update is compiled (numba kernels in ``continuum._material_kernel``; the general 3x3
path diagonalises b_e^tr by cyclic Jacobi rotations); no Python loop over points.
When F and b_e are diagonal at every point (1D radial slice: F = diag(∂r/∂R, r/R, 1)) the
eigen-decomposition is skipped, which is exact because the principal axes are then fixed.

Equations
---------
Units SI. η = 1 − ρ0/ρ = 1 − J, J = det F.

*EOS* (Mie–Grüneisen referenced to the Hugoniot, Γρ = Γ0 ρ0 = const)::

    P(ρ, e_v) = P_ref(η) + Γ0 ρ0 (e_v − e_ref(η)),   e_ref = P_ref η / (2 ρ0)
    P_ref = ρ0 c0² η / (1 − s η)²   (η ≥ 0: the Us = c0 + s up Hugoniot, e_ref = up²/2)
    P_ref = ρ0 c0² η                (η < 0: linear extension into tension; K_S(ρ0) = ρ0 c0²
                                     is continuous; the tension is limited by damage below)

    η above 0.95/s (P_ref ≈ 20 TPa, never reached here) uses the tangent of P_ref
    (guard of the pole at η = 1/s).
    Isentropic sound speed c_B² = (∂P/∂ρ)_e + P (∂P/∂e)_ρ / ρ².

*Energy* (specific internal energy e = e_v + W_s/ρ0, e_v the EOS ("volumetric + thermal")
part, W_s = G |dev ε_e|² the stored Hencky shear energy per reference volume)::

    ρ0 Δe_v = −(½(P_n + P_{n+1}) + q) ΔJ + D,      D ≥ 0 (plastic dissipation, below)

solved in closed form for e_v,{n+1} because P is linear in e_v (trapezoidal = second order
and time-reversible: an elastic compression/expansion cycle returns to its start energy).
D is the dissipation of the return map, read as a drop of the strength at fixed strain followed
by the strain increment at the new strength: D = G (m² − |ε_e|²) + |τ_dev,{n+1}| (|ε^tr| − m), m the old
elastic shear strain |ε_e,n| clipped to [|ε_e|, |ε^tr|]. Without a drop it is the backward-Euler
|τ_dev,{n+1}| Δγ (exact for proportional loading at constant Y); where the strength falls within a
step (melting, cracking, softening, a viscous overstress relaxing) it also turns the released stored
shear energy into heat (|τ_{n+1}| Δγ alone loses it: 19 % of the piston work with η = 200 Pa s).
With the rate-dependent strength (η > 0) the stress changes strongly within a step and the backward-Euler
form leaves a first-order gap to the trapezoidal stress work the solver books (1.2 % of the piston
work at the standard resolution, η = 100 Pa s); the dissipation is then D = ½(τ_n + τ_{n+1})·Δε − ΔW_s
(τ = 2G dev ε_e, Δε = dev ε^tr − dev ε_e,n), which closes the energy with that work, floored at 0. On
the diagonal path (the depth slice) the principal frame is fixed; on the general 3×3 path (the (r, z)
channel) the old strain enters through its projections on the trial's principal directions, which is
exact since ε^tr is diagonal there and the |ε_n|² terms cancel (``_material_kernel.trial_spectral``).
q is the artificial viscous pressure that the solver adds (−q I) to the stress; its work
heats the material here, it is *not* included in the returned stress.

*Temperature, melting* (constant c_v = c_p of the data; T on the principal isentrope
T_s = T0 exp(Γ0 η) is exact for Γρ = const)::

    e_s(η): principal isentrope, de_s/dη = Γ0 e_s + (P_ref − Γ0 ρ0 e_ref)/ρ0, e_s(0) = 0
    e_th = e_v − e_s(η),  Tm(ρ) = Tm0 (ρ0/ρ)^(2/3) exp(2 Γ0 η)  (Lindemann, SCG 1980 form)
    Tm0 such that Tm(ρ_m) = Tm,1atm = 1121 K at ρ_m, the solid's own zero-pressure density at
    1121 K (P(ρ_m, e_v(ρ_m, 1121 K)) = 0: 2430 kg/m³, Tm0 = 1416 K): the measured melting
    point is a zero-pressure one, and referencing the law at ρ0 instead let the thermally expanded
    solid melt at ≈ 935 K at zero pressure ([melting] reference = "rho0" keeps that for comparison)
    T = T_s + e_th/c_v                       below e_m = c_v (Tm − T_s)
    T = Tm   on the latent plateau e_m ≤ e_th < e_m + L   (melt fraction (e_th − e_m)/L)
    T = Tm + (e_th − e_m − L)/c_v            above;   "melted" ⇔ T ≥ Tm(ρ)

*Strength* (hyperelastic–plastic J2 in logarithmic strain, Simo 1992 CMAME 99, 61;
Simo & Hughes 1998 "Computational Inelasticity" box 9.1)::

    b_e^tr = f b_e,n fᵀ,  f = F_{n+1} F_n⁻¹,  b_e^tr = Σ λ_A² n_A⊗n_A
    ε_A = ln λ_A, dev ε: volumetric part replaced by ln J / 3 (plastic incompressibility)
    τ_dev = 2 G dev ε_e,  yield  |τ_dev| ≤ √(2/3) J Y  (i.e. √(3/2)|dev σ| ≤ Y)
    radial return: dev ε_e = dev ε^tr · min(1, √(2/3) J Y / (2 G |dev ε^tr|))   (exact for
    perfect plasticity at the given Y; Y is evaluated from the predictor P, T of the step)
    σ = Σ (τ_dev,A / J − P) n_A⊗n_A

    Y_intact = Y0 (1 − T*),  T* = (T − T0)/(Tm − T0) clipped to [0, 1]   (Johnson–Cook m = 1)
    rate dependence (optional; [strength] viscosity η, 0 = rate independent): the intact solid flows at
    the Bingham overstress σ_eq = Y_intact + 3η ε̇_p,eq (Newtonian above the yield point), backward Euler:
    ‖dev ε_e‖ = (lim + b ‖dev ε^tr‖)/(1 + b),  lim = √(2/3) J Y/(2G),  b = J η/(G Δt)
    Y0 = HEL · 2G / (K0 + 4G/3) (uniaxial-strain HEL ↔ von Mises, K0 = ρ0 c0²); Y = 0 if melted.
    Y_damaged = min(M max(P, 0), Y_intact),  M = 6 sinφ/(3 − sinφ), tanφ = μ (Drucker–Prager
    matched to Mohr–Coulomb in triaxial compression).

*Damage* (tensile cracking / spall, irreversible): a point with max principal Cauchy stress
σ_1 > σ_spall (solid or melt: cavitation) becomes damaged in that step and is recomputed with
the damaged rules: P ≥ 0 (no hydrostatic tension; expansion beyond P = 0 opens voids at
constant energy, and the fragments stay the dense matrix at P = 0: its density η_m, the root of
K0 η − Γ0 K0 η²/2 + Γ0 ρ0 e_v = 0 on the tension branch, not the bulk one, sets T, Tm and the phase),
granular strength, and a Rankine cut σ_A ≤ 0 (inactive for M ≤ 3/2, i.e.
for μ = 0.6 it only guards round-off). Damaged material carries no tension.
``state["damage"]`` is 1 when cracked; a value averaged by a conservative remap counts as damaged when
≥ 0.5 (majority rule, so that rezoning does not spread damage).

*Crack band* (optional, ``[damage] crack_band = true``; Bažant & Oh 1983, Mater. Struct. 16, 155):
the local criterion above cracks a cell at once, so the energy a crack dissipates per unit area is
σ_s² h/(2 E1), proportional to the cell size h: where cracking localises in one cell (the spall
crack normal to r at the wall when the cavity pressure drops) the outcome depends on the mesh. With
the band, a point whose σ_1 = σ_rr reaches σ_s softens: σ_rr ≤ σ_t = σ_s (1 − w), w rising linearly
with the radial opening strain to 1 at ε_f, the crack-opening strain of the cell::

    ε_f = 2 G_f / (σ_s h),   G_f = K_Ic² / E_100,   E_100 = (C11 − C12)(C11 + 2 C12)/(C11 + C12)
    Δw = Δε_rr / (ε_f − σ_s/E1)  while σ_rr = σ_t,   E1 = K0 + 4G/3 (uniaxial-strain unloading)

so that ½ σ_s ε_f h = G_f per unit crack area whatever h (K_Ic = 0.25 MPa√m from Gilman's
γ_s = 0.34 J/m², lif.toml [damage]; E_100 = 87.9 GPa from C11, C12 of Briscoe & Squire 1957:
G_f = 0.71 J/m², = 2γ_s; the characteristic length 2 G_f E1/σ_s² ≈ 1 µm, above which a cell cracks at
once as without the band). The cap acts through the pressure floor P ≥ s_rr − σ_t (the opening
works at constant energy like the cracked voids: the crack's work becomes heat). At w = 1 the point
is cracked (the damaged rules). h is the cell's current radial size (reference size × F_rr),
passed by the slice solver (``update(..., h=...)``, the fused loop's ``h_ref``). Only the crack
normal to r has a band. A hoop crack of the axisymmetric slice is a set of radial cracks smeared over
the circumference: the hoop strain u/r does not localise in a radial cell, and in the smeared-crack
approach (Bažant & Oh 1983; Rots 1988, "Computational modeling of concrete fracture", thesis, TU
Delft) the fracture energy of cracks that do not localise in one element is smeared over their
spacing normal to the cracks: here the spacing of the radial cracks, s = 2πr/N, not h. With Grady's fragment spacing s = (√24 K_Ic/(ρ0 c0 ε̇))^(2/3) = 2.0 µm
(0.9–4.3 µm over ε̇ = 1e8–1e7 1/s; Grady 1988) > 2 G_f E1/σ_s² = 1.03 µm, ε_f = 2 G_f/(σ_s s) = 1.6e-3
is below the elastic strain σ_s/E1 = 3.2e-3 (snap-back): the band over the spacing cracks at once,
which is the local criterion the hoop crack keeps (and the general 3x3 path for every crack).
While softening, ``state["damage"]`` holds w/2 (< 0.5: still intact by the majority rule). ``state["melted"]`` is the
current phase (T ≥ Tm), ``state["melted_ever"]`` the irreversible record (melt radius).

*Resolidification* (optional, ``[damage] resolidification_cracks = true``): an intact point that has
been molten (``melted_ever``) and is solid again at the end of a step is cracked in that step (the
damaged rules from then on). LiF shrinks by ΔV/V_s = ρ_s/ρ_l − 1 = 0.30–0.33 on freezing (melt
1.81 g/cm³ at Tm, Janz 1988 in lif.toml; crystal at Tm 2.35–2.40 g/cm³): refrozen melt held by the
crystal around it must take a linear strain ≈ f ΔV/(3 V_s) ≈ 0.10 f (f its melt fraction), which is
above the strain at the spall strength, σ_s/E_100 = 0.0049, for f > 0.05; and a mush near the end of
its solidification has almost no strength against restrained contraction — it hot-tears (Eskin,
Suyitno & Katgerman 2004, Prog. Mater. Sci. 49, 629; Rappaz, Drezet & Gremaud 1999, Metall. Mater.
Trans. A 30, 449). The solid cells' EOS carries no volume of fusion, so the tearing is put in as its
outcome. Without it the refrozen matter is an intact, rate-strengthened ring: at the wall of the
recollapsing slice the outermost partly molten cell (melt fraction 0.2–0.4, intact as melt) freezes
within 2–3 ns and holds the wall near r_max as an arch, or does not, depending on whether the
melt front cell cracked while solid — a cell-level switch (docs/ENDSTATE.md §6).

Material numbers (all from ``continuum/data/lif.toml``, each with its source there):
ρ0 = 2638 kg/m³, c0 = 5150 m/s, s = 1.35 (LASL compendium, Marsh 1980); Γ0 = 1.68
(thermodynamic Γ from α_V, K_S, c_p; DESIGN §4: 1.6–1.7); G = 49 GPa (VRH of C11, C12, C44,
Briscoe & Squire 1957); HEL = 0.5 GPa (upper bound, Rigg et al. 2014 "< 0.5 GPa");
c_p = 1562 J/(kg K), Tm = 1121 K at 1 atm, L = 1.044 MJ/kg (NIST); σ_spall from Grady's relation with
K_Ic = 0.25 MPa√m (Gilman 1960) — 0.43 GPa; μ = 0.6 (Byerlee 1978); crack band G_f = K_Ic²/E_100
= 0.71 J/m² (on in lif.toml).

Calibration hook: an entry ``strength_HEL``, ``damage_spall_strength`` or
``damage_friction_coefficient`` in the data file's ``[calibrated]`` table replaces the literature
value (``MaterialModel.sources`` records which one is used). None is calibrated at present.

Effects: ``strength`` off → no deviatoric stress at all (hydrodynamic), ``damage`` off → no
cracking and unlimited EOS tension, ``melting`` off → no thermal softening and no melt
(T is still reported). What is off is not computed.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np

from xcav.errors import InputError, SolverError

from continuum._material_kernel import DTV, diag_update, general_update, is_diagonal

_SQ23 = np.sqrt(2.0 / 3.0)
_EFFECT_KEYS = ("strength", "damage", "melting")


_REQUIRED = {"reference": ("rho0", "T0"), "hugoniot": ("c0", "s", "gamma0"), "elastic": ("G",),
             "thermal": ("cp", "Tm", "latent_heat_fusion"), "strength": ("HEL",),
             "damage": ("spall_strength", "friction_coefficient"), "eos": ("eta_cap_times_s",)}
_DIAG_KEYS = ("be", "sigma", "J", "rho", "e_v", "W_s", "e", "p", "eps_p", "damage", "T",
              "melt_frac", "melted", "melted_ever", "Y", "sigma_principal")

# what a compiled driver passes to the point kernels (``_material_kernel.diag_point`` /
# ``sound_speed_point``): the parameter vector, the principal-isentrope table, the effect switches,
# the floor of c_B² and the shear part 4G/(3ρ0) of the longitudinal wave speed
MaterialParams = namedtuple("MaterialParams", "prm eta_tab es_tab strength damage melting cb2_floor shear")


def grady_spall_strength(rho0: float, c: float, K_Ic: float, strain_rate: float) -> float:
    """Grady's (1988) dynamic-fragmentation spall strength of a brittle solid,
    σ_s = (3 ρ c K_Ic² ε̇)^(1/3) (J. Mech. Phys. Solids 36, 353; c the bulk sound speed)."""
    return (3.0 * rho0 * c * K_Ic * K_Ic * strain_rate) ** (1.0 / 3.0)


class MaterialModel:
    """EOS + Hencky J2 plasticity + melting + tensile damage for one material (SI)."""

    def __init__(self, data: dict, effects: dict | None = None):
        eff = {k: True for k in _EFFECT_KEYS}
        for k, v in (effects or {}).items():
            if k == "thermal_softening":  # the scene's name for the same switch
                k = "melting"
            if k in eff:
                eff[k] = bool(v)
        self.effects = eff

        missing = [f"[{t}] {k}" for t, keys in _REQUIRED.items() for k in keys
                   if k not in data.get(t, {})]
        if missing:
            raise InputError("material data", data.get("name", "?"), "a data file with " + ", ".join(missing))
        ref, hug, el, th = data["reference"], data["hugoniot"], data["elastic"], data["thermal"]
        self.rho0 = float(ref["rho0"])
        self.T0 = float(ref["T0"])
        self.c0 = float(hug["c0"])
        self.s = float(hug["s"])
        self.gamma0 = float(hug["gamma0"])
        self.G = float(el["G"])
        self.K0 = self.rho0 * self.c0 ** 2
        # small-strain adiabatic bulk modulus at rest (the solids' outer boundary: impedance
        # ρ0 c_L, c_L² = (K_S + 4G/3)/ρ0); without an [elastic] K_S the EOS's own ρ0 c0²
        self.K_S = float(el.get("K_S", self.K0))
        self.cv = float(th["cp"])
        self.Tm_1atm = float(th["Tm"])   # the measured 1-atm melting point (zero pressure)
        self.L = float(th["latent_heat_fusion"])
        cal = data.get("calibrated", {})
        self.sources = {}

        def param(table, key):
            # a [calibrated] "<table>_<key>" entry replaces the literature value (one global set)
            ck = f"{table}_{key}"
            if ck in cal:
                v = cal[ck]
                self.sources[ck] = "[calibrated]"
                return float(v["value"] if isinstance(v, dict) else v)
            self.sources[ck] = f"[{table}]"
            return float(data[table][key])

        self.HEL = param("strength", "HEL")
        has_eta = "viscosity" in data["strength"] or "strength_viscosity" in cal
        self.eta_v = param("strength", "viscosity") if has_eta else 0.0
        if not (np.isfinite(self.eta_v) and self.eta_v >= 0.0):
            raise InputError("material data [strength] viscosity", self.eta_v,
                             "a viscosity >= 0 Pa s (0: rate independent)")
        self.Y0 = self.HEL * 2.0 * self.G / (self.K0 + 4.0 * self.G / 3.0)
        cal_spall = "damage_spall_strength" in cal
        if "fracture_toughness" in data["damage"] and not cal_spall:
            dm = data["damage"]
            self.spall = grady_spall_strength(self.rho0, self.c0, float(dm["fracture_toughness"]),
                                              float(dm["spall_strain_rate"]))
            self.sources["damage_spall_strength"] = "[damage] Grady: fracture_toughness, spall_strain_rate"
        else:
            self.spall = param("damage", "spall_strength")
        self.friction = param("damage", "friction_coefficient")
        phi = np.arctan(self.friction)
        self.M_dp = 6.0 * np.sin(phi) / (3.0 - np.sin(phi))
        self.eta_cap = float(data["eos"]["eta_cap_times_s"]) / self.s
        self._g = self.gamma0 * self.rho0  # Γρ = const = ∂P/∂e at constant ρ
        self._build_isentrope()
        # the Lindemann law's reference: Tm(ρ) passes through the measured 1-atm melting point at the
        # solid's own zero-pressure density there (thermally expanded), not at ρ0 (docstring: melting)
        self.rho_melt0, self.e_solidus0 = self.zero_pressure_state(self.Tm_1atm)
        law_ref = str(data.get("melting", {}).get("reference", "zero_pressure"))
        if law_ref not in ("zero_pressure", "rho0"):
            raise InputError("material data [melting] reference", law_ref, '"zero_pressure" or "rho0"')
        eta_m = 1.0 - self.rho0 / self.rho_melt0
        self.Tm0 = (self.Tm_1atm / ((1.0 - eta_m) ** (2.0 / 3.0) * np.exp(2.0 * self.gamma0 * eta_m))
                    if law_ref == "zero_pressure" else self.Tm_1atm)
        self.melting_reference = law_ref
        dm = data["damage"]
        self.crack_band = bool(dm.get("crack_band", False)) and self.effects["damage"]
        if self.crack_band and not ("fracture_toughness" in dm and {"C11", "C12"} <= set(data["elastic"])):
            raise InputError("material data [damage] crack_band", True,
                             "[damage] fracture_toughness and [elastic] C11, C12 (G_f = K_Ic²/E_100)")
        self.G_f = self.fracture_energy(data) if self.crack_band else 0.0
        if self.crack_band:
            self.sources["damage_fracture_energy"] = "[damage] crack band: K_Ic²/E_100 (fracture_toughness, [elastic] C11, C12)"
        self.E1 = self.K0 + 4.0 * self.G / 3.0
        # matter that has been molten is cracked once it has solidified again (docstring: Resolidification)
        self.refreeze_cracks = (bool(dm.get("resolidification_cracks", False)) and self.effects["damage"]
                                and self.effects["melting"])
        self._prm = np.array([self.rho0, self.K0, self.s, self.eta_cap, self._g, self.gamma0,
                              self.T0, self.cv, self.Tm0, self.L, self.G, self.Y0, self.M_dp,
                              self.spall, self.eta_v, 0.0, self.G_f, self.E1,
                              1.0 if self.refreeze_cracks else 0.0])

    @staticmethod
    def fracture_energy(data: dict) -> float:
        """G_f = K_Ic² / E_100 (J/m²): the crack band's energy per unit crack area, from [damage]
        fracture_toughness and the [100] Young's modulus of [elastic] C11, C12."""
        el = data["elastic"]
        c11, c12 = float(el["C11"]), float(el["C12"])
        E100 = (c11 - c12) * (c11 + 2.0 * c12) / (c11 + c12)
        return float(data["damage"]["fracture_toughness"]) ** 2 / E100

    def crack_opening_strain(self, h):
        """ε_f = 2 G_f/(σ_s h) of the crack band for radial cell size h (inf where the band is off
        or h ≤ 0; a cell above the characteristic length 2 G_f E1/σ_s² cracks at once)."""
        h = np.asarray(h, dtype=float)
        with np.errstate(divide="ignore"):
            ef = np.where(h > 0.0, 2.0 * self.G_f / (self.spall * np.where(h > 0.0, h, 1.0)), np.inf)
        return np.where(ef > self.spall / self.E1, ef, self.spall / self.E1) if self.crack_band else np.full(h.shape, np.inf)

    # ------------------------------------------------------------------ EOS
    def _reference(self, eta):
        """P_ref, dP_ref/dη, e_ref, de_ref/dη on the reference curve (arrays)."""
        eta = np.asarray(eta, dtype=float)
        K0, s = self.K0, self.s
        ec = np.clip(eta, 0.0, self.eta_cap)
        den = 1.0 - s * ec
        Pc = K0 * ec / den ** 2
        dPc = K0 * (1.0 + s * ec) / (den * den * den)   # product, as in the compiled kernels
        comp = eta > 0.0
        P = np.where(comp, Pc + dPc * (eta - ec), K0 * eta)
        dP = np.where(comp, dPc, K0)
        e = P * eta / (2.0 * self.rho0)
        de = (dP * eta + P) / (2.0 * self.rho0)
        return P, dP, e, de

    def pressure(self, rho, e):
        """Mie–Grüneisen EOS pressure P(ρ, e) (no damage floor), Pa."""
        eta = 1.0 - self.rho0 / np.asarray(rho, dtype=float)
        P, _, er, _ = self._reference(eta)
        return P + self._g * (np.asarray(e, dtype=float) - er)

    def bulk_sound_speed2(self, rho, e):
        """Isentropic c_B² = (∂P/∂ρ)_e + P (∂P/∂e)_ρ / ρ², m²/s² (≤ 0 possible deep in tension)."""
        rho = np.asarray(rho, dtype=float)
        eta = 1.0 - self.rho0 / rho
        P, dP, er, der = self._reference(eta)
        p = P + self._g * (np.asarray(e, dtype=float) - er)
        return (self.rho0 * (dP - self._g * der) + self._g * p) / rho ** 2

    def _build_isentrope(self):
        # principal isentrope through (ρ0, e = 0, T0), tabulated once on η
        g0 = self.gamma0

        def branch(eta):
            P, _, er, _ = self._reference(eta)
            h = np.exp(-g0 * eta) * (P - self._g * er) / self.rho0
            cum = np.concatenate(([0.0], np.cumsum(0.5 * (h[1:] + h[:-1]) * np.diff(eta))))
            return np.exp(g0 * eta) * cum

        d = 5e-5  # uniform η grid containing η = 0: O(1) lookup in the compiled kernel
        up = np.arange(int(np.ceil(0.99 / self.s / d)) + 1) * d
        dn = -np.arange(60001) * d
        self._eta_tab = np.concatenate((dn[::-1], up[1:]))
        self._es_tab = np.concatenate((branch(dn)[::-1], branch(up)[1:]))

    def isentrope_energy(self, rho):
        """Specific energy on the principal isentrope e_s(ρ), J/kg."""
        eta = 1.0 - self.rho0 / np.asarray(rho, dtype=float)
        return np.interp(eta, self._eta_tab, self._es_tab)

    def isentrope_temperature(self, rho):
        """Temperature on the principal isentrope T_s(ρ) = T0 exp(Γ0 η) (exact for Γρ = const), K."""
        eta = 1.0 - self.rho0 / np.asarray(rho, dtype=float)
        return self.T0 * np.exp(self.gamma0 * eta)

    def melt_temperature(self, rho):
        """Lindemann melting temperature Tm(ρ) (SCG 1980 form with Γρ = const), K."""
        eta = 1.0 - self.rho0 / np.asarray(rho, dtype=float)
        return self.Tm0 * (1.0 - eta) ** (2.0 / 3.0) * np.exp(2.0 * self.gamma0 * eta)

    def zero_pressure_state(self, T: float) -> tuple[float, float]:
        """(ρ, e_v) of the solid at P = 0 and temperature T (below melting): the thermally expanded
        crystal, from the EOS and T = T_s(ρ) + (e_v − e_s(ρ))/c_v by fixed point (the expansion
        changes T_s and e_s only weakly: converges in a few iterations)."""
        rho = self.rho0
        for _ in range(100):
            e_v = float(self.isentrope_energy(rho)) + self.cv * (T - float(self.isentrope_temperature(rho)))
            rho_new = float(self.matrix_density(e_v))
            if abs(rho_new - rho) <= 1e-13 * rho:
                return rho_new, e_v
            rho = rho_new
        raise RuntimeError(f"zero_pressure_state: no convergence at T = {T} K")

    def matrix_density(self, e_v):
        """Density of the dense matrix at P = 0 for EOS energy e_v (the fragments of damaged
        material with open voids), from the tension branch of the EOS (closed form)."""
        e_v = np.asarray(e_v, dtype=float)
        a = 0.5 * self._g * self.K0 / self.rho0
        eta = (self.K0 - np.sqrt(np.maximum(self.K0 ** 2 + 4.0 * a * self._g * e_v, 0.0))) / (2.0 * a)
        return self.rho0 / (1.0 - eta)

    def thermo(self, rho, e_v, damaged=None):
        """(T, Tm, melt fraction, melted) from density and EOS energy e_v. Where ``damaged`` and
        the bulk EOS pressure is tensile (open voids), the matrix density at P = 0 is used."""
        rho = np.asarray(rho, dtype=float)
        if damaged is not None and self.effects["damage"]:
            voids = np.asarray(damaged, bool) & (self.pressure(rho, e_v) < 0.0)
            rho = np.where(voids, np.maximum(rho, self.matrix_density(e_v)), rho)
        eta = 1.0 - self.rho0 / rho
        Ts = self.T0 * np.exp(self.gamma0 * eta)
        eth = np.asarray(e_v, dtype=float) - self.isentrope_energy(rho)
        Tm = self.melt_temperature(rho)
        if not self.effects["melting"]:
            T = Ts + eth / self.cv
            return np.maximum(T, 1.0), Tm, np.zeros_like(T), np.zeros(T.shape, bool)
        em = np.maximum(self.cv * (Tm - Ts), 0.0)
        T = np.where(eth < em, Ts + eth / self.cv,
                     np.where(eth < em + self.L, Tm, Tm + (eth - em - self.L) / self.cv))
        frac = np.clip((eth - em) / self.L, 0.0, 1.0)
        return np.maximum(T, 1.0), Tm, frac, eth >= em

    def temperature(self, rho, e_v):
        return self.thermo(rho, e_v)[0]

    def hugoniot(self, up):
        """Principal Hugoniot from ρ0, e = 0, P = 0, solved numerically from the EOS.

        For each particle velocity up the Rankine–Hugoniot relations give e = up²/2 and
        P = ρ0 up²/η; the compression η is found by bisection of
        P_EOS(ρ0/(1−η), up²/2) = ρ0 up²/η.
        Returns dict(Us, P, rho, e) (arrays).
        """
        up = np.atleast_1d(np.asarray(up, dtype=float))
        e = 0.5 * up ** 2
        lo = np.full_like(up, 1e-12)
        hi = np.full_like(up, 0.999 * self.eta_cap)

        def resid(eta):
            return self.pressure(self.rho0 / (1.0 - eta), e) - self.rho0 * up ** 2 / eta

        for _ in range(200):  # vectorised bisection; resid < 0 at small η, > 0 near the cap
            mid = 0.5 * (lo + hi)
            pos = resid(mid) > 0.0
            hi = np.where(pos, mid, hi)
            lo = np.where(pos, lo, mid)
        eta = 0.5 * (lo + hi)
        return {"Us": up / eta, "P": self.rho0 * up ** 2 / eta,
                "rho": self.rho0 / (1.0 - eta), "e": e}

    # ------------------------------------------------------------------ strength
    def yield_strength(self, P, T, Tm, damaged, melted):
        """Current von Mises yield strength Y (Pa), arrays."""
        P = np.asarray(P, dtype=float)
        if not self.effects["strength"]:
            return np.zeros_like(P)
        Y = np.full_like(P, self.Y0)
        if self.effects["melting"]:
            soft = np.clip((Tm - T) / np.maximum(Tm - self.T0, 1.0), 0.0, 1.0)
            Y = np.where(melted, 0.0, Y * soft)
        if self.effects["damage"]:
            Y = np.where(damaged, np.minimum(self.M_dp * np.maximum(P, 0.0), Y), Y)
        return Y

    def stored_shear_energy(self, be) -> np.ndarray:
        """W_s = G |dev ε_e|² per reference volume, ε_e = ½ ln b_e (principal), from b_e (n, 3, 3)."""
        be = np.asarray(be, dtype=float)
        if is_diagonal(be):
            lam2 = np.einsum("nii->ni", be)
        else:
            lam2 = np.linalg.eigvalsh(be)
        eps = 0.5 * np.log(np.maximum(lam2, 1e-300))
        dev = eps - eps.mean(axis=1, keepdims=True)
        return self.G * np.einsum("ni,ni->n", dev, dev)

    # ------------------------------------------------------------------ state
    def init_state(self, n: int) -> dict:
        """Undeformed, stress-free state at (ρ0, T0) for n points."""
        eye = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        z = np.zeros(n)
        return {
            "F": eye.copy(), "be": eye.copy(), "J": np.ones(n), "rho": np.full(n, self.rho0),
            "e": z.copy(), "e_v": z.copy(), "W_s": z.copy(), "p": z.copy(),
            "eps_p": z.copy(), "damage": z.copy(), "T": np.full(n, self.T0),
            "melt_frac": z.copy(), "melted": np.zeros(n, bool), "melted_ever": np.zeros(n, bool),
            "Y": np.full(n, self.Y0 if self.effects["strength"] else 0.0),
            "sigma": np.zeros((n, 3, 3)), "sigma_principal": np.zeros((n, 3)),
        }

    def thermo_density(self, rho, e_v, damaged):
        """The density that sets T, Tm and the phase: the bulk one, or for damaged material with
        open voids (tensile bulk EOS pressure) the dense matrix at P = 0 (the kernel's rule)."""
        rho = np.asarray(rho, dtype=float)
        if not self.effects["damage"]:
            return rho
        voids = np.asarray(damaged, dtype=float) >= 0.5
        voids &= self.pressure(rho, e_v) < 0.0
        return np.where(voids, np.maximum(rho, self.matrix_density(e_v)), rho)

    def heat_coefficients(self, rho, e_v, damaged):
        """Per point (T_s, e_s, T_m) of T(e) = T_s + (e − e_s)/c_v ... at the current density (the
        piecewise law of :meth:`thermo`), for an energy solver that changes e_v at fixed density
        (``continuum.thermal``)."""
        r = self.thermo_density(rho, e_v, damaged)
        Ts = self.isentrope_temperature(r)
        es = self.isentrope_energy(r)
        Tm = self.melt_temperature(r)
        return Ts, es, Tm

    def set_energy(self, state: dict, e_v_new) -> np.ndarray:
        """Change the EOS energy e_v of every point at fixed deformation (heat added or removed:
        the beam's deposition, conduction); the pressure, temperature and phase follow from the EOS,
        the deviatoric stress is kept. Returns the pressure change ΔP (n,) so that a caller can
        shift its stresses σ_A −= ΔP."""
        e_v = np.asarray(e_v_new, dtype=float)
        rho = np.asarray(state["rho"], dtype=float)
        dmg = np.asarray(state["damage"], dtype=float) >= 0.5
        p = self.pressure(rho, e_v)
        if self.effects["damage"]:
            p = np.where(dmg, np.maximum(p, 0.0), p)
        if self.crack_band:
            # a softening point's pressure sits on its cap (P ≥ s_rr − σ_t), not on the bulk EOS (whose
            # tension counts the opening as matrix strain): it changes by the EOS's Γρ Δe_v
            d = np.asarray(state["damage"], dtype=float)
            soft = (d > 0.0) & (d < 0.5)
            p = np.where(soft, np.asarray(state["p"], dtype=float)
                         + self._g * (e_v - np.asarray(state["e_v"], dtype=float)), p)
        dp = p - np.asarray(state["p"], dtype=float)
        T, _, frac, mlt = self.thermo(rho, e_v, dmg if self.effects["damage"] else None)
        state["e_v"] = e_v.copy()
        state["e"] = e_v + np.asarray(state["W_s"], dtype=float) / self.rho0
        state["p"] = p
        state["T"] = T
        state["melt_frac"] = frac
        state["melted"] = np.asarray(mlt, dtype=bool)
        state["melted_ever"] = np.asarray(state["melted_ever"], dtype=bool) | state["melted"]
        for k in ("sigma",):
            if k in state:
                s = np.asarray(state[k], dtype=float).copy()
                for a in range(3):
                    s[:, a, a] -= dp
                state[k] = s
        if "sigma_principal" in state:
            state["sigma_principal"] = np.asarray(state["sigma_principal"], dtype=float) - dp[:, None]
        return dp

    def update(self, state: dict, F_new, dt: float, q=None, h=None) -> np.ndarray:
        """Advance every point from state["F"] to F_new; returns the Cauchy stress (n, 3, 3).

        ``q`` (n,) artificial viscous pressure of this step (its work −q ΔJ heats the
        material; it is not part of the returned stress). ``dt`` is the step of the
        rate-dependent strength (``[strength] viscosity``; unused when that is 0). ``h`` (n,) the
        reference radial cell sizes of the crack band (diagonal F only; the band's width is h F_rr;
        None: no band, the local criterion).
        """
        self._prm[DTV] = float(dt)   # the step of the rate-dependent strength
        F_new = np.ascontiguousarray(F_new, dtype=float)
        n = F_new.shape[0]
        q = np.zeros(n) if q is None else np.ascontiguousarray(
            np.broadcast_to(np.asarray(q, dtype=float), (n,)))
        F_old = np.ascontiguousarray(state["F"], dtype=float)
        be_old = np.ascontiguousarray(state["be"], dtype=float)
        diag = n and is_diagonal(F_new) and is_diagonal(F_old) and is_diagonal(be_old)
        if diag:
            self._check_J(np.prod(np.einsum("nii->ni", F_new), axis=1))
        f64 = lambda k: np.ascontiguousarray(state[k], dtype=float)  # noqa: E731
        args = (F_new, F_old, be_old, f64("J"), f64("e_v"), f64("p"), q, f64("damage"), f64("eps_p"),
                np.ascontiguousarray(state["melted_ever"], dtype=bool), self._prm,
                self._eta_tab, self._es_tab, self.effects["strength"],
                self.effects["damage"], self.effects["melting"])
        if diag:
            h0 = np.zeros(n) if h is None else np.ascontiguousarray(np.broadcast_to(np.asarray(h, float), (n,)))
            out = diag_update(*args, h0)
        else:  # general: Jacobi spectral return map (no crack band)
            out = general_update(*args)
        if not diag:
            self._check_J(out[2])
        for k, v in zip(_DIAG_KEYS, out):
            state[k] = v
        state["F"] = F_new.copy()
        return out[1]

    def kernel_args(self) -> MaterialParams:
        """What a compiled driver needs to call the point kernels itself
        (``_material_kernel.diag_point`` / ``sound_speed_point``, e.g. the fused slice loop)."""
        return MaterialParams(self._prm, self._eta_tab, self._es_tab, self.effects["strength"],
                              self.effects["damage"], self.effects["melting"], 1e-4 * self.c0 ** 2,
                              4.0 * self.G / (3.0 * self.rho0))

    @staticmethod
    def _check_J(J):
        bad = ~np.isfinite(J) | (J <= 0.0)
        if np.any(bad):
            raise SolverError(f"material update: inverted or non-finite deformation gradient at "
                           f"{int(bad.sum())} of {J.size} points (min det F = {np.nanmin(J):.3g})")

    def sound_speed(self, state: dict) -> np.ndarray:
        """Longitudinal wave speed sqrt(c_B² + 4G/(3ρ0)) for the CFL step, m/s.

        In the Hencky model the Cauchy shear stiffness is G/J, so 4G/(3Jρ) = 4G/(3ρ0); it is
        dropped for melted points and when strength is off. c_B² is floored at 1e-4 c0² so that
        a point deep in tension never gives a zero (or imaginary) speed.
        """
        cb2 = self.bulk_sound_speed2(state["rho"], state["e_v"])
        cb2 = np.maximum(cb2, 1e-4 * self.c0 ** 2)
        if self.effects["strength"]:
            cb2 = cb2 + np.where(state["melted"], 0.0, 4.0 * self.G / (3.0 * self.rho0))
        return np.sqrt(cb2)
