r"""The axisymmetric (r, z) channel: total-Lagrangian finite-strain dynamics on the meridian plane.

Equations (reference coordinates X = (R, Z), Z the depth below the free surface, current
x = X + u(X, t), u = (u_r, u_z); axisymmetric, no swirl):

* Kinematics: in the order (r, z, θ)

  .. math:: F = \begin{pmatrix} 1+\partial_R u_r & \partial_Z u_r & 0\\ \partial_R u_z & 1+\partial_Z u_z & 0\\
            0 & 0 & 1 + u_r/R \end{pmatrix},\qquad J = \det F

  (the hoop stretch r/R = 1 + u_r/R).
* Momentum (weak form, test function w, measure dV_0 = 2π R dR dZ):

  .. math:: \int \rho_0\,\ddot u\cdot w\,dV_0 + \int \bar P : \delta\bar F(w)\,dV_0
            = \int_{wall} p_k\,(-n)\cdot w\,2\pi r\,ds - \int_{outer}\big(\rho_0 c_L v_n n + \rho_0 c_S v_t
            + \beta G\,u_n n / \rho_n\big)\cdot w\,dA_0

  — the cavity pressure p_k of wall segment k acts on the *current* segment (a follower load,
  n its current outward normal, exact for linear segments with the 2πr weight); the free surface
  z = 0 is traction free; the far boundary carries the Lysmer–Kuhlemeyer dashpot (Lysmer &
  Kuhlemeyer 1969: normal impedance ρ0 c_L, tangential ρ0 c_S) in parallel with the static
  stiffness of the elastic exterior, β G u_n/ρ_n (Lamé: β = 2 outside a cylinder r = r_out,
  β = 4 outside a sphere), as in the slice (``continuum.solid.slice``); the channel's bottom
  z = z_max is a roller (u_z = 0: below it the channel is the z-invariant depth slice), the axis
  (sphere geometry) has u_r = 0, the sphere's symmetry plane u_z = 0.
* Element: bilinear quadrilaterals, 2×2 Gauss points, with the F-bar method in its
  mean-dilatation form (de Souza Neto, Perić, Dutko & Owen 1996, Int. J. Solids Struct. 33, 3277;
  Nagtegaal, Parks & Rice 1974) against volumetric locking of the isochoric plastic flow: at each
  point F̄ = (J_0/J)^{1/3} F with J_0 = v_c/V_c the cell's exact volume ratio (Σ W J / Σ W: 2×2
  Gauss integrates r det ∂x/∂ξ of a bilinear cell exactly). The material sees F̄; with the
  Kirchhoff stress τ = J_0 (σ − q I) the internal virtual work is

  .. math:: \bar P:\delta\bar F = \operatorname{dev}\tau : (\delta F\,F^{-1})
            + \bar p_c\,\frac{\delta v_c}{v_c},\qquad \bar p_c = \frac{1}{3V_c}\int_c \operatorname{tr}\tau\,dV_0,
            \quad \delta v_c = \int_c J\,F^{-T}:\delta F\,dV_0,

  all integrated at the Gauss points (the exact variation of the energy of F̄, so the internal
  work and the material's energy equation stay consistent, and a uniform pressure is in exact
  discrete equilibrium: the patch test). σ is the Cauchy stress of the problem's ONE material model
  (``continuum.material.MaterialModel`` through ``update``: the general 3×3 spectral return map,
  since F has the off-diagonal shear ∂_Z u_r, ∂_R u_z; EOS, J2, damage, melting), q the artificial
  viscosity (``continuum.solid.viscosity``, one value per cell from d ln J_0/dt and the cell size).
* Discretisation with DOLFINx: on the gmsh mesh (``meshes.channel``) the strain–displacement
  operators D_R = ∫ q ∂_R φ dV_0, D_Z = ∫ q ∂_Z φ dV_0, N = ∫ q φ/R dV_0 (q a quadrature test
  function) at the Gauss points, their weights ∫ q dV_0 and the lumped mass
  ∫ ρ0 φ dV_0 (row sums) are compiled DOLFINx forms assembled once into sparse matrices; the time
  loop applies them (and their transposes for the forces B^T P) as sparse products and vectorised
  array arithmetic — no Python loop over cells or points; the constitutive update is compiled.
* Time integration: explicit central differences (leapfrog), adaptive step
  dt = cfl · min_cells h/(c + viscous signal speed) (h the cell's smallest median, bounded by
  √2 A / max diagonal for distorted cells; c the largest longitudinal speed of its points), bounded
  by the piston stiffness on the wall nodes and by a growth limit of 10 % per step; the run starts
  at 5 % of the CFL step (the shocked wave speed is several times c at rest) — the slice's rule.
* Cavity pressure: a law per wall segment: the gas piston (``PistonParams``: every segment is the
  piston contract at its depth, ξ(z_k), initial radius r_w(z_k), unloading delay t_d(z_k), compiled
  twin ``continuum.solid.channel_kernel``), or a prescribed uniform p(t) (verification).
* Energy balance (``continuum.solid.energy``): piston work = kinetic + internal + boundary outflow
  (+ damping); the mechanical form W_p = KE + W_int + W_out + W_damp with the trapezoidal stress
  work W_int.

* The hot channel's gas (``ChannelProblem.gas_column``): the quasi-1D gas column along z, open to
  vacuum at the mouth (``continuum.solid.channel_gas``), drives every wall segment (its pressure
  + the segment's liquid stop of the piston contract) instead of the calibrated unloading delay;
  the vented mass and energy are reported.

* MPI: DOLFINx distributes the mesh over ``comm`` (no ghost cells); every nodal sum (mass,
  forces, fixity flags, the piston's stiffness) is completed on the owner and copied to the ghosts
  by the dof index map (reverse + forward scatter), so every rank advances its local dofs with
  the same numbers; the wall (segments, nodes) and the gas column are gathered on every rank;
  the step and the energies are all-reduced; an inverted element stops every rank with one
  message. 1 and 2 ranks agree to round-off (``tests/test_channel_mpi.py``).

* The crater (``ChannelProblem.erosion``, :class:`Crater`): cells that invert (or thin to a sheet)
  and are ejecta — failed, connected to the vacuum through failed cells, leaving (up through the
  mouth, or a fin held by one face) faster than the detachment speed 2 σ_s/(ρ0 c0) — leave the
  mesh with their mass, kinetic and internal energy booked as ejecta (piston work = KE + IE +
  outflow + ejecta); every face they expose carries the gas-column pressure of the eroded cell's
  row; the top of the first row stays the free surface.

* The wall layer's ALE rezone (``ChannelSettings.rezone_wall``, ``continuum.solid.channel_rezone``):
  triggered by the layer cells' shear (corner sine) and thinning, the interior nodes of the layer
  move to the harmonic extension of the displacement from the initial graded mesh, the wall, free
  surface and bottom nodes slide along their boundary; the reference mesh moves (operators
  re-assembled), every cell field is remapped by exact overlap integrals in the reference
  configuration, the velocity is the old field at the new material points with the axial momentum
  restored, the kinetic energy lost is heat and the ``remap`` term of the energy balance
  (piston work = KE + IE + outflow + ejecta; mechanically W_p = KE + W_int + W_out + remap). One rank.

* The molten wall's mesh modes (``ChannelSettings.shear_viscosity``, ``hourglass_viscosity``; off by
  default, with the rezone only, from D/c_L on): in the failed (molten or cracked) cells, which have
  no shear stiffness, an artificial viscosity with the bulk q's linear coefficient c_L — the
  meridian shear σ_rz += 2 ρ c_L c h D_rz at the points ("tensor"), or ρ c_L c Δv_⊥ on every edge's
  dual face ("edge", after Caramana, Shashkov & Whalen 1998), and/or the viscous hourglass
  resistance (Flanagan & Belytschko 1981) (``continuum.solid.channel_kernel``); each limited per
  cell to the explicit step's stable value, its power booked as heat (the EOS energy of the points,
  ``MaterialModel.set_energy``): piston work = KE + IE + outflow + ejecta still holds.

Not (yet) in this model, stated in every result's ``info["validity"]`` where it applies:
MPI with erosion or with the rezone, the slow stage.

No material number is set here: they are the material model's (``continuum/data/<material>.toml``)
and the piston law's (``continuum.solid.piston``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import time as _time

import numpy as np

from xcav.errors import InputError, SolverError

from continuum.solid.energy import energy_balance
from continuum.solid.piston import GasPiston, PistonParams, cavity_law
from continuum.solid.problem import SolidProblem, SolverSettings
from continuum.solid.viscosity import bulk_viscosity, signal_speed

OUTER_BCS = ("dashpot", "free", "fixed")
SURFACE_BCS = ("free", "roller")


def _length_ok(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v) and v > 0


def _check_length(quantity, v, allowed="a positive finite length"):
    if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
        raise InputError(quantity, v, allowed)


def _scalar_or_call(f, z):
    return np.asarray(f(z), float) if callable(f) else np.full(np.shape(z), float(f))


class MeltRadius:
    """The wall of the deposition profile: r_w(z) = the hot channel's radius r_m at depth depth0 + z
    (``HotChannel.gaussian(thermo, ξ(z), r_1e(z)).r_core``: the edge of the completely molten
    matter, the slice's wall), vectorised over z (a Python loop over the mesh's node rows, once)."""

    def __init__(self, thermo, xi, r_1e, depth0: float):
        self.thermo, self.xi, self.r_1e, self.depth0 = thermo, xi, r_1e, float(depth0)

    def core(self, z_abs: float, n_rings: int = 8):
        """The hot channel at the absolute depth z_abs (None: nothing melts completely there)."""
        from continuum.solid.hotcore import HotChannel
        xi = float(_scalar_or_call(self.xi, z_abs))
        return HotChannel.gaussian(self.thermo, xi, float(_scalar_or_call(self.r_1e, z_abs)), n_rings)

    def __call__(self, z):
        zz = np.atleast_1d(np.asarray(z, float)) + self.depth0
        out = np.empty(zz.shape)
        for i, za in enumerate(zz):
            c = self.core(float(za))
            if c is None:
                raise InputError("ChannelProblem.xi", float(_scalar_or_call(self.xi, za)),
                                 f"an energy density on the axis above the complete-melting energy "
                                 f"{self.thermo.xi_melt:.4g} J/m3 at every depth of the domain (at "
                                 f"z = {za:.4g} m the deposition profile melts nothing completely: no hot channel)")
            out[i] = c.r_core
        return out if np.ndim(z) else float(out[0])


@dataclass(kw_only=True)
class ChannelProblem(SolidProblem):
    """The channel: a cavity wall r_w(z) from the free surface z = 0 down to z_max, solid out to
    r_out (``meshes.channel``). ``xi``: the absorbed energy density on the axis, a number or a
    callable ξ(z) (the gas piston's ΔP per depth); ``r_wall``: a number or a callable r_w(z).
    ``surface_bc = "roller"`` replaces the free surface by a symmetry plane (u_z = 0): the
    z-invariant strip that must reproduce the depth slice.

    The depth slice's end-state hot channel (``hot_channel``, a ``continuum.solid.hotcore.CoreThermo``,
    with ``r_1e``, the 1/e radius of the Gaussian deposition ξ(r, z) = ξ(z) exp(−r²/r_1e(z)²), a number
    or a callable of the depth): the wall starts at the melt radius r_m(z) (``MeltRadius``; ``r_wall``
    is then derived, not given), every wall segment's piston is the slice's hot-channel ``GasPiston`` at
    its depth (``cavity_law(..., core=HotChannel.gaussian(...))``: the vapour's E_drive as the γ-gas over
    A_v with A_off, the condensed, crushable stop A_cond), and the crystal outside r_m is heated at
    t = 0 by the profile's tail (per cell the exact radial integral of ξ over its mid-depth chord at the
    cell's depth, ``HotChannel.annulus_energy``)."""
    r_wall: object = None                # m, wall radius: number or callable r_w(z) (None with the hot channel)
    r_1e: object = None                  # m, 1/e radius of the Gaussian deposition: number or callable r_1e(z)
    hot_channel: object = None           # CoreThermo of the hot channel (None: the top-hat gas piston)
    z_max: float                         # m, depth of the domain (bottom roller)
    r_out: float = 40e-6                 # m, far radial boundary
    xi: object = 0.0                     # J/m3 on the axis: number or callable ξ(z)
    outer_bc: str = "dashpot"
    surface_bc: str = "free"
    gas_column: bool = False             # the quasi-1D gas column along z (continuum.solid.channel_gas) drives the
                                         # wall instead of the per-depth unloading law (needs PistonParams)
    depth0: float = 0.0                  # m, depth of the mesh's top z = 0 (0: the free surface; > 0: a strip
                                         # of the channel at that depth, for the piston's ξ(z) and delay)
    erosion: bool = False                # erode the crater's ejecta (``Crater``): needs the free surface and the
                                         # gas column (its pressure loads the faces the erosion exposes); 1 rank

    def __post_init__(self):
        super().__post_init__()
        if not _length_ok(self.z_max):
            raise InputError("ChannelProblem.z_max", self.z_max, "a positive finite depth of the domain")
        if not (isinstance(self.depth0, (int, float)) and math.isfinite(self.depth0) and self.depth0 >= 0):
            raise InputError("ChannelProblem.depth0", self.depth0, "a depth >= 0")
        if not _length_ok(self.r_out):
            raise InputError("ChannelProblem.r_out", self.r_out, "a positive finite outer radius")
        if self.r_1e is not None or self.hot_channel is not None:
            self._hot_channel_checks()
        if not (callable(self.r_wall) or isinstance(self.r_wall, (int, float))):
            raise InputError("ChannelProblem.r_wall", self.r_wall, "a wall radius (m) or a callable r_w(z)")
        if not callable(self.r_wall):
            _check_length("ChannelProblem.r_wall", self.r_wall, "a positive initial cavity radius")
            if not self.r_out > 1.5 * self.r_wall:
                raise InputError("ChannelProblem.r_out", self.r_out,
                                 f"an outer radius > 1.5 x the cavity radius ({self.r_wall:.3g} m)")
        if self.gas_column and not isinstance(self.piston, PistonParams):
            raise InputError("ChannelProblem.gas_column", True, "the gas column needs the gas piston (PistonParams)")
        if self.gas_column and self.piston.p_residual > 0:
            raise InputError("ChannelProblem.gas_column", True,
                             "a gas column with PistonParams.p_residual = 0 (the column has no residual floor)")
        if self.erosion and not (self.gas_column and self.surface_bc == "free"):
            raise InputError("ChannelProblem.erosion", True,
                             "erosion with gas_column = true and surface_bc = 'free' (the crater opens to the vacuum "
                             "and the gas column loads the faces it exposes)")
        if self.outer_bc not in OUTER_BCS:
            raise InputError("ChannelProblem.outer_bc", self.outer_bc, "one of " + ", ".join(OUTER_BCS))
        if self.surface_bc not in SURFACE_BCS:
            raise InputError("ChannelProblem.surface_bc", self.surface_bc, "one of " + ", ".join(SURFACE_BCS))
        if not callable(self.xi) and not (isinstance(self.xi, (int, float)) and self.xi >= 0
                                          and math.isfinite(self.xi)):
            raise InputError("ChannelProblem.xi", self.xi, "a non-negative energy density or a callable ξ(z)")


    def _hot_channel_checks(self):
        """The deposition profile's combinations; derives the wall r_w(z) = r_m(depth0 + z)."""
        if self.hot_channel is None:
            raise InputError("ChannelProblem.r_1e", self.r_1e, "a deposition profile needs the hot channel "
                             "(hot_channel = CoreThermo of the material)")
        if self.r_1e is None:
            raise InputError("ChannelProblem.hot_channel", "CoreThermo", "the hot channel with its deposition "
                             "profile r_1e (the channel model has no top-hat hot channel)")
        if not callable(self.r_1e) and not _length_ok(self.r_1e):
            raise InputError("ChannelProblem.r_1e", self.r_1e, "a positive 1/e radius of the deposition (or r_1e(z))")
        if not isinstance(self.piston, PistonParams):
            raise InputError("ChannelProblem.piston", type(self.piston).__name__,
                             "the gas piston (PistonParams) with the hot channel")
        if self.r_wall is not None and not isinstance(self.r_wall, MeltRadius):
            raise InputError("ChannelProblem.r_wall", self.r_wall, "none with the deposition profile (the wall "
                             "starts at the melt radius r_m(z) of the hot channel)")
        self.r_wall = MeltRadius(self.hot_channel, self.xi, self.r_1e, self.depth0)

    def cores(self, z_abs, n_rings: int):
        """The hot channel (``HotChannel``) at each absolute depth of ``z_abs`` (None without one)."""
        if self.hot_channel is None:
            return None
        return [self.r_wall.core(float(z), n_rings) for z in z_abs]


@dataclass(kw_only=True)
class SphereProblem(SolidProblem):
    """Verification geometry: a spherical cavity of radius ``a`` in a shell out to ``b``, meshed as
    the quarter meridian (axis and symmetry plane), under a prescribed uniform pressure."""
    a: float
    b: float
    outer_bc: str = "dashpot"

    def __post_init__(self):
        super().__post_init__()
        _check_length("SphereProblem.a", self.a)
        _check_length("SphereProblem.b", self.b)
        if not self.b > 1.5 * self.a:
            raise InputError("SphereProblem.b", self.b, f"an outer radius > 1.5 x a ({self.a:.3g} m)")
        if self.outer_bc not in OUTER_BCS:
            raise InputError("SphereProblem.outer_bc", self.outer_bc, "one of " + ", ".join(OUTER_BCS))


@dataclass(frozen=True, kw_only=True)
class ChannelSettings(SolverSettings):
    """The slice's settings (radial law ``n_wall``/``h_wall``, ``grading``, ``h_max``; time loop) plus
    the axial size law of the channel and the angular resolution of the sphere."""
    h_surf: float | None = None          # m, first element below the surface (default: the wall's h)
    grading_z: float = 1.06              # geometric ratio of element sizes away from the surface
    h_zmax: float = 2.0e-6               # m, largest axial element
    n_theta: int = 32                    # sphere: elements over the quarter meridian
    ejecta_detach: bool = True           # erosion: ejecta faster than the detachment speed 2 σ_spall / (ρ0 c0)
    ejecta_cone_deg: float = 60.0        # erosion: ejecta move out through the mouth, their mean velocity within
                                         # this half-angle of the upward direction (-z); a wall cell expanding
                                         # radially is not ejecta
    erosion_thinning: float = 0.05       # erosion (ChannelProblem.erosion): an ejecta cell (failed, moving up, open
                                         # to the crater) whose size has fallen below this fraction of its
                                         # reference size is a sheet the mesh no longer resolves: it leaves too
    rezone_wall: bool = False            # the ALE rezone of the wall layer (continuum.solid.channel_rezone); one rank
    rezone_layer: float = 15.0           # its width from the wall / crater edge, in initial wall radii (at the surface)
    rezone_quality: float = 0.5          # rezone when a layer cell's smallest corner sine falls below this ...
    rezone_slide_wall: bool = True       # the wall nodes below the crater slide along the wall in a rezone
    rezone_slide_crater: bool = False    # the crater boundary's nodes inside its straight runs slide along them
    rezone_until: float = math.inf       # no rezone after this time (s): a diagnostic (docs/CHANNEL.md)
    rezone_consistent: bool = False      # the remap's new reference nodes corrected to the overlap densities
                                         # (channel_rezone._consistent_reference; measured, docs/CHANNEL.md)
    rezone_every: int = 10               # ... or its thinnest cell below rezone_ratio of its size after the last
                                         # rezone; checked every this many steps
    shear_viscosity: str = "off"         # the shear part of the artificial viscosity in fluid (molten or cracked)
                                         # cells, with the rezone: "edge" (ρ c_L c Δv_⊥ on every edge's dual face,
                                         # channel_kernel.edge_shear), "tensor" (σ_rz += 2 ρ c_L c h D_rz at the
                                         # points), "off"; its work booked as heat
    hourglass_viscosity: bool = False    # with the rezone: the viscous hourglass resistance of the fluid cells
                                         # (channel_kernel.hourglass_viscosity, Flanagan & Belytschko 1981, the
                                         # bulk q's linear coefficient), its work booked as heat

    def __post_init__(self):
        super().__post_init__()
        if not (isinstance(self.rezone_layer, (int, float)) and math.isfinite(self.rezone_layer)
                and self.rezone_layer > 0):
            raise InputError("ChannelSettings.rezone_layer", self.rezone_layer, "a positive number of wall radii")
        if not (isinstance(self.rezone_quality, (int, float)) and 0.0 < self.rezone_quality < 1.0):
            raise InputError("ChannelSettings.rezone_quality", self.rezone_quality, "a corner sine in (0, 1)")
        if not (isinstance(self.rezone_until, (int, float)) and self.rezone_until > 0):
            raise InputError("ChannelSettings.rezone_until", self.rezone_until, "a positive time in s (inf: always)")
        if not (isinstance(self.rezone_every, int) and self.rezone_every >= 1):
            raise InputError("ChannelSettings.rezone_every", self.rezone_every, "an integer >= 1")
        if self.h_surf is not None:
            _check_length("ChannelSettings.h_surf", self.h_surf)
        _check_length("ChannelSettings.h_zmax", self.h_zmax)
        if not (isinstance(self.ejecta_cone_deg, (int, float)) and 0.0 < self.ejecta_cone_deg <= 90.0):
            raise InputError("ChannelSettings.ejecta_cone_deg", self.ejecta_cone_deg, "an angle in (0, 90] degrees")
        if not (isinstance(self.erosion_thinning, (int, float)) and 0.0 <= self.erosion_thinning < 1.0):
            raise InputError("ChannelSettings.erosion_thinning", self.erosion_thinning, "a fraction in [0, 1)")
        if self.shear_viscosity not in ("edge", "tensor", "off"):
            raise InputError("ChannelSettings.shear_viscosity", self.shear_viscosity, "one of 'edge', 'tensor', 'off'")
        if not (isinstance(self.n_theta, int) and self.n_theta >= 2):
            raise InputError("ChannelSettings.n_theta", self.n_theta, "an integer >= 2")


@dataclass
class ChannelResult:
    t: np.ndarray                        # (n_hist,) s
    X_wall: np.ndarray                   # (n_wall, 2) reference positions of the wall nodes (along the wall)
    x_wall: np.ndarray                   # (n_hist, n_wall, 2) their current positions
    p_wall: np.ndarray                   # (n_hist, n_seg) segment pressures
    energy: dict
    r_max: np.ndarray                    # (n_wall,) largest wall radius reached per wall node
    info: dict = field(default_factory=dict)
    fields: list = field(default_factory=list)
    # fields at the problem's output_times (``fields``: dicts t, X (the reference nodes then: the rezone
    # moves them), u, v (nodal, this rank's dofs), pressure,
    # von_mises, damage, melt (per cell, this rank's cells)); quads_ccw() gives the cells in the
    # counter-clockwise vertex order of XDMF/VTK (for coupling.fields.write_xdmf_series)
    X_nodes: np.ndarray | None = None    # (n_node, 2) reference positions of all nodes
    u_end: np.ndarray | None = None      # (n_node, 2) their displacement at the end
    cells: np.ndarray | None = None      # (n_cells, 4) node indices (tensor-product order)
    boundary_end: np.ndarray | None = None   # (n_rows, 2, 2) with erosion: the remaining matter's inner
                                         # boundary at the end, ejecta in flight out (Crater.end_state)

    @property
    def depth(self) -> np.ndarray:
        return self.X_wall[:, 1]

    @property
    def r_wall(self) -> np.ndarray:
        """(n_hist, n_wall) current radius r of the wall nodes."""
        return self.x_wall[:, :, 0]

    @property
    def r_final(self) -> np.ndarray:
        return self.x_wall[-1, :, 0]

    def quads_ccw(self) -> np.ndarray:
        """The cells' nodes in counter-clockwise order (DOLFINx's tensor-product order 0, 1, 2, 3 ->
        0, 1, 3, 2), oriented by the sign of their reference area."""
        q = self.cells[:, [0, 1, 3, 2]].copy()
        p = self.X_nodes[q]
        area = np.sum(p[:, :, 0] * np.roll(p[:, :, 1], -1, axis=1) - np.roll(p[:, :, 0], -1, axis=1) * p[:, :, 1],
                      axis=1)
        q[area < 0] = q[area < 0][:, ::-1]
        return q


class MeridianOperators:
    """DOLFINx forms of the meridian model, compiled and assembled once into sparse operators."""

    def __init__(self, mesh_data, rho0: float):
        from mpi4py import MPI  # noqa: F401  (mpi4py before dolfinx)
        import basix.ufl
        import dolfinx.fem as fem
        import ufl
        import dolfinx.la as la
        mesh = mesh_data.mesh
        self.mesh = mesh
        self.comm = mesh.comm
        V = fem.functionspace(mesh, ("Lagrange", 1))
        X = ufl.SpatialCoordinate(mesh)
        R = X[0]
        two_pi = 2.0 * math.pi
        u = ufl.TrialFunction(V)

        degree = 2                                                   # 2×2 Gauss points
        Qe = basix.ufl.quadrature_element(mesh.basix_cell(), value_shape=(), degree=degree)
        Q = fem.functionspace(mesh, Qe)
        q = ufl.TestFunction(Q)
        dxq = ufl.dx(metadata={"quadrature_degree": degree})
        # compiled once; assemble() re-assembles them after a rezone moved the reference nodes
        self._forms = [fem.form(q * u.dx(0) * two_pi * R * dxq), fem.form(q * u.dx(1) * two_pi * R * dxq),
                       fem.form(q * u * two_pi * dxq)]                 # ∂_R, ∂_Z, φ/R (all × 2πR)
        self._wform = fem.form(q * two_pi * R * dxq)
        self._qorder = Q.dofmap.list.ravel()                          # rows cell-major: cell c, point k
        self.n_pt = Q.dofmap.list.shape[1]
        w = ufl.TestFunction(V)
        # nodal vectors are local (owned + ghost dofs): a sum over cells is completed on the owner
        # (reverse scatter, add) and copied back to the ghosts (forward scatter)
        self.im = V.dofmap.index_map
        self.n_owned = self.im.size_local
        self._v1 = la.vector(self.im, bs=1)
        self._v2 = la.vector(self.im, bs=2)
        self._mform = fem.form(rho0 * w * two_pi * R * ufl.dx)
        xd = V.tabulate_dof_coordinates()
        self.X = np.ascontiguousarray(xd[:, :2])                    # reference node positions (dof order)
        self.cells = V.dofmap.list.copy()                           # (n_cells, 4) dofs, tensor-product order
        self.n_cells = self.cells.shape[0]
        # geometry node of each dof (degree-1 Lagrange on a degree-1 mesh: the same cell-local order)
        self._g_of_dof = np.empty(self.X.shape[0], np.int64)
        self._g_of_dof[self.cells.ravel()] = mesh.geometry.dofmaps[0].reshape(self.n_cells, -1).ravel()
        self.assemble()
        # vertex -> dof (degree-1 Lagrange: dofs sit on the vertices in the reference order)
        tdim = mesh.topology.dim
        mesh.topology.create_connectivity(tdim, 0)
        mesh.topology.create_connectivity(tdim - 1, 0)
        c2v = mesh.topology.connectivity(tdim, 0).array.reshape(self.n_cells, -1)
        self.v2d = np.empty(mesh.topology.index_map(0).size_local + mesh.topology.index_map(0).num_ghosts, np.int64)
        self.v2d[c2v.ravel()] = self.cells.ravel()
        self.f2v = mesh.topology.connectivity(tdim - 1, 0)
        self.facet_tags = mesh_data.facet_tags

    def assemble(self):
        """Assemble the operators on the mesh's current reference geometry."""
        import dolfinx.fem as fem
        mats = [fem.assemble_matrix(f).to_scipy().tocsr()[self._qorder] for f in self._forms]
        self.DR, self.DZ, self.NH = mats
        self.W = fem.assemble_vector(self._wform).array.copy()[self._qorder]
        self.DRt, self.DZt, self.NHt = (m.T.tocsr() for m in (self.DR, self.DZ, self.NH))
        self.M = self.complete(fem.assemble_vector(self._mform).array.copy())
        self.cell_R = self.X[self.cells, 0].mean(axis=1)            # for messages
        self.cell_Z = self.X[self.cells, 1].mean(axis=1)

    def mass_shares(self, rho0: float, cells_sel=None) -> np.ndarray:
        """(n_sel, 4) the lumped mass shares ∫ ρ0 φ_a 2π R dA of the selected cells' nodes (all cells
        when None), from the assembled operators: NH[(c, k), a] = 2π w_k φ_a(x_k) (2×2 Gauss, exact for
        these integrands) and W = 2π R w_k, so R_k = W / Σ_a NH[(c, k), a] (Σ_a φ_a = 1)."""
        sel = np.arange(len(self.cells)) if cells_sel is None else np.asarray(cells_sel)
        npt = self.n_pt
        NH = self.NH.tocsr()
        pts = sel[:, None] * npt + np.arange(npt)[None, :]                    # (n_sel, n_pt) rows
        R_pt = self.W[pts] / np.asarray(NH[pts.ravel()].sum(axis=1)).reshape(pts.shape)
        cn = self.cells[sel]
        phi_w = np.asarray(NH[np.repeat(pts[:, :, None], 4, axis=2).ravel(),
                              np.repeat(cn[:, None, :], npt, axis=1).ravel()]).reshape(len(sel), npt, 4)
        return rho0 * np.einsum("cka,ck->ca", phi_w, R_pt)

    def move_reference(self, X_new):
        """Put the reference nodes at X_new (n_node, 2), in place (``self.X`` keeps its identity),
        and re-assemble (one rank: the channel's rezone is serial)."""
        self.X[:] = X_new
        self.mesh.geometry.x[self._g_of_dof, 0] = X_new[:, 0]
        self.mesh.geometry.x[self._g_of_dof, 1] = X_new[:, 1]
        self.assemble()

    def complete(self, a):
        """A nodal array of partial (per-rank) sums (n_local,) or (n_local, 2) -> the total on every
        local dof (owned and ghost); the identity on one rank."""
        import dolfinx.la as la
        vec = self._v2 if a.ndim == 2 else self._v1
        vec.array[:] = a.ravel()
        vec.scatter_reverse(la.InsertMode.add)
        vec.scatter_forward()
        return vec.array.reshape(a.shape).copy()

    def facets(self, tag: int) -> np.ndarray:
        """(n, 2) dof pairs of the boundary facets with this tag."""
        ids = self.facet_tags.find(tag)
        v = np.array([self.f2v.links(f) for f in ids], dtype=np.int64).reshape(-1, 2)
        return self.v2d[v]

    def nodes(self, tag: int) -> np.ndarray:
        return np.unique(self.facets(tag))

    def grad(self, ur, uz):
        """(F_rr, F_rz, F_zr, F_zz, F_θθ) at the Gauss points."""
        DR, DZ, NH, W = self.DR, self.DZ, self.NH, self.W
        return (1.0 + DR @ ur / W, DZ @ ur / W, DR @ uz / W, 1.0 + DZ @ uz / W, 1.0 + NH @ ur / W)


class Element:
    """The F-bar Q1 element on the operators: kinematics, internal forces and cell sizes, compiled
    (``continuum.solid.channel_kernel``), with the numpy expressions as the reference
    (``*_reference``, tested equal)."""

    def __init__(self, ops: MeridianOperators):
        self.ops = ops
        pat = [(m.indptr, m.indices) for m in (ops.DR, ops.DZ, ops.NH)]
        if any(not (np.array_equal(pat[0][0], p[0]) and np.array_equal(pat[0][1], p[1])) for p in pat[1:]):
            raise RuntimeError("channel operators do not share one sparsity pattern")
        i64 = lambda a: np.ascontiguousarray(a, dtype=np.int64)  # noqa: E731
        self.P = (i64(ops.DR.indptr), i64(ops.DR.indices), ops.DR.data, ops.DZ.data, ops.NH.data, ops.W)
        self.n_pt = ops.n_pt
        n_q = len(ops.W)
        n_c = n_q // self.n_pt
        self.V = np.ascontiguousarray(ops.W.reshape(n_c, self.n_pt).sum(axis=1))   # reference cell volumes
        self.Fq = [np.empty(n_q) for _ in range(5)]
        self.J, self.J0 = np.empty(n_q), np.empty(n_c)
        self.F = np.zeros((n_q, 3, 3))
        self.S = np.empty(n_c)
        self.f = np.zeros((ops.X.shape[0], 2))
        self.h = np.empty(n_c)
        self.hv = np.empty(n_c)
        self.cells = np.ascontiguousarray(ops.cells, dtype=np.int64)
        self.alive = np.ones(n_c, np.uint8)      # 0: an eroded cell (crater ejecta), no force, no say in the step

    @property
    def Ftt(self):
        return self.Fq[4]

    def kinematics(self, u) -> float:
        """F at the points, J, the cells' J0 and F̄ (self.F) of the displacement u (n_node, 2);
        returns min(J, J0, F_θθ) (<= 0: an inverted element, F̄ then not set)."""
        from continuum.solid import channel_kernel as ck
        ur, uz = np.ascontiguousarray(u[:, 0]), np.ascontiguousarray(u[:, 1])
        ck.grad5(*self.P, ur, uz, *self.Fq)
        return ck.fbar(self.n_pt, self.ops.W, self.V, *self.Fq, self.J, self.J0, self.F, self.alive)

    def force(self, sig, qc):
        """Internal nodal forces (n_node, 2) of the Cauchy stress sig (n_q, 3, 3) and the cells'
        viscous pressure qc at the current kinematics (a view of a buffer: copy to keep)."""
        from continuum.solid import channel_kernel as ck
        ck.internal_force(self.n_pt, *self.P, self.V, *self.Fq, self.J, self.J0,
                          np.ascontiguousarray(sig, dtype=float), qc, self.S, self.f, self.alive)
        return self.f

    def visc_length(self, u, v):
        from continuum.solid import channel_kernel as ck
        return ck.visc_length(self.ops.X, np.ascontiguousarray(u), np.ascontiguousarray(v), self.cells, self.hv)

    def size(self, u):
        from continuum.solid import channel_kernel as ck
        return ck.cell_size(self.ops.X, np.ascontiguousarray(u), self.cells, self.h)

    # ---- the numpy reference (the obviously-right expressions)
    def kinematics_reference(self, u):
        ops = self.ops
        Frr, Frz, Fzr, Fzz, Ftt = ops.grad(u[:, 0], u[:, 1])
        J = (Frr * Fzz - Frz * Fzr) * Ftt
        n_c = len(J) // self.n_pt
        cell_of_q = np.repeat(np.arange(n_c), self.n_pt)
        J0 = np.bincount(cell_of_q, weights=ops.W * J, minlength=n_c) / self.V
        al = (J0[cell_of_q] / J) ** (1.0 / 3.0)
        F = np.zeros((len(J), 3, 3))
        F[:, 0, 0], F[:, 0, 1], F[:, 1, 0], F[:, 1, 1], F[:, 2, 2] = (al * Frr, al * Frz, al * Fzr, al * Fzz,
                                                                      al * Ftt)
        return (Frr, Frz, Fzr, Fzz, Ftt, J), J0, F

    def force_reference(self, u, sig, qc):
        ops = self.ops
        (Frr, Frz, Fzr, Fzz, Ftt, J), J0, _ = self.kinematics_reference(u)
        cell_of_q = np.repeat(np.arange(len(J0)), self.n_pt)
        J0q, qq = J0[cell_of_q], qc[cell_of_q]
        t_rr = J0q * (sig[:, 0, 0] - qq)
        t_zz = J0q * (sig[:, 1, 1] - qq)
        t_tt = J0q * (sig[:, 2, 2] - qq)
        t_rz = J0q * 0.5 * (sig[:, 0, 1] + sig[:, 1, 0])
        tr3 = (t_rr + t_zz + t_tt) / 3.0
        # volumetric part: the cell's mean of tr τ / 3 acting on its exact volume change
        S = np.bincount(cell_of_q, weights=ops.W * tr3, minlength=len(J0))
        pv = S[cell_of_q] * J / (self.V[cell_of_q] * J0q)
        a_rr, a_zz, a_tt = t_rr - tr3 + pv, t_zz - tr3 + pv, t_tt - tr3 + pv
        d2 = Frr * Fzz - Frz * Fzr
        i_rr, i_rz, i_zr, i_zz = Fzz / d2, -Frz / d2, -Fzr / d2, Frr / d2      # F^{-1} (2×2 block)
        P_rr = a_rr * i_rr + t_rz * i_rz
        P_rz = a_rr * i_zr + t_rz * i_zz
        P_zr = t_rz * i_rr + a_zz * i_rz
        P_zz = t_rz * i_zr + a_zz * i_zz
        P_tt = a_tt / Ftt
        f_r = ops.DRt @ P_rr + ops.DZt @ P_rz + ops.NHt @ P_tt
        f_z = ops.DRt @ P_zr + ops.DZt @ P_zz
        return np.stack([f_r, f_z], axis=1)

    def size_reference(self, u):
        xc = (self.ops.X + u)[self.ops.cells]                    # (n_c, 4, 2), tensor-product order
        m1 = np.linalg.norm(0.5 * (xc[:, 0] + xc[:, 2]) - 0.5 * (xc[:, 1] + xc[:, 3]), axis=1)
        m2 = np.linalg.norm(0.5 * (xc[:, 0] + xc[:, 1]) - 0.5 * (xc[:, 2] + xc[:, 3]), axis=1)
        d1 = np.linalg.norm(xc[:, 3] - xc[:, 0], axis=1)
        d2 = np.linalg.norm(xc[:, 2] - xc[:, 1], axis=1)
        a_ = 0.5 * np.abs((xc[:, 3, 0] - xc[:, 0, 0]) * (xc[:, 2, 1] - xc[:, 1, 1])
                          - (xc[:, 3, 1] - xc[:, 0, 1]) * (xc[:, 2, 0] - xc[:, 1, 0]))
        return np.minimum(np.minimum(m1, m2), math.sqrt(2.0) * a_ / np.maximum(d1, d2))


def _wall_segments(ops: MeridianOperators, tag: int, sphere: bool):
    """Wall facets ordered along the wall (by depth on the channel, by the angle from the axis on
    the sphere), each oriented so that rot(x_b − x_a) = (−t_z, t_r) points into the solid; and the
    wall nodes in that order."""
    seg = ops.facets(tag)
    X = ops.X
    mid = 0.5 * (X[seg[:, 0]] + X[seg[:, 1]])
    key = np.arctan2(mid[:, 0], mid[:, 1]) if sphere else mid[:, 1]
    seg = seg[np.argsort(key)]
    # inward normal (into the solid): the cell adjacent to the facet lies on that side
    t = X[seg[:, 1]] - X[seg[:, 0]]
    nrm = np.stack([-t[:, 1], t[:, 0]], axis=1)
    cen = _adjacent_cell_centres(ops, seg)
    flip = np.einsum("ij,ij->i", cen - 0.5 * (X[seg[:, 0]] + X[seg[:, 1]]), nrm) < 0
    seg[flip] = seg[flip][:, ::-1]
    # the wall nodes in order along the wall
    pts = np.unique(seg)
    pm = X[pts]
    kp = np.arctan2(pm[:, 0], pm[:, 1]) if sphere else pm[:, 1]
    return seg, pts[np.argsort(kp)]


def _adjacent_cell_centres(ops, seg):
    """Centre of the cell that holds both nodes of each facet."""
    cells = ops.cells
    n = ops.X.shape[0]
    # node -> cells incidence (sparse), then the common cell of the two nodes
    import scipy.sparse as sp
    rows = cells.ravel()
    cols = np.repeat(np.arange(cells.shape[0]), cells.shape[1])
    inc = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, cells.shape[0]))
    both = inc[seg[:, 0]].multiply(inc[seg[:, 1]]).tocsr()
    c = np.asarray(both.argmax(axis=1)).ravel()
    return ops.X[cells[c]].mean(axis=1)


def _outer_boundary(ops, tag, X):
    """Per node of the outer boundary: its area (2π R weight, linear facets), unit outward normal."""
    seg = ops.facets(tag)
    if seg.size == 0:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 2))
    xa, xb = X[seg[:, 0]], X[seg[:, 1]]
    L = np.linalg.norm(xb - xa, axis=1)
    t = (xb - xa) / L[:, None]
    nrm = np.stack([t[:, 1], -t[:, 0]], axis=1)
    cen = _adjacent_cell_centres(ops, seg)
    flip = np.einsum("ij,ij->i", cen - 0.5 * (xa + xb), nrm) > 0     # outward = away from the cell
    nrm[flip] *= -1.0
    Aa = 2.0 * math.pi * L * (2.0 * xa[:, 0] + xb[:, 0]) / 6.0
    Ab = 2.0 * math.pi * L * (xa[:, 0] + 2.0 * xb[:, 0]) / 6.0
    nodes = np.unique(seg)
    idx = np.searchsorted(nodes, seg)
    area = np.zeros(len(nodes))
    nsum = np.zeros((len(nodes), 2))
    np.add.at(area, idx[:, 0], Aa)
    np.add.at(area, idx[:, 1], Ab)
    np.add.at(nsum, idx[:, 0], Aa[:, None] * nrm)
    np.add.at(nsum, idx[:, 1], Ab[:, None] * nrm)
    nhat = nsum / np.maximum(np.linalg.norm(nsum, axis=1), 1e-300)[:, None]
    return nodes, area, nhat


class UniformPressure:
    """A prescribed cavity pressure p(t), the same on every wall segment (verification)."""

    def __init__(self, law, n_seg):
        self.law, self.n_seg = law, n_seg
        self.t_unloaded = getattr(law, "t_unloaded", None)

    def pressure(self, t, r_seg, out, r_face=None):
        out[:] = self.law(t, float(r_seg[0]) if len(r_seg) else 0.0)
        return out

    def stiffness(self, r_seg, out):
        out[:] = 0.0
        return out

    def describe(self):
        return self.law.describe() if hasattr(self.law, "describe") else {"kind": "prescribed"}


class SegmentPistons:
    """The gas piston on every wall segment: row k of ``PP`` is ``GasPiston.as_array()`` of the
    piston contract at the segment's depth (ξ(z_k), initial radius r_w(z_k), delay t_d(z_k));
    evaluated by the compiled ``continuum.solid.channel_kernel``. The Python ``GasPiston``s stay
    the reference (``laws``)."""

    def __init__(self, params: PistonParams, xi, r0, z, rho_material, cores=None):
        cores = [None] * len(r0) if cores is None else cores
        self.hot = cores[0] is not None if len(cores) else False
        self.laws = [cavity_law(params, xi=float(x), r_b=float(r), z=float(zz), rho_material=rho_material, core=c)
                     for x, r, zz, c in zip(xi, r0, z, cores)]
        self.PP = np.ascontiguousarray(np.stack([g.as_array() for g in self.laws]))
        self.t_unloaded = max(g.t_unloaded for g in self.laws)

    def pressure(self, t, r_seg, out, r_face=None):
        from continuum.solid.channel_kernel import column_pressure
        return column_pressure(self.PP, float(t), r_seg, out)

    def stiffness(self, r_seg, out):
        from continuum.solid.channel_kernel import column_stiffness
        return column_stiffness(self.PP, r_seg, out)

    def describe(self):
        d = self.laws[0].describe()
        out = {"kind": "gas piston per wall segment", "n_segments": len(self.laws),
               "dP_Pa_surface": self.laws[0].dP, "dP_Pa_bottom": self.laws[-1].dP,
               "t_delay_s_bottom": self.laws[-1].t_d, "gamma": d["gamma"], "tau": d["tau"],
               "contract": "hot channel (deposition profile)" if self.hot else "top-hat gas in the beam radius"}
        if self.hot:
            top, bot = self.laws[0].core, self.laws[-1].core
            out["kind"] = "hot-channel gas piston per wall segment (the slice's end-state law)"
            out["hot_channel_surface"] = top.describe()
            out["hot_channel_bottom"] = bot.describe()
        return out


class ColumnPistons:
    """The gas column (``continuum.solid.channel_gas.GasColumn``) on the wall segments: its cell
    pressures drive the wall, plus each segment's liquid stop of the piston contract (the compiled
    law of ``SegmentPistons`` with the gas part removed, ΔP = 0). The column is advanced to each
    time the solid asks for, with the wall's current areas (cells: π r_seg², faces: π r_node²)."""

    def __init__(self, seg_law: SegmentPistons, dz, open_mouth: bool):
        from continuum.solid._piston_kernel import P_DP, P_PRES
        from continuum.solid.channel_gas import GasColumn
        laws = seg_law.laws
        self.seg = seg_law
        self.PP_liq = seg_law.PP.copy()
        self.PP_liq[:, P_DP] = 0.0
        self.PP_liq[:, P_PRES] = 0.0
        # the segment laws' gas: ΔP over A0 (with the hot channel: ΔP = (γ−1) E_drive/A_v over A_v, the
        # vapour's energy per length E_drive), in the part of the cavity open to the vapour, A − A_off
        # (A_off: the channel's liquid; 0 for the top hat), floored as GasPiston._gas_area floors it
        A0 = np.array([g.A0 for g in laws])
        p0 = np.array([g.dP for g in laws])
        if np.any(~(A0 > 0)):
            k = int(np.argmin(A0))
            raise InputError("ChannelProblem.gas_column", True,
                             f"vapour at every depth (the hot channel at wall segment {k} has no matter above "
                             f"complete vaporisation: ξ on the axis below ξ_vap); use the per-depth piston law")
        self.A_off = np.array([g.A_off for g in laws])
        self.A_floor = np.where(self.A_off > 0.0, 1e-3 * A0, 0.0)
        # faces: the mean of the two cells' (the ends: their cell's)
        self.A_off_f = np.concatenate([self.A_off[:1], 0.5 * (self.A_off[1:] + self.A_off[:-1]), self.A_off[-1:]])
        self.A_floor_f = np.concatenate([self.A_floor[:1], 0.5 * (self.A_floor[1:] + self.A_floor[:-1]),
                                         self.A_floor[-1:]])
        self.col = GasColumn(dz, A0, p0, laws[0].p.rho0, laws[0].p.gamma, open_mouth)
        self.t = 0.0
        self.Af = None
        self.t_unloaded = None                       # the column says when (no delay law)
        self._liq = np.zeros(len(laws))

    def gas_area(self, r, faces=False):
        """The area open to the vapour, max(π r² − A_off, floor), of the cells (radii r of the
        segments) or of the faces (radii of the wall nodes)."""
        A_off, floor = (self.A_off_f, self.A_floor_f) if faces else (self.A_off, self.A_floor)
        return np.maximum(math.pi * r * r - A_off, floor)

    def pressure(self, t, r_seg, out, r_face=None):
        from continuum.solid.channel_kernel import column_pressure
        A = self.gas_area(r_seg)
        Af = self.gas_area(r_face, faces=True)
        if self.Af is None:
            self.Af = Af
        if t > self.t:
            self.col.advance(A, self.Af, Af, t - self.t)
            self.t = t
        self.Af = Af
        column_pressure(self.PP_liq, float(t), r_seg, self._liq)
        out[:] = self.col.p + self._liq
        return out

    def stiffness(self, r_seg, out):
        from continuum.solid.channel_kernel import column_stiffness
        # the adiabatic gas's |dp/dr| = 2γ p (A/A_gas) / r per segment (GasPiston.stiffness), plus the
        # liquid stop's
        column_stiffness(self.PP_liq, r_seg, out)
        out += 2.0 * self.col.gamma * self.col.p * (math.pi * r_seg * r_seg / self.gas_area(r_seg)) / r_seg
        return out

    def describe(self):
        d = self.seg.describe()
        d.update({"kind": "quasi-1D gas column along z (open mouth)" if self.col.open_mouth else
                  "quasi-1D gas column along z (closed)", "vented_mass_kg": float(self.col.vented[0]),
                  "vented_energy_J": float(self.col.vented[1]), "gas_mass0_kg": self.col.mass0,
                  "gas_energy0_J": self.col.energy0, "gas_energy_J": self.col.energy(),
                  "gas_substeps": int(self.col.n_sub)})
        return d


class Crater:
    """Erosion of the crater's ejecta on the structured channel mesh (``ChannelProblem.erosion``).

    The mesh is rows k (reference depth intervals, k = 0 at the free surface; row k = wall segment
    k = gas-column cell k) × columns j (j = 0 at the wall). The crater is, per row, the first live
    column ``jw[k]``: the cells j < jw[k] of row k are eroded. A cell may be eroded only if it is

    * *exposed to the vacuum through the crater*: it is its row's innermost live cell and the cell
      above it is eroded (or it is in the top row): ejecta leave through the open surface, never
      from inside the body;
    * *failed*: the majority of its points cracked (damage >= 0.5) or molten — it carries no
      tension, so nothing holds it to the body;
    * *moving out*: the mean velocity of its nodes points up, toward the vacuum, within the cone
      ``ChannelSettings.ejecta_cone_deg`` (60°) about −z — a wall cell that
      expands radially with the channel is not ejecta — or it is a fragment held to live cells by
      one face only (a fin of failed matter left in the crater by the jagged erosion front) — and
      faster than the detachment speed 2 σ_s/(ρ0 c0) (the free-surface pull-back velocity of the
      material's spall strength σ_s: the speed at which a spalled layer leaves the body; 64 m/s
      for LiF);
    * and *no longer followable by the Lagrangian mesh*: one of its points has det F <= 0 in the
      step's new configuration.

    A cell that inverts without all four (a wall cell deep in the channel, an intact cell) stops the
    run with the inverted-element ``SolverError``. On erosion the cell's mass (its lumped share of
    each node, ∫ ρ0 φ_a dV_0), kinetic energy (½ m_a |v_a|² of those shares) and internal energy
    (∫ ρ0 (e − e_0) dV_0) leave the solid as crater ejecta and are booked in the energy balance; a
    node with no live cell left is frozen. The load moves onto the faces the erosion exposes: the
    innermost live cell's inner face in every row is the row's wall (the gas column's radius there,
    its pressure p_k); a top face of row k exposed by the row above (k − 1) carries that row's gas
    pressure p_{k−1}, an exposed bottom face p_{k+1}; the top of row 0 stays the free surface (the
    vacuum above it: traction free). One rank only (the crater bookkeeping is serial)."""

    def __init__(self, ops, rho0: float, cone_deg: float = 60.0, v_detach: float = 0.0):
        X, cells = ops.X, ops.cells
        self.cone_deg = float(cone_deg)
        self.v_detach = float(v_detach)
        from continuum.solid.channel_rezone import structured_grid
        # rows of nodes: one reference depth each (the structured mesh's z law); columns by radius
        self.node, self.cell, self.row, self.col, self.levels = structured_grid(X, cells)
        self.X = X
        self.cellnodes = cells
        self.n_rows, self.n_cols = n_rows, n_cols = self.cell.shape
        self.mass_shares(ops, rho0)
        self.live_per_node = np.bincount(cells.ravel(), minlength=len(X))
        self.alive_grid = np.ones((n_rows, n_cols), bool)
        self.n_eroded = 0
        self.thinned = 0                                  # of them eroded as thinned sheets (not inverted)
        self.refusal = ""                                 # why the last inverted cell was not ejecta
        self.mass = self.kinetic = self.internal = 0.0
        self.events = []                                  # (t, row, col)
        self.faces()

    def mass_shares(self, ops, rho0):
        """The lumped mass shares of each cell's nodes (``m_cn``, ``MeridianOperators.mass_shares``;
        again after a rezone)."""
        self.m_cn = ops.mass_shares(rho0)
        return self.m_cn

    def faces(self):
        """The loaded faces of the current crater: ``seg`` (n, 2) node pairs oriented so that
        rot(x_b − x_a) points into the solid, ``pidx`` the gas row whose pressure loads each (the
        row of the eroded cell across the face; the wall's own row on the original wall);
        ``inner`` (n_rows, 2) each row's wall face (the inner face of its first live cell, the gas
        column's radius there); ``fn`` (n_rows + 1) the wall node at each row boundary (the
        narrower of the two rows' walls)."""
        nd, n, nc = self.node, self.n_rows, self.n_cols
        A = self.alive_grid
        k, j = np.nonzero(A)
        parts = []
        # inner face (solid at larger r): the wall (j = 0) or an eroded cell of the same row inside
        m = (j == 0) | ~A[k, np.maximum(j - 1, 0)]
        parts.append((nd[k[m] + 1, j[m]], nd[k[m], j[m]], k[m]))
        # outer face: an eroded cell of the same row outside
        m = (j < nc - 1) & ~A[k, np.minimum(j + 1, nc - 1)]
        parts.append((nd[k[m], j[m] + 1], nd[k[m] + 1, j[m] + 1], k[m]))
        # top face: an eroded cell above (the top row's top is the free surface: no load)
        m = (k > 0) & ~A[np.maximum(k - 1, 0), j]
        parts.append((nd[k[m], j[m]], nd[k[m], j[m] + 1], k[m] - 1))
        # bottom face: an eroded cell below
        m = (k < n - 1) & ~A[np.minimum(k + 1, n - 1), j]
        parts.append((nd[k[m] + 1, j[m] + 1], nd[k[m] + 1, j[m]], k[m] + 1))
        self.seg = np.stack([np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])], axis=1)
        self.pidx = np.concatenate([p[2] for p in parts])
        jw = np.argmax(A, axis=1)                         # first live column per row
        self.jw = jw
        self.inner = np.stack([nd[np.arange(n) + 1, jw], nd[np.arange(n), jw]], axis=1)
        jf = np.concatenate([[jw[0]], np.minimum(jw[:-1], jw[1:]), [jw[-1]]])
        self.fn = nd[np.arange(n + 1), jf]

    def open_to_crater(self, k, j) -> bool:
        """Cell (k, j) has a face on the vacuum: the free surface, or an eroded neighbour."""
        A = self.alive_grid
        return bool(k == 0 or not A[k - 1, j] or (j > 0 and not A[k, j - 1])
                    or (j + 1 < self.n_cols and not A[k, j + 1]) or (k + 1 < self.n_rows and not A[k + 1, j]))

    def path(self, c, failed_c, v=None):
        """The shortest chain of live failed cells from c (inclusive) to one open to the crater
        (breadth-first over face neighbours), each of them leaving too (``leaving``, when v is
        given: the chain is a detached stream, not the molten wall it may run along), or None."""
        A = self.alive_grid
        start = (int(self.row[c]), int(self.col[c]))
        prev = {start: None}
        todo = [start]
        while todo:
            nxt = []
            for kj in todo:
                if self.open_to_crater(*kj):
                    out = []
                    while kj is not None:
                        out.append(int(self.cell[kj]))
                        kj = prev[kj]
                    return out
                k, j = kj
                for nk, nj in ((k - 1, j), (k, j - 1), (k, j + 1), (k + 1, j)):
                    if (0 <= nk < self.n_rows and 0 <= nj < self.n_cols and A[nk, nj] and (nk, nj) not in prev
                            and failed_c[self.cell[nk, nj]]
                            and (v is None or self.leaving(self.cell[nk, nj], v))):
                        prev[(nk, nj)] = kj
                        nxt.append((nk, nj))
            todo = nxt
        return None

    def moving_out(self, c, v) -> bool:
        """The cell's mean velocity points up (toward the vacuum) within the cone half-angle."""
        vm = np.mean(v[self.cellnodes[c]], axis=0)
        return bool(-vm[1] > math.cos(math.radians(self.cone_deg)) * math.hypot(vm[0], vm[1]))

    def attached(self, c) -> int:
        """How many of the cell's faces hold it to live cells."""
        A = self.alive_grid
        k, j = int(self.row[c]), int(self.col[c])
        # (int each term: numpy booleans add as a logical or)
        return (int(k > 0 and bool(A[k - 1, j])) + int(k + 1 < self.n_rows and bool(A[k + 1, j]))
                + int(j > 0 and bool(A[k, j - 1])) + int(j + 1 < self.n_cols and bool(A[k, j + 1])))

    def leaving(self, c, v) -> bool:
        """Faster than the detachment speed, and moving out through the mouth or a fragment held
        by one face only (a fin of failed matter in the crater: it carries no tension)."""
        vm = np.mean(v[self.cellnodes[c]], axis=0)
        if math.hypot(vm[0], vm[1]) < self.v_detach:
            return False
        return self.moving_out(c, v) or self.attached(c) <= 1

    def ejecta(self, c, v, failed_c):
        """The cells to erode with the inverted cell c, or None: c and its chain to the crater
        (``path``) all failed, c moving up (v_z < 0, toward the vacuum)."""
        if not self.alive_grid[self.row[c], self.col[c]]:
            return []
        if not failed_c[c] or not self.leaving(c, v):
            return None
        return self.path(c, failed_c, v)

    def erode(self, c, v, ie_c, t, M, fix_r, fix_z, alive):
        """Remove cell c: its mass shares, kinetic and internal energy -> ejecta."""
        k, j = int(self.row[c]), int(self.col[c])
        nodes = self.cellnodes[c]
        mc = self.m_cn[c]
        vm = np.sum(mc[:, None] * v[nodes], axis=0) / float(mc.sum())
        self.mass += float(mc.sum())
        self.kinetic += 0.5 * float(np.sum(mc * np.sum(v[nodes] ** 2, axis=1)))
        self.internal += float(ie_c)
        M[nodes] -= mc
        self.live_per_node[nodes] -= 1
        dead = nodes[self.live_per_node[nodes] == 0]
        M[dead] = 1.0                                     # frozen (mass counted out above)
        fix_r[dead] = True
        fix_z[dead] = True
        v[dead] = 0.0
        alive[c] = 0
        self.alive_grid[k, j] = False
        if not self.alive_grid[k].any():
            raise SolverError(f"channel: the crater reached the outer boundary at depth row {k} (t={t*1e9:.4g} ns)")
        self.n_eroded += 1
        self.events.append((float(t), k, j, float(vm[0]), float(vm[1])))   # time, row, col, mean v_r, v_z
        self.faces()

    def in_flight(self, v, failed_c) -> np.ndarray:
        """(n_rows, n_cols) the live cells that are crater ejecta in flight: failed (``failed_c``),
        leaving (``leaving``: faster than the detachment speed, out through the mouth or a fin held by
        one face) and connected to the crater's vacuum through such cells (``path``) — every cell the
        erosion would remove as soon as the mesh could no longer follow it (the erosion waits for an
        inverted point only because until then the Lagrangian mesh can carry the ejecta). Peeled
        until none is left, since a removed cell exposes the next; the same tests as ``ejecta``,
        vectorised over the grid. The crater itself is not changed."""
        A = self.alive_grid.copy()
        vm = v[self.cellnodes].mean(axis=1)                               # (n_c, 2) mean nodal velocity
        speed = np.hypot(vm[:, 0], vm[:, 1])
        cand_c = failed_c & (speed >= self.v_detach)
        out_c = -vm[:, 1] > math.cos(math.radians(self.cone_deg)) * speed
        cand, out = cand_c[self.cell], out_c[self.cell]
        flying = np.zeros_like(A)

        def shifted(G, fill):
            """The four face neighbours' values of G (fill outside the grid)."""
            up = np.full_like(G, fill); up[1:] = G[:-1]
            dn = np.full_like(G, fill); dn[:-1] = G[1:]
            lf = np.full_like(G, fill); lf[:, 1:] = G[:, :-1]
            rt = np.full_like(G, fill); rt[:, :-1] = G[:, 1:]
            return up, dn, lf, rt

        while True:
            nb = shifted(A, True)
            open_ = ~(nb[0] & nb[1] & nb[2] & nb[3])
            open_[0] = True                                               # the free surface above row 0
            nb0 = shifted(A, False)
            attached = sum(x.astype(int) for x in nb0)
            leave = A & cand & (out | (attached <= 1))
            F = leave & open_
            while True:                                                   # chains of leaving cells
                grown = leave & (F | np.logical_or.reduce(shifted(F, False)))
                if np.array_equal(grown, F):
                    break
                F = grown
            if not F.any():
                return flying
            flying |= F
            A &= ~F

    def end_state(self, x, v, failed_c) -> dict:
        """The crater at the run's end, read as the paper reads a crater after the event: the ejecta
        still in flight (``in_flight``) taken out, the remaining matter's inner boundary per row (the
        inner face of each row's first remaining cell, current positions ``x``). Returns
        ``in_flight_cells``, ``in_flight_mass_kg`` and ``boundary`` (n_rows, 2, 2): per row the (r, z)
        of the face's top and bottom nodes."""
        fly = self.in_flight(v, failed_c)
        A = self.alive_grid & ~fly
        jw = np.argmax(A, axis=1)
        k = np.arange(self.n_rows)
        top, bot = self.node[k, jw], self.node[k + 1, jw]
        b = np.stack([x[top], x[bot]], axis=1)
        b[~A.any(axis=1)] = np.nan                                        # a row with nothing left
        return {"in_flight_cells": int(fly.sum()), "in_flight_mass_kg": float(self.m_cn[self.cell[fly]].sum()),
                "boundary": b}

    def describe(self) -> dict:
        rows = np.flatnonzero(~self.alive_grid.all(axis=1))
        depth = float(self.levels[rows.max() + 1]) if len(rows) else 0.0
        return {"cells_eroded": self.n_eroded, "cells_eroded_thinned": self.thinned, "ejecta_mass_kg": self.mass, "ejecta_kinetic_J": self.kinetic,
                "ejecta_internal_J": self.internal, "crater_depth_m": depth,
                "crater_radius_m_reference": float(self.X[self.node[0, self.jw[0]], 0]),
                "v_detach_m_s": self.v_detach,
                "events": [(t, k, j, float(self.levels[k]), vr, vz) for t, k, j, vr, vz in self.events],
                "first_live_column_per_row": self.jw.tolist()[:64]}


def _heat_points(mat, state, idx, de):
    """Add the heat de (J/kg) to the EOS energy of the points idx at fixed deformation
    (``MaterialModel.set_energy`` on those points only: p, T and phase follow, σ shifts by −Δp)."""
    keys = [k for k in ("rho", "damage", "p", "e_v", "e", "W_s", "T", "melt_frac", "melted", "melted_ever",
                        "sigma", "sigma_principal") if k in state]
    sub = {k: np.asarray(state[k])[idx] for k in keys}
    mat.set_energy(sub, sub["e_v"] + de)
    for k in keys:
        a = np.array(state[k], copy=True) if not isinstance(state[k], np.ndarray) else state[k]
        a[idx] = sub[k]
        state[k] = a


def _tail_heating(mat, state, ops, X, Xm_g, laws, n_pt):
    """The tail of the deposition profile heats the crystal outside the hot channel, isochorically at
    t = 0, as in the slice: every cell takes the mean of ξ(r) over its mid-depth chord r_in … r_out at
    its row's depth (the exact radial integral ``HotChannel.annulus_energy`` of the row's wall segment's
    hot channel, divided by ρ0 π (r_out² − r_in²)) at all its points; r_in, r_out the means of the two
    innermost and the two outermost reference nodes of the cell. On a z-invariant strip this is the
    slice's cell average exactly; where the wall slants, the chord's annulus differs from the cell's
    volume by O(h² r_w''): the deposited energy per row is then ρ0 Σ V_c e_c, not ∫ξ dA dz exactly."""
    Xc = X[ops.cells]                                     # (n_c, 4, 2) reference nodes of the cells
    Rs = np.sort(Xc[:, :, 0], axis=1)
    r_in, r_out = 0.5 * (Rs[:, 0] + Rs[:, 1]), 0.5 * (Rs[:, 2] + Rs[:, 3])
    # the structured mesh: a cell's mean depth is its row's wall-segment mid depth
    row = np.searchsorted(Xm_g[:, 1], Xc[:, :, 1].mean(axis=1) - 1e-6 * float(np.min(np.diff(Xm_g[:, 1]))
                                                                               if len(Xm_g) > 1 else 0.0))
    row = np.clip(row, 0, len(Xm_g) - 1)
    E = np.empty(len(r_in))
    for k in np.unique(row):                              # one hot channel per row (setup only)
        m = row == k
        E[m] = laws[k].core.annulus_energy(r_in[m], r_out[m])
    e = E / (mat.rho0 * math.pi * (r_out ** 2 - r_in ** 2))
    mat.set_energy(state, np.repeat(e, n_pt))


def mesh_nodes(pb, st: ChannelSettings):
    """(node positions, first wall element) of the problem's meridian mesh: the size laws of
    ``meshes.channel`` with the settings' h_wall / h_surf, else r_wall(0) / n_wall (what
    ``run_channel`` meshes, and what a scene check tries before any run)."""
    from meshes.channel import channel_nodes, sphere_nodes
    if isinstance(pb, SphereProblem):
        h_wall = st.h_wall if st.h_wall is not None else pb.a / st.n_wall
        return sphere_nodes(pb.a, pb.b, h_wall, st.grading, st.h_max, st.n_theta), h_wall
    rw = pb.r_wall
    r_ref = float(rw(0.0)) if callable(rw) else float(rw)
    h_wall = st.h_wall if st.h_wall is not None else r_ref / st.n_wall
    h_surf = st.h_surf if st.h_surf is not None else h_wall
    return channel_nodes(rw, pb.r_out, pb.z_max, h_wall, h_surf, st.grading, st.grading_z, st.h_max, st.h_zmax), h_wall


def _build_mesh(pb, st: ChannelSettings, comm):
    from meshes.channel import meridian_mesh
    nodes, h_wall = mesh_nodes(pb, st)
    return meridian_mesh(comm, nodes), h_wall


def run_channel(problem, settings: ChannelSettings | None = None, comm=None, progress=None) -> ChannelResult:
    """Run the (r, z) model on a ``ChannelProblem`` (or the verification ``SphereProblem``); see the
    module docstring for the equations. ``progress(t, t_end, text)`` is called at every history
    sample (optional)."""
    from mpi4py import MPI
    from meshes import channel as mc
    comm = MPI.COMM_SELF if comm is None else comm
    pb = problem
    st = ChannelSettings() if settings is None else settings
    if not isinstance(st, ChannelSettings):
        raise InputError("channel settings", type(st).__name__, "ChannelSettings")
    t_wall0 = _time.perf_counter()
    mat = pb.material
    rho0, G = mat.rho0, mat.G
    c_L = math.sqrt((mat.K_S + 4.0 * G / 3.0) / rho0)
    c_S = math.sqrt(G / rho0)
    md, h_wall = _build_mesh(pb, st, comm)
    ops = MeridianOperators(md, rho0)
    X = ops.X
    n_node, n_c, n_pt = X.shape[0], ops.n_cells, ops.n_pt
    n_q = n_c * n_pt
    sphere = isinstance(pb, SphereProblem)

    # ---- boundaries
    seg, wall_nodes = _wall_segments(ops, mc.WALL_TAG, sphere)
    n_seg = len(seg)
    fix_r = np.zeros(n_node, bool)
    fix_z = np.zeros(n_node, bool)
    if sphere:
        fix_r[ops.nodes(mc.AXIS_TAG)] = True
        fix_z[ops.nodes(mc.PLANE_TAG)] = True
        beta = 4.0
    else:
        fix_z[ops.nodes(mc.BOTTOM_TAG)] = True
        if pb.surface_bc == "roller":
            fix_z[ops.nodes(mc.SURFACE_TAG)] = True
        beta = 2.0
    # a node fixed on any rank is fixed on every rank that holds it
    fix_r = ops.complete(fix_r.astype(float)) > 0
    fix_z = ops.complete(fix_z.astype(float)) > 0
    o_nodes, o_area, o_n = _outer_boundary(ops, mc.OUTER_TAG, X)
    o_rad = (np.hypot(X[o_nodes, 0], X[o_nodes, 1]) if sphere else X[o_nodes, 0])
    if pb.outer_bc == "fixed":
        fo_ = np.zeros(n_node)
        fo_[o_nodes] = 1.0
        fo_ = ops.complete(fo_) > 0
        fix_r |= fo_
        fix_z |= fo_
    dashpot = pb.outer_bc == "dashpot"

    # ---- the whole wall on every rank: each wall facet lives on one rank, each wall node is owned by
    # one; they are gathered in the order along the wall (the gas column and the history need it)
    def along(x2):
        return np.arctan2(x2[:, 0], x2[:, 1]) if sphere else x2[:, 1]

    w_own = wall_nodes[wall_nodes < ops.n_owned]
    Xw_all = np.concatenate(comm.allgather(X[w_own]))
    w_order = np.argsort(along(Xw_all), kind="stable")
    Xm = 0.5 * (X[seg[:, 0]] + X[seg[:, 1]])
    Xm_all = np.concatenate(comm.allgather(Xm))
    dz_all = np.concatenate(comm.allgather(np.abs(X[seg[:, 1], 1] - X[seg[:, 0], 1])))
    s_order = np.argsort(along(Xm_all), kind="stable")
    Xm_g, dz_g = Xm_all[s_order], dz_all[s_order]
    n_seg_g = len(Xm_g)
    counts = comm.allgather(n_seg)
    start = int(np.sum(counts[:comm.rank]))
    # position of this rank's segments in the global order
    inv = np.empty(n_seg_g, np.int64)
    inv[s_order] = np.arange(n_seg_g)
    s_l2g = inv[start:start + n_seg]

    # ---- the cavity-pressure law per wall segment (global; every rank evaluates the same law)
    if isinstance(pb.piston, PistonParams):
        if sphere:
            raise InputError("SphereProblem.piston", "PistonParams", "a prescribed pressure law (verification geometry)")
        z_seg = pb.depth0 + Xm_g[:, 1]
        xi = pb.xi(z_seg) if callable(pb.xi) else np.full(n_seg_g, float(pb.xi))
        # with the deposition profile: the slice's hot channel at each segment's depth
        seg_law = SegmentPistons(pb.piston, np.broadcast_to(xi, (n_seg_g,)), Xm_g[:, 0], z_seg, rho0,
                                 cores=pb.cores(z_seg, st.slow.core_rings))
        law = ColumnPistons(seg_law, dz_g, open_mouth=pb.surface_bc == "free") if pb.gas_column else seg_law
    else:
        seg_law = None
        law = UniformPressure(pb.piston, n_seg_g)
    p_seg_g = np.zeros(n_seg_g)
    k_seg_g = np.zeros(n_seg_g)
    p_seg = np.zeros(n_seg)
    crater = None
    if getattr(pb, "erosion", False):
        if comm.size > 1:
            raise InputError("ChannelProblem.erosion", True, "erosion on one MPI rank (the crater bookkeeping is serial)")
        # the detachment speed: the free-surface pull-back velocity of the material's spall strength,
        # 2 σ_s / (ρ0 c0) (the speed at which a spalled layer leaves the body); slower failed cells
        # are not ejecta
        v_det = 2.0 * float(getattr(mat, "spall", 0.0)) / (rho0 * float(mat.c0)) if st.ejecta_detach else 0.0
        crater = Crater(ops, rho0, st.ejecta_cone_deg, v_det)
        if crater.n_rows != n_seg_g:
            raise RuntimeError("channel erosion: the wall segments are not the mesh rows")
        w_own = crater.fn.copy()                      # the wall nodes by depth: the crater moves them outward
        Xw_all = X[w_own].copy()
        w_order = np.arange(len(w_own))

    def gather_seg(a_loc):
        return np.concatenate(comm.allgather(a_loc))[s_order]

    def gather_wall(a_loc):
        return np.concatenate(comm.allgather(a_loc))[w_order]

    def r_of_seg(xc):
        return 0.5 * (xc[seg[:, 0], 0] + xc[seg[:, 1], 0])

    def loaded(xc, t):
        """The loaded faces (node pairs), their pressures at time t of the configuration xc."""
        if crater is None:
            law.pressure(t, gather_seg(r_of_seg(xc)), p_seg_g, gather_wall(xc[w_own, 0]))
            p_seg[:] = p_seg_g[s_l2g]
            return seg, p_seg
        inner = crater.inner
        law.pressure(t, 0.5 * (xc[inner[:, 0], 0] + xc[inner[:, 1], 0]), p_seg_g, xc[crater.fn, 0])
        return crater.seg, p_seg_g[crater.pidx]

    def ext_force(t, u, v):
        """External nodal forces (follower pressure on the wall, outer dashpot + exterior stiffness)."""
        xc = X + u
        seg, p_seg = loaded(xc, t)
        f = np.zeros((n_node, 2))
        xa, xb = xc[seg[:, 0]], xc[seg[:, 1]]
        tv = xb - xa
        nL = np.stack([-tv[:, 1], tv[:, 0]], axis=1)              # inward normal × length (into the solid)
        ca = 2.0 * math.pi * (2.0 * xa[:, 0] + xb[:, 0]) / 6.0 * p_seg
        cb = 2.0 * math.pi * (xa[:, 0] + 2.0 * xb[:, 0]) / 6.0 * p_seg
        for d in (0, 1):
            f[:, d] += (np.bincount(seg[:, 0], weights=ca * nL[:, d], minlength=n_node)
                        + np.bincount(seg[:, 1], weights=cb * nL[:, d], minlength=n_node))
        f_wall = f.copy()
        if dashpot:
            vo, uo = v[o_nodes], u[o_nodes]
            vn = np.einsum("ij,ij->i", vo, o_n)
            un = np.einsum("ij,ij->i", uo, o_n)
            vt = vo - vn[:, None] * o_n
            fo = -o_area[:, None] * (rho0 * c_L * dt_scale * vn[:, None] * o_n + rho0 * c_S * dt_scale * vt
                                     + (beta * G * un / o_rad)[:, None] * o_n)
            f[o_nodes] += fo
        return f, f_wall

    # ---- state
    state = mat.init_state(n_q)
    if seg_law is not None and seg_law.hot:
        _tail_heating(mat, state, ops, X, Xm_g, seg_law.laws, n_pt)
    e_ref = np.asarray(state["e"], float).copy()          # after the tail heating: the energy balance's zero
    cell_of_q = np.repeat(np.arange(n_c), n_pt)
    u = np.zeros((n_node, 2))
    v = np.zeros((n_node, 2))
    M = ops.M.copy()                      # the dynamics' masses (erosion removes shares; ops.M stays assembled)
    dt_scale = 1.0
    damping = st.damping
    cq, cl = st.viscosity
    use_visc = bool(pb.artificial_viscosity)
    J0_old = np.ones(n_c)
    qv_c = np.zeros(n_c)
    div_v = np.zeros(n_c)

    el = Element(ops)
    alive = el.alive
    alive_b = np.ones(n_c, bool)
    live_q = np.ones(n_q, bool)

    def failed_cells():
        f = (np.asarray(state["damage"], float) >= 0.5) | np.asarray(state["melted"], bool)
        return f.reshape(n_c, n_pt).mean(axis=1) >= 0.5

    use_shear = use_visc and st.shear_viscosity == "tensor"
    use_edge = use_visc and st.shear_viscosity == "edge"
    use_hg = use_visc and st.hourglass_viscosity
    pend = np.zeros(n_q)                  # shear-viscous heat per unit mass not yet handed to the EOS (J/kg)
    s_q = np.zeros(n_q)
    pw_q = np.zeros(n_q)
    C_sh = np.zeros((n_node, 2))
    n_shear_limited = [0]                 # cell·steps where the stability limit reduced the shear viscosity
    heat_tol = 1e-9 * float(mat.c0) ** 2  # J/kg: the pending heat is handed to the EOS above this (exact booking)
    E_shear = 0.0

    def stable_factor(C_node, dt_):
        """Per cell the factor (<= 1) that keeps every one of its nodes' viscous damping rate
        C_a / M_a below 2 cfl / (1.1 dt): what the explicit step carries (the next step is at most 1.1 dt)."""
        with np.errstate(divide="ignore"):
            ratio = np.where(C_node > 0, 2.0 * st.cfl * M / (1.1 * dt_ * np.where(C_node > 0, C_node, 1.0)), np.inf)
        return np.minimum(np.min(ratio[ops.cells], axis=1), 1.0)

    def book_heat(de):
        """Add the viscous heat de (J/kg per point) to the pending heat; hand what exceeds heat_tol to
        the EOS (``_heat_points``). True when the points' state (σ among it) changed."""
        pend[:] += de
        idx = np.flatnonzero(pend > heat_tol)
        if len(idx):
            _heat_points(mat, state, idx, pend[idx])
            pend[idx] = 0.0
        return len(idx) > 0

    def shear_stress(sig_, u_new_, v_, dt_, rho_c_, h_):
        """The viscous shear stress of the fluid points added to σ_rz = σ_zr (a copy of sig_), its power
        booked as pending heat; heat above heat_tol handed to the EOS (``MaterialModel.set_energy`` on
        those points: p, T, phase follow, σ shifted by −Δp)."""
        nonlocal E_shear
        from continuum.solid import channel_kernel as ck
        fluid = ((np.asarray(state["damage"], float) >= 0.5) | np.asarray(state["melted"], bool)) & live_q
        mu = rho_c_ * cl * c_c * h_
        ck.shear_viscosity(el.n_pt, *el.P[:4], ops.W, np.ascontiguousarray(v_[:, 0]),
                           np.ascontiguousarray(v_[:, 1]), *el.Fq[:4], el.J0, mu, fluid.astype(np.uint8),
                           s_q, pw_q, C_sh)
        fcell = stable_factor(np.max(C_sh, axis=1), dt_)
        lim = fcell < 1.0
        if lim.any():
            s_q[:] *= fcell[cell_of_q]
            pw_q[:] *= fcell[cell_of_q]
            n_shear_limited[0] += int(lim.sum())
        de = pw_q * dt_ / rho0
        E_shear += float(np.dot(ops.W * rho0, de))
        if book_heat(de):
            sig_ = np.asarray(state["sigma"], float)
        out = np.array(sig_, float, copy=True)
        out[:, 0, 1] += s_q
        out[:, 1, 0] += s_q
        return out

    f_edge = np.zeros((n_node, 2))
    P_edge = np.zeros(n_c)
    C_edge = np.zeros(n_node)
    cells_i64 = np.ascontiguousarray(ops.cells, dtype=np.int64)
    V_c = ops.W.reshape(n_c, n_pt).sum(axis=1)

    def cell_visc_force(kind, u_new_, v_, dt_, rho_c_):
        """The nodal forces of a cell-wise viscosity of the failed live cells (``channel_kernel.edge_shear``
        or ``hourglass_viscosity``), limited per cell to what the explicit step carries (every node's
        damping rate C/M below 2 cfl / (1.1 dt)); its power booked as pending heat (uniform per unit
        mass over the cell's points), heat above heat_tol handed to the EOS. Returns a copy."""
        nonlocal E_shear
        from continuum.solid import channel_kernel as ck
        fl = (failed_cells() & alive_b).astype(np.uint8)
        k = rho_c_ * cl * c_c
        uu, vv = np.ascontiguousarray(u_new_), np.ascontiguousarray(v_)
        if kind == "edge":
            run = lambda kk: ck.edge_shear(ops.X, uu, vv, cells_i64, fl, kk, f_edge, P_edge, C_edge)  # noqa: E731
        else:
            hh = np.ascontiguousarray(el.size(u_new_))
            run = lambda kk: ck.hourglass_viscosity(ops.X, uu, vv, cells_i64, fl, kk, hh, f_edge, P_edge,  # noqa: E731
                                                    C_edge)
        run(k)
        fcell = stable_factor(C_edge, dt_)
        lim = fcell < 1.0
        if lim.any():
            n_shear_limited[0] += int(lim.sum())
            run(k * fcell)
        E_shear += float(P_edge.sum() * dt_)
        book_heat(np.repeat(P_edge * dt_ / (rho0 * V_c), n_pt))
        return f_edge.copy()

    def erode_inverted(u_new, v_, t_):
        """Kinematics of u_new; inverted cells that are crater ejecta (``Crater``) are eroded and the
        kinematics redone; returns the live minimum (<= 0: an inverted cell that is not ejecta)."""
        m = el.kinematics(u_new)
        while crater is not None and not m > 0.0:
            bad = np.flatnonzero(((el.J <= 0) | (el.Ftt <= 0)).reshape(n_c, n_pt).any(axis=1) & alive_b)
            fc = failed_cells()
            if len(bad) == 0:
                return m
            ie = (ops.W * rho0 * (np.asarray(state["e"]) - e_ref + pend)).reshape(n_c, n_pt).sum(axis=1)
            for cb in bad[np.lexsort((crater.col[bad], crater.row[bad]))]:
                chain = crater.ejecta(cb, v_, fc)
                if chain is None:
                    vm = np.mean(v_[crater.cellnodes[cb]], axis=0)
                    crater.refusal = (f"; not crater ejecta (failed {bool(fc[cb])}, velocity ({vm[0]:.4g}, {vm[1]:.4g}) "
                                      f"m/s, held by {crater.attached(cb)} faces, connected to the vacuum through "
                                      f"leaving failed cells {crater.path(cb, fc, v_) is not None})")
                    return m
                for c in chain[::-1]:                     # from the crater inward
                    crater.erode(c, v_, ie[c], t_, M, fix_r, fix_z, alive)
                    alive_b[c] = False
                    live_q[c * n_pt:(c + 1) * n_pt] = False
            m = el.kinematics(u_new)
        if crater is not None and m > 0.0 and st.erosion_thinning > 0:
            h_ = el.size(u_new)
            thin = np.flatnonzero(alive_b & (h_ < st.erosion_thinning * h_ref))
            if len(thin):
                fc = failed_cells()
                ie = (ops.W * rho0 * (np.asarray(state["e"]) - e_ref + pend)).reshape(n_c, n_pt).sum(axis=1)
                for c in thin:
                    k_, j_ = int(crater.row[c]), int(crater.col[c])
                    if fc[c] and crater.open_to_crater(k_, j_) and crater.leaving(c, v_):
                        crater.erode(c, v_, ie[c], t_, M, fix_r, fix_z, alive)
                        crater.thinned += 1
                        alive_b[c] = False
                        live_q[c * n_pt:(c + 1) * n_pt] = False
                if not alive_b.all():
                    m = el.kinematics(u_new)
        return m

    def check(m, t):
        ok = m > 0.0 and math.isfinite(m)
        if comm.allreduce(0 if ok else 1, op=MPI.SUM) == 0:      # collective: every rank stops together
            return
        msg = ""
        if not ok:
            bad = (~(el.J > 0) | ~(el.Ftt > 0)) & live_q
            badc = ~(el.J0 > 0) & alive_b
            c = int(np.argmax(badc)) if badc.any() else int(np.argmax(bad)) // n_pt
            msg = (f"channel: inverted element at R={ops.cell_R[c]*1e6:.4g} um, "
                   f"Z={ops.cell_Z[c]*1e6:.4g} um, t={t*1e9:.4g} ns (det F <= 0: the mesh "
                   f"cannot follow this deformation)" + (crater.refusal if crater is not None else ""))
        import os
        if os.environ.get("XCAV_CHANNEL_DUMP"):         # diagnostics: the state at the failure
            np.savez(os.environ["XCAV_CHANNEL_DUMP"], X=X, u=u, u_new=u_new_dbg[0], v=v, cells=ops.cells,
                     alive=alive_b, rz_log=np.array([r[:5] for r in rz_log], float).reshape(-1, 5),
                     damage=np.asarray(state["damage"]), melted=np.asarray(state["melted"]),
                     node=(rz.node if rz is not None else np.zeros((0, 0), int)),
                     t_hist=np.asarray(hist["t"]), x_hist=np.asarray(hist["x"]), X_wall=Xw_all[w_order],
                     r_max=(r_max[w_order] if comm.size == 1 else r_max))
        raise SolverError(next(x for x in comm.allgather(msg) if x))

    def apply_fixed(a_):
        a_[fix_r, 0] = 0.0
        a_[fix_z, 1] = 0.0
        return a_

    # ---- initial state and step
    t = 0.0
    sig = np.asarray(state["sigma"], float)
    el.kinematics(u)
    f_int = el.force(sig, qv_c).copy()
    f_ext, f_wall = ext_force(0.0, u, v)
    a = apply_fixed(ops.complete(f_ext - f_int) / M[:, None])
    c_q = np.asarray(mat.sound_speed(state), float)
    h_c = el.size(u)
    h_ref = h_c.copy()
    c_c = np.max(c_q.reshape(n_c, n_pt), axis=1)
    dt = comm.allreduce(0.05 * st.cfl * float(np.min(h_c / c_c)), op=MPI.MIN)
    t_end = pb.t_end
    if t_end is None:
        t_un = law.t_unloaded
        t_end = (t_un + pb.t_relax) if t_un is not None and math.isfinite(t_un) else 40e-9
    dt_hist = t_end / st.n_history
    next_hist = dt_hist
    out_times = sorted(float(x) for x in pb.output_times)
    fields = []

    def snapshot(t_, u_, v_):
        """Fields at t_ on this rank's cells: nodal u, v; per cell the means over its points of the
        pressure −tr σ/3, the von Mises stress √(3/2 dev σ : dev σ), damage and the molten fraction."""
        sg = np.asarray(state["sigma"], float).reshape(n_c, n_pt, 3, 3)
        pr = -np.trace(sg, axis1=2, axis2=3) / 3.0
        dev = sg + pr[..., None, None] * np.eye(3)
        vm = np.sqrt(1.5 * np.sum(dev * dev, axis=(2, 3)))
        fields.append({"t": float(t_), "X": X.copy(), "u": u_.copy(), "v": v_.copy(), "pressure": pr.mean(axis=1),
                       "von_mises": vm.mean(axis=1),
                       "damage": np.asarray(state["damage"], float).reshape(n_c, n_pt).mean(axis=1),
                       "melt": np.asarray(state["melted"], float).reshape(n_c, n_pt).mean(axis=1),
                       "eroded": 1.0 - alive.astype(float)})

    if out_times and out_times[0] <= 0.0:
        snapshot(0.0, u, v)
        while out_times and out_times[0] <= 0.0:
            out_times.pop(0)
    hist = {"t": [0.0], "x": [Xw_all[w_order].copy()], "p": [p_seg_g.copy()], "KE": [0.0], "IE": [0.0], "Wp": [0.0],
            "Wout": [0.0], "Wdamp": [0.0], "Wint": [0.0], "EjK": [0.0], "EjI": [0.0], "remap": [0.0]}
    W_p = W_out = W_damp = W_int = 0.0
    r_max = X[w_own, 0].copy()
    n_steps = 0
    timers = {"kinematics": 0.0, "constitutive": 0.0, "forces": 0.0, "other": 0.0}
    tp = _time.perf_counter
    setup = tp() - t_wall0
    v = v + 0.5 * dt * a                                              # v^{1/2}

    # ---- the ALE rezone of the wall layer (continuum.solid.channel_rezone)
    rz = None
    E_remap = 0.0
    rz_log = []
    if st.rezone_wall and not sphere:
        from continuum.solid import channel_rezone as crz
        if comm.size > 1:
            raise InputError("ChannelSettings.rezone_wall", True, "the wall-layer rezone on one MPI rank")
        rw0 = float(pb.r_wall(0.0)) if callable(pb.r_wall) else float(pb.r_wall)
        rz = crz.WallRezone(X, ops.cells, st.rezone_layer * rw0, fix_r, fix_z, slide_wall=st.rezone_slide_wall,
                             slide_crater=st.rezone_slide_crater)
        rz.consistent = bool(st.rezone_consistent)
        # not before the first wave has crossed the layer (its distortion is the shock's compression,
        # which a rezone would only smear: measured, a rezone at 0.01 ns turned 13 % of KE into heat)
        rz_start = rz.D / c_L
        timers["rezone"] = 0.0

    def rezone_measure():
        """Per grid cell: the corner sine and the size / initial size of the live layer cells with a
        movable node (others: 1)."""
        A = alive_b[rz.cell]
        interior, slide, _, _ = rz.movable(A, X)
        mv = interior | slide
        has = (mv[:-1, :-1] | mv[:-1, 1:] | mv[1:, :-1] | mv[1:, 1:]) & A
        q = np.empty(A.shape)
        crz.quad_quality(X + u, rz.node, A.astype(np.uint8), q)
        thin = (el.size(u) / h_ref)[rz.cell]
        return np.where(has, q, 1.0), np.where(has, thin, 1.0)

    def rezone_due():
        """A layer cell has sheared below rezone_quality (and by 0.1 in corner sine since the last
        rezone), or thinned below rezone_ratio of its size after the last rezone (per cell: a cell the
        rezone cannot mend does not ask again until it got worse)."""
        qc, thc = rezone_measure()
        if rz.q_last_c is None:
            rz.q_last_c, rz.thin_last_c = np.ones_like(qc), np.ones_like(thc)
        return bool(np.any((qc < st.rezone_quality) & (qc < rz.q_last_c - 0.1))
                    or np.any(thc < st.rezone_ratio * rz.thin_last_c))

    def rezone_now():
        """Rezone and remap (``WallRezone.apply``), then rebuild what depends on the reference mesh."""
        nonlocal el, u, v, M, f_int, f_ext, f_wall, J0_old, qv_c, c_q, c_c, h_c, dt, e_ref, E_remap, sig, pend
        q0c, th0c = rezone_measure()
        q0 = float(q0c.min())
        res = rz.apply(ops, u, v, M, state, mat, alive_b, point_fields={"e_ref": e_ref, "pend": pend},
                       cell_fields={"qv": qv_c}, fix_z=fix_z)
        if res is None:
            rz.q_last_c, rz.thin_last_c = q0c, th0c       # wait for the mesh to get worse
            rz_log.append((float(t), 0, q0, q0, 0.0, "; ".join(getattr(rz, "why", []))))
            return
        el_new = Element(ops)
        el_new.alive = alive
        el = el_new
        u, v, M = res["u"], res["v"], res["M"]
        if crater is not None:
            crater.mass_shares(ops, rho0)
        m_ = el.kinematics(u)
        if not m_ > 0.0:
            raise SolverError(f"channel: the wall-layer rezone left an inverted cell at t={t*1e9:.4g} ns")
        crz.material_consistency(state, mat, el.F, res["points"])
        e_ref = np.ascontiguousarray(res["point_fields"]["e_ref"])
        pend = np.ascontiguousarray(res["point_fields"]["pend"])
        qv_c = res["cell_fields"]["qv"]
        J0_old = np.where(alive_b, el.J0, 1.0)
        sig = np.asarray(state["sigma"], float)
        f_int = el.force(sig, qv_c).copy()
        f_ext, f_wall = ext_force(t, u, v)
        E_remap += res["dKE"]
        c_q = np.asarray(mat.sound_speed(state), float)
        c_c = np.max(c_q.reshape(n_c, n_pt), axis=1)
        h_c = el.size(u)
        q1c, th1c = rezone_measure()
        rz.q_last_c, rz.thin_last_c = q1c, th1c
        cons = rz.consistency or {}
        rz_log.append((float(t), len(res["moved"]), q0, float(q1c.min()), float(res["dKE"]), res["KE0"],
                       float(cons.get("before", 0.0)), float(cons.get("after", 0.0))))

    u_new_dbg = [u]
    edge_on = False
    while t < t_end - 1e-30:
        t0 = tp()
        n_steps += 1
        if n_steps > st.max_steps:
            raise SolverError(f"channel: more than {st.max_steps} steps (t={t*1e9:.3g} ns)")
        if rz is not None and n_steps % st.rezone_every == 0 and rz_start <= t < st.rezone_until:
            if rezone_due():
                rezone_now()
            timers["rezone"] += tp() - t0
            t0 = tp()
        du = dt * v
        u_new = u + du
        t_new = t + dt
        u_new_dbg[0] = u_new
        check(erode_inverted(u_new, v, t_new), t_new)
        Fbar, J0 = el.F, el.J0
        if crater is not None and crater.n_eroded:
            dq = ~live_q
            Fbar[dq] = np.asarray(state["F"], float)[dq]      # eroded cells: material frozen
            J0 = np.where(alive_b, J0, 1.0)
        h_c = el.size(u_new)           # current cell sizes (the next step)
        t1 = tp()
        timers["kinematics"] += t1 - t0
        if use_visc:
            div_v = np.log(J0 / J0_old) / dt
            rho_c = rho0 / J0
            h_v = el.visc_length(u_new, v)   # the cell's length along its compression
            qv_c = bulk_viscosity(rho_c, c_c, h_v, div_v, cq, cl)
            if crater is not None and crater.n_eroded:
                qv_c[~alive_b] = 0.0
            sig = mat.update(state, Fbar, dt, q=qv_c[cell_of_q])
            if use_shear and rz is not None and t >= rz_start:
                sig = shear_stress(sig, u_new, v, dt, rho_c, h_c)
            edge_on = (use_edge or use_hg) and rz is not None and t >= rz_start
            if edge_on:
                fe = cell_visc_force("edge", u_new, v, dt, rho_c) if use_edge else 0.0
                if use_hg:
                    fe = fe + cell_visc_force("hourglass", u_new, v, dt, rho_c)
                sig = np.asarray(state["sigma"], float)
                if use_shear:                     # the tensor form's stress on top of the heated σ
                    sig = sig.copy()
                    sig[:, 0, 1] += s_q
                    sig[:, 1, 0] += s_q
        else:
            sig = mat.update(state, Fbar, dt)
        J0_old = J0.copy()
        t2 = tp()
        timers["constitutive"] += t2 - t1
        f_int_new = el.force(sig, qv_c).copy()
        if use_visc and edge_on:
            f_int_new -= fe                # the edge viscosity's force on the nodes (its work is in W_int)
        f_ext_new, f_wall_new = ext_force(t_new, u_new, v)
        t3 = tp()
        timers["forces"] += t3 - t2
        a_new = ops.complete(f_ext_new - f_int_new) / M[:, None]
        if damping:
            a_new -= damping * v
        apply_fixed(a_new)
        W_p += 0.5 * float(np.sum((f_wall + f_wall_new) * du))
        W_int += 0.5 * float(np.sum((f_int + f_int_new) * du))
        W_out -= 0.5 * float(np.sum(((f_ext - f_wall) + (f_ext_new - f_wall_new)) * du))
        if damping:
            W_damp += damping * float(np.sum(M[:ops.n_owned, None] * v[:ops.n_owned] * du[:ops.n_owned]))
        u, f_int, f_ext, f_wall, a, t = u_new, f_int_new, f_ext_new, f_wall_new, a_new, t_new
        # next step (wave speed every step in the shock stage, then every sound_every steps + 5 %)
        if t < st.t_shock or n_steps % st.sound_every == 0:
            c_q = np.asarray(mat.sound_speed(state), float)
            c_c = np.max(c_q.reshape(n_c, n_pt), axis=1)
            if t >= st.t_shock:
                c_c = c_c * 1.05
        sp = signal_speed(c_c, h_v, div_v, cq, cl) if use_visc else c_c
        if crater is not None and crater.n_eroded:
            dt_new = st.cfl * float(np.min((h_c / sp)[alive_b]))
        else:
            dt_new = st.cfl * float(np.min(h_c / sp)) if n_c else math.inf
        xs = X + u
        if crater is None:
            law.stiffness(gather_seg(r_of_seg(xs)), k_seg_g)
            sg_ = seg
        else:
            inner = crater.inner
            law.stiffness(0.5 * (xs[inner[:, 0], 0] + xs[inner[:, 1], 0]), k_seg_g)
            sg_ = crater.seg
        if np.any(k_seg_g > 0):
            # the piston's stiffness on a wall node: k 2πr × (its wall length), against its mass
            L = np.linalg.norm(xs[sg_[:, 1]] - xs[sg_[:, 0]], axis=1)
            rr_ = 0.5 * (xs[sg_[:, 0], 0] + xs[sg_[:, 1], 0])
            kk = (k_seg_g[s_l2g] if crater is None else k_seg_g[crater.pidx]) * 2.0 * math.pi * rr_ * 0.5 * L
            kp = ops.complete(np.bincount(sg_[:, 0], weights=kk, minlength=n_node)
                              + np.bincount(sg_[:, 1], weights=kk, minlength=n_node))
            m_ = kp > 0
            if m_.any():
                dt_new = min(dt_new, st.cfl * 2.0 / math.sqrt(float(np.max(kp[m_] / M[m_]))))
        dt_new = comm.allreduce(dt_new, op=MPI.MIN)
        dt_new = min(dt_new, 1.1 * dt, t_end - t if t_end - t > 1e-18 else dt)
        v_int = v + 0.5 * dt * a
        v = v + 0.5 * (dt + dt_new) * a
        dt = dt_new
        if crater is not None:
            w_own = crater.fn
        xw = X[w_own] + u[w_own]
        np.maximum(r_max, xw[:, 0], out=r_max)
        if out_times and t >= out_times[0] - 1e-30:
            snapshot(t, u, v_int)
            while out_times and out_times[0] <= t + 1e-30:
                out_times.pop(0)
        if t >= next_hist or t >= t_end - 1e-30:
            next_hist += dt_hist
            own = slice(0, ops.n_owned)
            KE_l = 0.5 * float(np.sum(M[own, None] * v_int[own] ** 2))
            IE_l = float(np.dot(ops.W * rho0 * live_q, np.asarray(state["e"]) - e_ref + pend))
            # the works are sums of this rank's partial forces over its local dofs
            sums = comm.allreduce(np.array([KE_l, IE_l, W_p, W_out, W_damp, W_int]), op=MPI.SUM)
            KE, IE = float(sums[0]), float(sums[1])
            x_all = np.concatenate(comm.allgather(xw))[w_order]
            if not math.isfinite(KE + IE + float(x_all.sum())):
                raise SolverError(f"channel: non-finite state at t={t*1e9:.4g} ns")
            hist["t"].append(t); hist["x"].append(x_all); hist["p"].append(p_seg_g.copy())
            hist["KE"].append(KE); hist["IE"].append(IE); hist["Wp"].append(float(sums[2]))
            hist["Wout"].append(float(sums[3])); hist["Wdamp"].append(float(sums[4])); hist["Wint"].append(float(sums[5]))
            hist["EjK"].append(crater.kinetic if crater else 0.0); hist["EjI"].append(crater.internal if crater else 0.0)
            hist["remap"].append(E_remap)
            if progress is not None:
                lim = np.where(alive_b, h_c / sp, np.inf)
                cl_ = int(np.argmin(lim))
                progress(t, t_end, f"step {n_steps}, dt {dt*1e15:.3g} fs (cell R={ops.cell_R[cl_]*1e6:.3g} "
                         f"Z={ops.cell_Z[cl_]*1e6:.3g} um, h={h_c[cl_]*1e9:.3g} nm)" +
                         (f", {crater.n_eroded} cells eroded" if crater is not None else ""))
        timers["other"] += tp() - t3
    h = {k: np.asarray(val) for k, val in hist.items()}
    energy = energy_balance(piston_work=h["Wp"], kinetic=h["KE"], internal=h["IE"], boundary_outflow=h["Wout"],
                            damping=h["Wdamp"], stress_work=h["Wint"], remap=h["remap"])
    if crater is not None:
        # the ejecta's kinetic and internal energy leave the solid: piston work = KE + IE + outflow +
        # damping + ejecta; mechanically the ejecta's IE is already in the stress work
        ej = h["EjK"] + h["EjI"]
        scale = max(float(np.max(np.abs(h["Wp"]))), 1e-300)
        energy["ejecta"] = ej
        energy["ejecta_kinetic"], energy["ejecta_internal"] = h["EjK"], h["EjI"]
        energy["balance_error"] = float(np.max(np.abs(h["Wp"] - (h["KE"] + h["IE"] + h["Wout"] + h["Wdamp"] + ej)))
                                        / scale)
        energy["mechanical_error"] = float(np.max(np.abs(h["Wp"] - (h["KE"] + h["Wint"] + h["Wout"] + h["Wdamp"]
                                                                     + h["EjK"] + h["remap"]))) / scale)
    timers["setup"] = setup
    crater_end = (crater.end_state(X + u, v_int if n_steps else v, failed_cells()) if crater is not None else None)
    info = {"n_steps": n_steps, "n_cells": comm.allreduce(n_c, op=MPI.SUM),
            "n_nodes": comm.allreduce(ops.n_owned, op=MPI.SUM), "n_points": comm.allreduce(n_q, op=MPI.SUM),
            "n_wall_segments": n_seg_g,
            "ranks": comm.size, "wall_time_s": _time.perf_counter() - t_wall0, "timers_s": timers,
            "t_end": t_end, "h_wall": h_wall, "piston": law.describe(),
            "erosion": crater.describe() if crater is not None else None,
            "crater_end": ({k: crater_end[k] for k in ("in_flight_cells", "in_flight_mass_kg")}
                           if crater_end is not None else None),
            "geometry": "sphere" if sphere else "channel",
            "shear_viscosity_J": E_shear, "shear_viscosity_limited": n_shear_limited[0],
            "rezone": ({"n_rezone": sum(1 for r in rz_log if r[1] > 0), "layer_m": rz.D,
                        "events": rz_log[-200:], "remap_J": E_remap,
                        # the remap's density inconsistency max |ρ_n/ρ_exp − 1| (before, after the correction)
                        "density_inconsistency_max": [max((r[6] for r in rz_log if r[1] > 0), default=0.0),
                                                      max((r[7] for r in rz_log if r[1] > 0), default=0.0)]}
                       if rz is not None else None),
            "validity": [("the wall layer is rezoned (ALE, first-order conservative remap of the cell fields: "
                          "continuum.solid.channel_rezone); the wall nodes below the crater slide along the wall"
                          + ("" if st.rezone_slide_wall else " (off: they stay Lagrangian)")
                          + ", the crater's boundary nodes stay Lagrangian") if rz is not None else
                         "no rezoning: the step shrinks with the wall cells' hoop stretch",
                         *(["the crater's ejecta leave as eroded cells (Crater); the gas column loads the faces "
                            "they expose"] if crater is not None else []),
                         ("the cavity pressure is the quasi-1D gas column's (first-order Godunov), "
                          "the gas grid does not follow the wall's axial displacement")
                         if isinstance(law, ColumnPistons) else
                         ("the cavity pressure of each wall segment is the slice's piston law at its depth "
                          "(calibrated unloading delay; no gas column, no vented mass)"),
                         ]}
    return ChannelResult(t=h["t"], X_wall=Xw_all[w_order].copy(), x_wall=h["x"], p_wall=h["p"], energy=energy,
                         r_max=np.concatenate(comm.allgather(r_max))[w_order], info=info, X_nodes=X.copy(),
                         u_end=u.copy(), cells=ops.cells.copy(), fields=fields,
                         boundary_end=crater_end["boundary"] if crater_end is not None else None)
