r"""Beam and energy-deposition model — the one every xcav stage starts from.

Equations (paper, Methods, Eqs. 1–4). A Gaussian focus of full width at half maximum
:math:`d` at the surface, pulse energy :math:`E`, attenuation length :math:`d_{att}`:

.. math::

    \xi_0 = \xi(r=0, z=0) = \frac{4\ln 2\,E}{\pi\, d_{att}\, d^2}                \quad (1)

    r_{beam}^2(z) = r_0^2\,[1 + (z/z_R)^2],\qquad
    z_R = \frac{2\pi r_0^2}{\ln 2\,\lambda M^2},\qquad r_0 = d/2             \quad (3)

    \xi(0, z) = \xi_0\, \frac{S_0}{S(z)}\, e^{-z/d_{att}}
              = \frac{\xi_0\, e^{-z/d_{att}}}{1 + (z/z_R)^2}                   \quad (2, 4)

and across the beam the Gaussian keeps its shape with the width scaled by
:math:`r_{beam}(z)/r_0` (energy conserved in each slice):

.. math::  \xi(r, z) = \xi(0, z)\, \exp\!\left[-4\ln 2\, r^2 / d(z)^2\right],\quad d(z) = 2 r_{beam}(z).

The 1/e radius of that profile is :math:`r_{1/e} = d/(2\sqrt{\ln 2})` = 0.246 µm for
d = 0.41 µm. (The paper prints 0.296 µm "= FWHM/2/√2"; 0.296 µm is d/(2 ln 2), which is not
the 1/e radius of a Gaussian with that FWHM — see ``paper_r_1e`` and the tests.)

Attenuation: the energy that stays in the crystal is the photo-absorbed part, so the
attenuation length is :math:`1/\mu_{photo}` from the Elam et al. (2002) tables shipped with
``xraydb`` (valid 0.8–800 keV), for the material's formula and density. For LiF at 9 keV
and 2.638 g/cm³ this gives 476.9 µm, against 475 µm quoted by the paper (ref. 37). A scene
may give an explicit length instead (the paper's value) to reproduce its numbers exactly.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import warnings

import numpy as np

HC_EV_M = 1.239841984e-6      # h c in eV·m (CODATA 2018), λ = hc / E_photon
ELAM_RANGE_EV = (800.0, 800e3)  # range of validity of the Elam tables in xraydb


def attenuation_length_xraydb(formula: str, density: float, photon_energy_eV: float) -> float:
    """Photo-absorption length 1/µ_photo in metres (xraydb / Elam tables)."""
    lo, hi = ELAM_RANGE_EV
    if not (lo <= photon_energy_eV <= hi):
        raise ValueError(f"photon energy {photon_energy_eV:g} eV outside the X-ray database range "
                         f"{lo:g}–{hi:g} eV")
    import xraydb
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mu_per_cm = xraydb.material_mu(formula, photon_energy_eV, density=density * 1e-3, kind="photo")
    return 1e-2 / float(mu_per_cm)


@dataclass(frozen=True)
class Beam:
    """A focused Gaussian X-ray pulse absorbed in a material.

    All inputs in SI (photon energy in eV). ``attenuation_length=None`` → from xraydb.
    """
    pulse_energy: float          # J
    fwhm: float                  # m, spot FWHM at the focus (= surface)
    photon_energy_eV: float      # eV
    m2: float                    # beam quality factor M²
    formula: str                 # chemical formula for the attenuation tables
    density: float               # kg/m³, used for attenuation and for e = ξ/ρ
    attenuation_length: float | None = None  # m, explicit override
    duration: float = 20e-15     # s, pulse FWHM (heating is instantaneous on the solid's time scale)

    def __post_init__(self):
        for name in ("pulse_energy", "fwhm", "photon_energy_eV", "m2", "density"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        if self.attenuation_length is None:
            object.__setattr__(self, "attenuation_length",
                               attenuation_length_xraydb(self.formula, self.density, self.photon_energy_eV))
        elif not (self.attenuation_length > 0):
            raise ValueError(f"attenuation_length must be positive, got {self.attenuation_length!r}")

    # --- geometry -------------------------------------------------------------
    @property
    def wavelength(self) -> float:
        return HC_EV_M / self.photon_energy_eV

    @property
    def r0(self) -> float:
        """Spot radius at the focus, d/2 (the paper's r_beam = 205 nm)."""
        return 0.5 * self.fwhm

    @property
    def rayleigh_range(self) -> float:
        return 2.0 * math.pi * self.r0**2 / (math.log(2.0) * self.wavelength * self.m2)

    @property
    def d_att(self) -> float:
        return float(self.attenuation_length)

    def r_beam(self, z):
        """Beam radius r_beam(z) (Eq. 3)."""
        z = np.asarray(z, dtype=float)
        return self.r0 * np.sqrt(1.0 + (z / self.rayleigh_range) ** 2)

    @property
    def r_1e(self) -> float:
        """1/e radius of ξ(r, 0): d / (2 √ln2)."""
        return self.fwhm / (2.0 * math.sqrt(math.log(2.0)))

    def r_1e_at(self, z):
        """1/e radius of ξ(r, z) across the beam (Eq. 4's Gaussian of width 2 r_beam(z)): r_beam(z)/√ln2."""
        return self.r_beam(z) / math.sqrt(math.log(2.0))

    @property
    def paper_r_1e(self) -> float:
        """The number the paper prints as r_1/e (0.296 µm for d = 0.41 µm): d / (2 ln 2)."""
        return self.fwhm / (2.0 * math.log(2.0))

    # --- deposition -----------------------------------------------------------
    @property
    def xi0(self) -> float:
        """Absorbed energy density on the axis at the surface, J/m³ (Eq. 1)."""
        return 4.0 * math.log(2.0) * self.pulse_energy / (math.pi * self.d_att * self.fwhm**2)

    def xi_axis(self, z):
        """ξ(0, z) in J/m³ (Eq. 4)."""
        z = np.asarray(z, dtype=float)
        return self.xi0 * np.exp(-z / self.d_att) / (1.0 + (z / self.rayleigh_range) ** 2)

    def xi(self, r, z):
        """ξ(r, z) in J/m³: Eq. 4 on the axis, Gaussian of width 2 r_beam(z) across."""
        r = np.asarray(r, dtype=float)
        z = np.asarray(z, dtype=float)
        d = 2.0 * self.r_beam(z)
        return self.xi_axis(z) * np.exp(-4.0 * math.log(2.0) * r**2 / d**2)

    def specific_energy_axis(self, z):
        """e(z) = ξ(0, z)/ρ in J/kg, what heats the hot core at depth z."""
        return self.xi_axis(z) / self.density

    def depth_where(self, xi_level: float) -> float:
        """Depth (m) at which ξ on the axis falls to ``xi_level`` (monotone in z)."""
        if xi_level >= self.xi0:
            return 0.0
        lo, hi = 0.0, self.d_att
        while self.xi_axis(hi) > xi_level:
            hi *= 2.0
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if self.xi_axis(mid) > xi_level:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    @classmethod
    def from_scene(cls, beam_section, material: dict, pulse_index: int = 0) -> "Beam":
        """Build the Beam for pulse ``pulse_index`` of a resolved scene's [beam] table."""
        energies = beam_section.pulse_energies
        return cls(pulse_energy=energies[pulse_index], fwhm=beam_section.spot_fwhm,
                   photon_energy_eV=beam_section.photon_energy, m2=beam_section.m2,
                   formula=material.get("formula", material["name"]),
                   density=beam_section.density or material["reference"]["rho0"],
                   attenuation_length=beam_section.attenuation_length,
                   duration=beam_section.duration)
