r"""The hot channel: the completely molten (and vaporised) matter on the beam axis, its mass, its
energy and its condensed volume — what the gas piston pushes with and what the wall comes back to.

Deposition (paper Eq. 4, :mod:`coupling.beam`): at depth z the absorbed energy density is a
Gaussian across, ξ(r) = ξ_a exp(−r²/a²), a = r_1/e(z). The ONE constitutive model
(``continuum.material``) says which matter is completely molten: ξ ≥ ξ_melt = ρ0 [e_sol + L_f], with
e_sol = e_s(ρ_m) + c_v (T_m − T_s(ρ_m)) the model's energy of the solid at T_m and zero pressure (its
thermally expanded density ρ_m, ``MaterialModel.zero_pressure_state``): 6.59 kJ/cm³ for LiF, where the
constant-volume estimate ρ0 [c_v (T_m − T0) + L_f] gives 6.15 (the heating at P = 0 also does the
expansion's work against the cold EOS, and T_s(ρ_m) < T0).
That matter, r < r_m = a √ln(ξ_a/ξ_melt), is the hot channel; outside it the crystal is heated by the
tail of the profile and is material of the solid model (it may be partly molten).

Energy of the hot channel per unit length, split by two thresholds from cited thermochemistry::

    E_c     = ∫_{r<r_m} ξ dA                     = π a² (ξ_a − ξ_melt)
    E_drive = ∫ max(ξ − ξ_vap, 0) dA              (energy above complete vaporisation: what the
                                                  vapour can turn into PdV work; the γ-law piston,
                                                  taken away by the pressure drop)
    E_heat  = ∫_{r<r_m} min(ξ, ξ_vap) dA = E_c − E_drive
                                                  (the heat the channel's matter keeps: liquid, and the
                                                  latent heat of the vapour that condenses back)

with ξ_vap = ρ0 Δ_vap H(298 K) (NIST-JANAF: LiF(g) monomer or ½ Li₂F₂(g) dimer). Closed forms: for a
threshold ξ_t < ξ_a with r_t = a √ln(ξ_a/ξ_t), ∫ min(ξ, ξ_t) dA over r < r_m = π r_t² ξ_t + π a² (ξ_t − ξ_melt)
and ∫ max(ξ − ξ_t, 0) dA = π a² (ξ_a − ξ_t) − π r_t² ξ_t.

The channel's matter is not ejected (radial extrusion: the paper's Discussion) — its mass
m_c = ρ0 π r_m² stays in the slice. Condensed, it occupies

    A_cond = m_c / ρ_c(T_c, φ)

with ρ_c the liquid density law (Janz 1988, ρ_l = a_l − b_l T) above T_m, the solid's zero-pressure
density of the constitutive model below, and the volume-weighted mixture on the freezing plateau
(melt fraction φ). T_c(e) is the constitutive model's T(e) at the density ρ_m, T_s(ρ_m) + (e − e_s(ρ_m))/c_v
(c_v, latent plateau at T_m)
continued by a boiling plateau at the 1-atm boiling point T_b of width Δ_vap H(T_b): the channel's
energy above the boiling liquid is vapour that condenses at T_b as the channel cools (its mass is
counted as condensed liquid at T_b: the recollapsing wall squeezes it into the liquid). The piston uses A_cond as its condensed stop; the slow stage (``continuum.thermal``) cools the
channel as one well-mixed cell (the paper's Fig. 5B MD cools its melt column uniformly across).

Top-hat deposition (the paper's SPH: ξ_a uniform inside r_b): the same split with ξ(r) = ξ_a for
r < r_b (``HotChannel.top_hat``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np


@dataclass(frozen=True)
class CoreThermo:
    """The thermochemistry the hot channel needs (SI), each number from the material data."""
    rho0: float            # kg/m3, reference density (the deposition's ρ)
    T0: float              # K
    cv: float              # J/(kg K), heat capacity of the constitutive model
    Tm: float              # K
    L: float               # J/kg, latent heat of fusion
    T_boil: float          # K, 1-atm boiling point
    L_vap: float           # J/kg, vaporisation enthalpy at T_boil
    xi_vap: float          # J/m3, complete-vaporisation energy per initial volume
    rho_l_a: float         # kg/m3, liquid density law ρ_l = a − b T
    rho_l_b: float         # kg/(m3 K)
    rho_s_Tm: float        # kg/m3, the solid's zero-pressure density at T_m (constitutive model)
    rho_s_T0: float        # kg/m3, the same at T0
    Ts_ref: float          # K, isentrope temperature T_s(ρ_m) of the model at ρ_s_Tm (T(e) of the channel's matter)
    es_ref: float          # J/kg, isentrope energy e_s(ρ_m) there

    @property
    def e_solidus(self) -> float:
        """Specific energy where melting starts, e_s(ρ_m) + c_v (T_m − T_s(ρ_m)) (the model's solid at
        T_m and zero pressure)."""
        return self.es_ref + self.cv * (self.Tm - self.Ts_ref)

    @property
    def xi_melt(self) -> float:
        """Energy density of complete melting, ρ0 [c_v (T_m − T0) + L]."""
        return self.rho0 * (self.e_solidus + self.L)

    @property
    def e_boil(self) -> float:
        """Specific energy of the liquid at its boiling point (start of the boiling plateau)."""
        return self.e_solidus + self.L + self.cv * (self.T_boil - self.Tm)

    def temperature(self, e):
        """T(e) at the reference density: solid, latent plateau at T_m, liquid, boiling plateau at
        T_b, vapour."""
        e = np.asarray(e, float)
        es, L, eb, Lv = self.e_solidus, self.L, self.e_boil, self.L_vap
        return np.where(e < es, self.Ts_ref + (e - self.es_ref) / self.cv,
                        np.where(e < es + L, self.Tm,
                                 np.where(e < eb, self.Tm + (e - es - L) / self.cv,
                                          np.where(e < eb + Lv, self.T_boil, self.T_boil + (e - eb - Lv) / self.cv))))

    def melt_fraction(self, e):
        return np.clip((np.asarray(e, float) - self.e_solidus) / self.L, 0.0, 1.0)

    def rho_liquid(self, T):
        """Janz (1988) linear law, used from T_m to T_b (beyond its measured range above 1320 K:
        an extrapolation, carried in the sensitivity study)."""
        T = np.clip(np.asarray(T, float), self.Tm, self.T_boil)
        return self.rho_l_a - self.rho_l_b * T

    def rho_solid(self, T):
        """Zero-pressure density of the solid, linear in T between T0 and T_m (the constitutive
        model's values at both ends)."""
        T = np.clip(np.asarray(T, float), self.T0, self.Tm)
        w = (T - self.T0) / (self.Tm - self.T0)
        return 1.0 / ((1.0 - w) / self.rho_s_T0 + w / self.rho_s_Tm)

    def specific_volume(self, e):
        """Specific volume of the condensed matter at energy e (volume-weighted on the plateau)."""
        e = np.asarray(e, float)
        T = self.temperature(e)
        phi = self.melt_fraction(e)
        v_l = 1.0 / self.rho_liquid(np.maximum(T, self.Tm))
        v_s = 1.0 / self.rho_solid(np.minimum(T, self.Tm))
        return phi * v_l + (1.0 - phi) * v_s


def _integrals(xi_a: float, a: float, xi_t: float, xi_melt: float) -> tuple[float, float]:
    """(∫_{r<r_m} min(ξ, ξ_t) dA, ∫ max(ξ − ξ_t, 0) dA) of the Gaussian ξ_a exp(−r²/a²)."""
    if xi_t >= xi_a:
        return math.pi * a * a * (xi_a - xi_melt), 0.0
    r_t2 = a * a * math.log(xi_a / xi_t)
    below = math.pi * r_t2 * xi_t + math.pi * a * a * (xi_t - xi_melt)
    above = math.pi * a * a * (xi_a - xi_t) - math.pi * r_t2 * xi_t
    return below, above


@dataclass
class HotChannel:
    """Mass and energies of the hot channel at one depth, and its condensed state (SI, per unit length).

    The channel's matter is carried as ``n_rings`` rings of equal mass (initial radii r_k = r_core
    √(k/n), innermost first), each with the heat it kept, ∫ min(ξ, ξ_vap) dA over its ring: the centre
    is hotter than the edge, which starts just molten. The rings keep their order: the outermost lines
    the wall, and in the slow stage they cool and freeze from the wall inward."""
    thermo: CoreThermo
    r_core: float          # m, initial radius (the piston's A0 = π r_core²)
    mass: float            # kg/m
    E_total: float         # J/m deposited inside r_core
    E_drive: float         # J/m above complete vaporisation (γ-law piston)
    E_heat: float          # J/m kept by the channel's matter
    profile: str = "gaussian"
    info: dict = field(default_factory=dict)
    n_rings: int = 8
    ring_e: np.ndarray | None = None   # J/kg, the rings' specific energies (innermost first)

    def __post_init__(self):
        if self.ring_e is None:
            self.ring_e = np.full(self.n_rings, self.E_heat / self.mass)
        self.ring_e = np.asarray(self.ring_e, float)
        self.n_rings = len(self.ring_e)

    @property
    def ring_mass(self) -> np.ndarray:
        return np.full(self.n_rings, self.mass / self.n_rings)

    @classmethod
    def gaussian(cls, thermo: CoreThermo, xi_axis: float, r_1e: float, n_rings: int = 8) -> "HotChannel | None":
        """The hot channel of ξ(r) = ξ_axis exp(−r²/r_1e²); None when nothing melts completely."""
        xm = thermo.xi_melt
        if not (xi_axis > xm):
            return None
        a = r_1e
        r_m = a * math.sqrt(math.log(xi_axis / xm))
        E_c = math.pi * a * a * (xi_axis - xm)
        heat, drive = _integrals(xi_axis, a, thermo.xi_vap, xm)
        xv = min(thermo.xi_vap, xi_axis)
        r_vap = a * math.sqrt(math.log(xi_axis / xv))

        def F(r):   # ∫_0^r min(ξ, ξ_vap) dA
            r = np.asarray(r, float)
            inner = math.pi * np.minimum(r, r_vap) ** 2 * xv
            return inner + np.where(r > r_vap, math.pi * a * a * (xv - xi_axis * np.exp(-r * r / (a * a))), 0.0)

        edges = r_m * np.sqrt(np.arange(n_rings + 1) / n_rings)
        m = thermo.rho0 * math.pi * r_m * r_m
        ring_e = np.diff(F(edges)) / (m / n_rings)
        return cls(thermo, r_m, m, E_c, drive, heat, "gaussian",
                   {"xi_axis": xi_axis, "r_1e": r_1e, "r_melt": r_m,
                    "r_vap": r_vap if xi_axis > thermo.xi_vap else 0.0}, n_rings, ring_e)

    @classmethod
    def top_hat(cls, thermo: CoreThermo, xi: float, r_b: float, n_rings: int = 8) -> "HotChannel":
        """ξ uniform inside r_b (the paper's SPH initial state)."""
        A = math.pi * r_b * r_b
        return cls(thermo, r_b, thermo.rho0 * A, A * xi, A * max(xi - thermo.xi_vap, 0.0),
                   A * min(xi, thermo.xi_vap), "top-hat", {"xi_axis": xi, "r_b": r_b}, n_rings)

    @property
    def A0(self) -> float:
        return math.pi * self.r_core ** 2

    @property
    def A_vapour(self) -> float:
        """Area the completely vaporised matter started in, π r_vap² (the γ-law gas's initial volume)."""
        r = self.info.get("r_vap")
        return math.pi * r * r if r is not None else (self.A0 if self.E_drive > 0 else 0.0)

    def annulus_energy(self, r_in, r_out):
        """∫ ξ dA over the annuli r_in < r < r_out (J/m; arrays): the exact integral of the
        deposition, π a² ξ_a (e^{−r_in²/a²} − e^{−r_out²/a²}) for the Gaussian, ξ_a times the
        annulus' part inside r_b for the top hat. What heats the crystal outside the channel at
        t = 0 (the slice's cells, the channel's cells at their depth)."""
        if self.profile == "gaussian":
            a2 = self.info["r_1e"] ** 2
            return math.pi * a2 * self.info["xi_axis"] * (np.exp(-r_in ** 2 / a2) - np.exp(-r_out ** 2 / a2))
        rb = self.info["r_b"]
        return self.info["xi_axis"] * math.pi * (np.minimum(r_out, rb) ** 2 - np.minimum(r_in, rb) ** 2)

    @property
    def e_heat(self) -> float:
        """Specific energy of the condensed channel matter (J/kg)."""
        return self.E_heat / self.mass

    def ring_areas(self, e=None) -> np.ndarray:
        """Condensed area m_k v(e_k) of every ring at the ring energies ``e`` (default: the initial)."""
        e = self.ring_e if e is None else np.asarray(e, float)
        return self.ring_mass * self.thermo.specific_volume(e)

    def condensed_area(self, e=None) -> float:
        """A_cond = Σ m_k v(e_k): the area the channel's matter occupies condensed (rings at energies
        ``e``, default the initial ones; a scalar e: every ring at e)."""
        if e is not None and np.ndim(e) == 0:
            return self.mass * float(self.thermo.specific_volume(e))
        return float(np.sum(self.ring_areas(e)))

    def describe(self) -> dict:
        T = float(self.thermo.temperature(self.e_heat))
        return {"profile": self.profile, "r_core_m": self.r_core, "mass_kg_m": self.mass,
                "E_total_J_m": self.E_total, "E_drive_J_m": self.E_drive, "E_heat_J_m": self.E_heat,
                "T_heat_K": T,
                "r_condensed_m": math.sqrt(self.condensed_area() / math.pi), **self.info}


def core_thermo(material: dict, model) -> CoreThermo:
    """The hot channel's thermochemistry from the material data and the ONE constitutive model
    ``model`` (``continuum.material.MaterialModel``: c_v, T_m, L, zero-pressure densities)."""
    th = material["thermal"]
    vap = material["vaporisation"]
    species = str(vap.get("species", "monomer"))
    xi_vap = float(vap["xi_" + species])
    rho_m = model.rho_melt0
    return CoreThermo(rho0=model.rho0, T0=model.T0, cv=model.cv, Tm=model.Tm_1atm, L=model.L,
                      T_boil=float(th["T_boil"]), L_vap=float(th["vaporisation_enthalpy_Tb"]), xi_vap=xi_vap,
                      rho_l_a=float(th["rho_liquid_a"]), rho_l_b=float(th["rho_liquid_b"]),
                      rho_s_Tm=float(rho_m), rho_s_T0=float(model.matrix_density(0.0)),
                      Ts_ref=float(model.isentrope_temperature(rho_m)),
                      es_ref=float(model.isentrope_energy(rho_m)))
