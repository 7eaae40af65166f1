"""Finite-volume solver of the 7-equation Baer–Nunziato model in (r, z) or planar (x, y).

Equations (phase k = s: LiF, g: gas; α_s + α_g = 1; u_I = u_s, p_I = p_g, Baer & Nunziato
1986, Int. J. Multiphase Flow 12, 861)::

    ∂α_s/∂t + u_I·∇α_s = relaxation
    ∂(α_k ρ_k)/∂t     + ∇·(α_k ρ_k u_k)                 = 0
    ∂(α_k ρ_k u_k)/∂t + ∇·(α_k ρ_k u_k⊗u_k + α_k p_k I) = p_I ∇α_k        (+ relaxation)
    ∂(α_k E_k)/∂t     + ∇·(α_k (E_k + p_k) u_k)          = p_I u_I·∇α_k    (+ relaxation)

with E_k = ρ_k e_k + ½ ρ_k |u_k|², stiffened-gas EOS per phase (:mod:`continuum.bn.eos`).
In axisymmetric (r, z) form ∇·F = (1/r) ∂(r F_r)/∂r + ∂F_z/∂z and the r-momentum of each
phase gets the hoop source + α_k p_k / r.

Discretization (one set of choices, used by both kernels):

* cell averages, MUSCL reconstruction of the primitive variables (α_s, ρ_k, u_k, p_k) with
  the minmod limiter; a face whose reconstructed state leaves the admissible set
  (α ∉ (0,1), ρ ≤ 0, p ≤ −π) falls back to first order;
* per-phase HLLC flux (Toro, Spruce & Speares 1994) F_k^HLLC(W_kL, W_kR); the phase flux is
  α_k* F_k^HLLC, with the interface volume fraction α* = α_L if the contact speed S* ≥ 0
  else α_R — the volume fraction is upwinded at the contact, where the BN nozzling terms
  live (Schwendeman, Wahle & Kapila 2006; Tokareva & Toro 2010; Lochon et al. 2016);
* with relaxation on (the default; every stage ends in instantaneous velocity and pressure
  relaxation, so the phases share one velocity and one pressure): *one contact per face*.
  S* and the interface pressure p_I = p* are those of the HLLC problem of the mixture
  (ρ = Σα_kρ_k, u = Σα_kρ_k u_k/ρ, p = Σα_k p_k, frozen sound speed c_f² = Σα_kρ_k c_k²/ρ;
  :func:`continuum.bn.reference.mixture_contact`), and every phase's HLLC takes that S*
  (its star states from Rankine–Hugoniot across its own outer waves). Volume, mass,
  momentum and energy of each phase so cross a face at the same speed, and a trace phase
  at an interface is pushed by the contact pressure of the mixture. (The earlier choice —
  the solid's contact from the BN jump condition, the gas's own contact away from α jumps,
  p_I the gas-phase acoustic pressure — let a trace solid in gas move α at a speed the gas
  did not share, which grew a uniform-p, u LiF slab in air exponentially, and pushed a
  condensed phase with the pressure of the trace gas it contains: gas-driven tubes blew up
  in one step; issue #21.) Without relaxation the frozen 7-equation fluxes are kept: the
  solid contact from the BN jump condition, p_I the gas acoustic pressure
  (:func:`continuum.bn.reference.interface_pressure`);
* the non-conservative products use the *same* interface α*: p_I ∇α ≈ p_I,i Dα with
  Dα = (r⁺α*⁺ − r⁻α*⁻)/(r_i Δr) − α_i/r_i (axisymmetric) or (α*⁺ − α*⁻)/Δx (planar), and
  u_I·∇α_s ≈ [u*⁺(α*⁺ − α_i) + u*⁻(α_i − α*⁻)]/Δx with u* = S*. With these choices a
  uniform p, u is preserved exactly across any α (and ρ) jump, and Σ_k of the nozzling terms
  is identically zero, so total mass, momentum and energy are conserved to round-off;
* SSP-RK2 (Heun) or SSP-RK3 (Shu & Osher 1988) in time, CFL on max(|u|+c) of the phases
  with α_k > ATRACE (a trace phase's fluxes are α-weighted and negligible);
* after every stage: α_s ∈ [ε, 1−ε] and ρ_k ≥ floor, instantaneous velocity relaxation,
  then p_k above −π_k (on the velocity-relaxed internal energy; every floor counted in
  ``n_fixes``), then pressure relaxation (:func:`continuum.bn.reference.relax_pressure`,
  in increments, exact for p_s = p_g) with the spall / cavitation criterion: an intact
  solid cell (α_g < ``alpha_void``) carries tension (p_s < 0) down to −σ; below −σ it
  fails and the void opens by pressure relaxation. With ``gas_e_max`` < inf the gas is a void filler whose
  excess heat is removed in LiF-bearing cells (see :func:`continuum.bn.reference.relax`); the
  net energy taken out by floors and filler thermostat is accumulated in ``e_filler_removed``.

Boundaries per side: ``axis`` / ``wall`` (mirror, normal velocity flipped), ``outflow``
(zero-gradient extrapolation: the usual first-order non-reflecting condition), ``periodic``.

Start-up: :func:`resolved_start` computes the first crossings of the fastest wave on a finer grid and
restricts conservatively (a release fan started from a discontinuity is otherwise not resolved in its
first steps and emits a pulse of area ∝ Δx; issue #21 (B)); the default start is the cell state as given.

Kernels: ``kernel="reference"`` (numpy, :mod:`continuum.bn.reference`) or ``"numba"``
(:mod:`continuum.bn.fast`, single-threaded) — same interface, same arithmetic. With
``"numba"`` a step runs one fused compiled pass per RK stage (:func:`continuum.bn.fast._stage`:
fluxes, update, positivity, relaxation, the new primitives and the CFL rate) on buffers
allocated once; the primitives of ``U`` are cached between steps (``prim()`` returns a copy,
``prim_view()`` a read-only view valid until the next step). Code that changes ``U`` in place
must call ``invalidate()``; assigning ``sol.U = ...`` does it. The state array is one of three
rotating buffers: copy ``U`` to keep it across steps.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from continuum.bn import reference as ref
from continuum.bn.eos import StiffenedGas

NG = ref.NG
SIDES = ("r_lo", "r_hi", "z_lo", "z_hi")
BC_KINDS = ("axis", "wall", "outflow", "periodic")
NEQ = 9


@dataclass
class BNConfig:
    nr: int
    nz: int
    r_lo: float
    r_hi: float
    z_lo: float
    z_hi: float
    eos_s: StiffenedGas
    eos_g: StiffenedGas
    axisym: bool = True
    bc: dict = field(default_factory=lambda: {"r_lo": "axis", "r_hi": "outflow",
                                               "z_lo": "outflow", "z_hi": "outflow"})
    cfl: float = 0.4
    rk: int = 2
    order: int = 2
    relax_velocity: bool = True
    relax_pressure: bool = True
    spall_strength: float = np.inf   # Pa; inf: the intact solid never fails
    alpha_void: float = 1e-3         # void fraction below which a solid cell counts as intact
    alpha_min: float = 1e-9          # ε of the positivity clip
    rho_floor: float = 1e-6          # kg/m3 (a phase density never drops below this)
    gas_e_max: float = np.inf        # J/kg, cap of the gas specific internal energy (void filler; see relax)
    kernel: str = "numba"
    z_block_tol: float | None = 1e-9   # fused kernel: rows that stay within this relative distance of
                                       # the lowest row above a zero-gradient z_lo are one z-invariant
                                       # block, updated once (None: every row computed; see fast._stage).
                                       # 1e-9: above the round-off noise between rows that are z-invariant
                                       # by symmetry, measured 1e-11 - 1e-10 on the Fig. 6 column

    def __post_init__(self):
        for s in SIDES:
            if self.bc.get(s) not in BC_KINDS:
                raise ValueError(f"bc[{s}] = {self.bc.get(s)!r}; allowed {BC_KINDS}")
        if self.kernel not in ("numba", "reference"):
            raise ValueError(f"kernel = {self.kernel!r}; allowed 'numba', 'reference'")
        if self.axisym and self.r_lo < 0:
            raise ValueError("axisymmetric grids need r_lo >= 0")


def pad(W, bc):
    """Copy W (9, nz, nr) into a padded array with ghost cells filled per boundary kind."""
    nq, nz, nr = W.shape
    P = np.empty((nq, nz + 2 * NG, nr + 2 * NG))
    P[:, NG:-NG, NG:-NG] = W
    # r sides
    for side, sl_g, sl_src in (("r_lo", [1, 0], [NG, NG + 1]), ("r_hi", [nr + NG, nr + NG + 1], [nr + NG - 1, nr + NG - 2])):
        kind = bc[side]
        for gi, si in zip(sl_g, sl_src):
            if kind in ("axis", "wall"):
                P[:, NG:-NG, gi] = P[:, NG:-NG, si]
                P[2, NG:-NG, gi] *= -1.0
                P[6, NG:-NG, gi] *= -1.0
            elif kind == "outflow":
                P[:, NG:-NG, gi] = P[:, NG:-NG, NG if side == "r_lo" else nr + NG - 1]
            else:
                src = gi + nr if side == "r_lo" else gi - nr
                P[:, NG:-NG, gi] = P[:, NG:-NG, src]
    for side, sl_g, sl_src in (("z_lo", [1, 0], [NG, NG + 1]), ("z_hi", [nz + NG, nz + NG + 1], [nz + NG - 1, nz + NG - 2])):
        kind = bc[side]
        for gi, si in zip(sl_g, sl_src):
            if kind in ("axis", "wall"):
                P[:, gi, :] = P[:, si, :]
                P[3, gi, :] *= -1.0
                P[7, gi, :] *= -1.0
            elif kind == "outflow":
                P[:, gi, :] = P[:, NG if side == "z_lo" else nz + NG - 1, :]
            else:
                src = gi + nz if side == "z_lo" else gi - nz
                P[:, gi, :] = P[:, src, :]
    return P


def prim_to_cons(W, eos_s, eos_g):
    U = np.empty_like(W)
    a = W[0]
    U[0] = a
    for b, al, e in ((1, a, eos_s), (5, 1.0 - a, eos_g)):
        rho, ur, uz, p = W[b], W[b + 1], W[b + 2], W[b + 3]
        U[b] = al * rho
        U[b + 1] = al * rho * ur
        U[b + 2] = al * rho * uz
        U[b + 3] = al * (e.rho_e(p) + 0.5 * rho * (ur * ur + uz * uz))
    return U


def mixture(W):
    """Mixture density, pressure, velocity from primitives (for output)."""
    a = W[0]
    rho = a * W[1] + (1 - a) * W[5]
    p = a * W[4] + (1 - a) * W[8]
    ur = (a * W[1] * W[2] + (1 - a) * W[5] * W[6]) / rho
    uz = (a * W[1] * W[3] + (1 - a) * W[5] * W[7]) / rho
    return rho, p, ur, uz


class BNSolver:
    """State + time stepping. ``U`` (9, nz, nr) conservative cell averages; ``t`` time."""

    def __init__(self, cfg: BNConfig, W0):
        self.cfg = cfg
        self.dr = (cfg.r_hi - cfg.r_lo) / cfg.nr
        self.dz = (cfg.z_hi - cfg.z_lo) / cfg.nz
        self.rf = cfg.r_lo + self.dr * np.arange(cfg.nr + 1)
        self.rc = 0.5 * (self.rf[1:] + self.rf[:-1])
        self.zc = cfg.z_lo + self.dz * (np.arange(cfg.nz) + 0.5)
        W0 = np.asarray(W0, dtype=float)
        if W0.shape != (NEQ, cfg.nz, cfg.nr):
            raise ValueError(f"W0 shape {W0.shape} != {(NEQ, cfg.nz, cfg.nr)}")
        self._U = prim_to_cons(W0, cfg.eos_s, cfg.eos_g)
        self.t = 0.0
        self.nsteps = 0
        self.n_rhs = 0
        self.n_fixes = 0
        self.n_fail = 0
        self.tfail = np.full((cfg.nz, cfg.nr), np.inf)
        self.p_min_solid = np.inf
        self.e_filler_removed = 0.0
        self._vol = (self.rc if cfg.axisym else np.ones_like(self.rc))[None, :] * self.dr * self.dz
        g = (cfg.eos_s.gamma, cfg.eos_s.pinf, cfg.eos_g.gamma, cfg.eos_g.pinf)
        self._g = g
        if cfg.kernel == "numba":
            from continuum.bn import fast
            self._k = fast
        else:
            self._k = ref
        # fused numba path: work buffers allocated once (see _step_fused); _wcur is the index
        # of the padded primitive buffer that holds prim(U), None when it must be rebuilt
        self._fused = cfg.kernel == "numba"
        self._wcur = None
        self._Wbuf = None
        self._Ubuf = None
        self._rate = 0.0
        self._pend_fix = 0
        self._pend_pmin = np.inf
        self._finite = True
        self._nb = 0          # rows of the z-invariant block (fused path), set by _refresh
        self._Wc = None       # composed path: (U, its primitives) at the end of a step

    @property
    def U(self):
        return self._U

    @U.setter
    def U(self, value):
        self._U = value
        self._wcur = None     # the cached primitives no longer describe U
        self._Wc = None

    def invalidate(self):
        """Call after changing ``U`` in place (both paths cache prim(U))."""
        self._wcur = None
        self._Wc = None

    # ---- kernels behind one interface
    def _cached(self):
        """Composed path: the primitives stored at the end of the last step describe U."""
        return self._Wc is not None and np.array_equal(self._Wc[0], self._U)

    def prim(self, U=None):
        """Primitive variables (9, nz, nr) of ``U`` (default: the state) and the number of
        positivity fixes applied to it (``U`` is corrected in place where a floor acts)."""
        if U is None and self._fused:
            if self._wcur is None:
                self._refresh()
            return self._Wbuf[self._wcur][:NEQ, NG:-NG, NG:-NG].copy(), self._pend_fix
        if U is None and self._cached():
            return self._Wc[1].copy(), self._pend_fix
        U = self.U if U is None else U
        W, nfix = self._k.cons_to_prim(U, *self._g, self.cfg.alpha_min, self.cfg.rho_floor)
        return W, nfix

    def prim_view(self):
        """Read-only primitives (9, nz, nr) of the state without a copy (numba kernel: a view
        of the cached buffer, valid until the next step or change of ``U``; reference kernel:
        a fresh array). For per-step diagnostics that read a few lines of the grid."""
        if not self._fused:
            return self.prim()[0]
        if self._wcur is None:
            self._refresh()
        v = self._Wbuf[self._wcur][:NEQ, NG:-NG, NG:-NG]
        v.flags.writeable = False
        return v

    def rhs(self, W):
        self.n_rhs += 1
        Wp = pad(W, self.cfg.bc)
        return self._k.rhs(Wp, self.dr, self.dz, self.rc, self.rf, self.cfg.axisym, self.cfg.order, *self._g,
                           self.cfg.relax_velocity and self.cfg.relax_pressure)

    def _stage_fix(self, U, t):
        """Floors and relaxation of a stage: α and mass floors, velocity relaxation, the pressure
        floor (on the velocity-relaxed internal energy), pressure relaxation (the fused kernel
        does the same operations, continuum.bn.fast._update_row)."""
        e0 = float(np.sum((U[4] + U[8]) * self._vol))
        c = self.cfg
        if c.relax_velocity != c.relax_pressure:
            raise NotImplementedError("velocity-only or pressure-only relaxation is not offered")
        if c.relax_velocity:
            self.n_fixes += self._k.floor_mass(U, c.alpha_min, c.rho_floor)
            self._k.relax_velocity(U)
        _, nfix = self.prim(U)
        self.n_fixes += nfix
        if c.relax_velocity:
            self.n_fail += self._k.relax_pressure(U, *self._g, c.alpha_void, c.spall_strength, t, self.tfail,
                                                  c.gas_e_max, c.alpha_min)
        # net energy taken out by the positivity floors and the filler thermostat (J per radian
        # in (r, z), J/m in planar); exactly 0 when neither acts
        self.e_filler_removed += e0 - float(np.sum((U[4] + U[8]) * self._vol))

    def dt_cfl(self, W):
        return self.cfg.cfl / self._k.max_speed(W, self.dr, self.dz, *self._g)

    # ---- fused numba path: one compiled pass per RK stage (continuum.bn.fast._stage)
    def _buffers(self):
        from continuum.bn import fast
        c = self.cfg
        shape = (fast.NW, c.nz + 2 * NG, c.nr + 2 * NG)
        self._Wbuf = [np.zeros(shape), np.zeros(shape)]
        self._Ubuf = [np.empty_like(self._U), np.empty_like(self._U)]
        self._kinds = np.array([fast.BC_CODE[c.bc[s]] for s in SIDES], dtype=np.int64)
        self._volr = np.ascontiguousarray(self._vol[0])

    def _refresh(self):
        """prim(U) into a padded buffer (with ghosts and sound speeds), the CFL rate and the
        intact-solid pressure minimum (folded in at the next step, as the reference path)."""
        from continuum.bn import fast
        if self._Wbuf is None:
            self._buffers()
        c = self.cfg
        nfix, rate, pmin = fast._prim_pad(self._U, *self._g, c.alpha_min, c.rho_floor, self.dr, self.dz,
                                             c.alpha_void, self._kinds, self._Wbuf[0])
        self._wcur = 0
        self._pend_fix, self._rate, self._pend_pmin = int(nfix), float(rate), float(pmin)
        self._nb = self._block_rows()

    def _block_rows(self):
        """Number of lowest rows bitwise equal to row 0 (state and failure times) when the
        z-invariant block applies (zero-gradient z_lo, z_block_tol set), else 0."""
        if self.cfg.z_block_tol is None or self.cfg.bc["z_lo"] != "outflow":
            return 0
        U = self._U
        same = np.all(U == U[:, :1, :], axis=(0, 2)) & np.all(self.tfail == self.tfail[:1], axis=1)
        return int(self.cfg.nz if same.all() else np.argmin(same))

    def _step_fused(self, dt_max):
        from continuum.bn import fast
        c = self.cfg
        if c.relax_velocity != c.relax_pressure:
            raise NotImplementedError("velocity-only or pressure-only relaxation is not offered")
        if c.rk not in (1, 2, 3):
            raise ValueError("rk must be 1, 2 or 3")
        if self._wcur is None:
            self._refresh()
        self.n_fixes += self._pend_fix
        self.p_min_solid = min(self.p_min_solid, self._pend_pmin)
        dt = min(c.cfl / self._rate, dt_max)
        U0 = self._U
        free = [b for b in self._Ubuf + [U0] if b is not U0][:2]
        if len(free) < 2:   # U was replaced from outside by one of the buffers' arrays
            free = [np.empty_like(U0), np.empty_like(U0)]
        Ua, Ub = free
        t1 = self.t + dt
        plan = {1: ((0, U0, Ua, t1),),
                2: ((0, U0, Ua, t1), (1, Ua, Ub, t1)),
                3: ((0, U0, Ua, t1), (2, Ua, Ub, self.t + 0.5 * dt), (3, Ub, Ua, t1))}[c.rk]
        w = self._wcur
        for kind, U1, Uo, ts in plan:
            nf1, nfail, erem, nf2, rate, pmin, fin, self._nb = fast._stage(
                self._Wbuf[w], self.dr, self.dz, self.rc, self.rf, c.axisym, c.order, *self._g, kind, dt,
                U0, U1, Uo, self._volr, c.relax_velocity, c.alpha_void, c.spall_strength, ts, self.tfail,
                c.gas_e_max, c.alpha_min, c.rho_floor, self._kinds, self._Wbuf[1 - w],
                self._nb, c.z_block_tol or 0.0)
            w = 1 - w
            self.n_rhs += 1
            self.n_fixes += nf1
            self.n_fail += nfail
            self.e_filler_removed += erem
        Uf = plan[-1][2]
        self._Ubuf = [b for b in (U0, Ua, Ub) if b is not Uf]
        self._U = Uf
        self._wcur = w
        self._pend_fix, self._rate, self._pend_pmin = int(nf2), float(rate), float(pmin)
        self._finite = fin == 0.0
        self.t = t1
        self.nsteps += 1
        return dt

    def step(self, dt_max=np.inf):
        """Advance one time step (CFL-limited, at most ``dt_max``); returns dt."""
        if self._fused:
            return self._step_fused(dt_max)
        if self._cached():   # the primitives of the last step's end
            W, nfix = self._Wc[1], 0
        else:
            W, nfix = self.prim()
        self.n_fixes += nfix + self._pend_fix
        self._pend_fix = 0
        ps = W[4][W[0] > 1.0 - self.cfg.alpha_void]
        if ps.size:
            self.p_min_solid = min(self.p_min_solid, float(ps.min()))
        dt = min(self.dt_cfl(W), dt_max)
        U0 = self.U
        t1 = self.t + dt
        if self.cfg.rk == 2:
            U1 = U0 + dt * self.rhs(W)
            self._stage_fix(U1, t1)
            W1, _ = self.prim(U1)
            U2 = 0.5 * U0 + 0.5 * (U1 + dt * self.rhs(W1))
            self._stage_fix(U2, t1)
            self.U = U2
        elif self.cfg.rk == 3:
            U1 = U0 + dt * self.rhs(W)
            self._stage_fix(U1, t1)
            W1, _ = self.prim(U1)
            U2 = 0.75 * U0 + 0.25 * (U1 + dt * self.rhs(W1))
            self._stage_fix(U2, self.t + 0.5 * dt)
            W2, _ = self.prim(U2)
            U3 = U0 / 3.0 + 2.0 / 3.0 * (U2 + dt * self.rhs(W2))
            self._stage_fix(U3, t1)
            self.U = U3
        elif self.cfg.rk == 1:
            U1 = U0 + dt * self.rhs(W)
            self._stage_fix(U1, t1)
            self.U = U1
        else:
            raise ValueError("rk must be 1, 2 or 3")
        # the floors of the new state's primitives act on U now and these primitives start the
        # next step (as in the fused stage); the floors are counted with the next step, as there
        Wn, self._pend_fix = self.prim(self.U)
        self._Wc = (self._U.copy(), Wn)   # a copy: U may be changed in place
        self.t = t1
        self.nsteps += 1
        return dt

    def run(self, t_end, callback=None, max_steps=10_000_000):
        while self.t < t_end * (1 - 1e-12) and self.nsteps < max_steps:
            self.step(t_end - self.t)
            if not (self._finite if self._fused else np.all(np.isfinite(self.U))):
                from xcav.errors import SolverError
                raise SolverError(f"BN solver produced non-finite values at t = {self.t:.4g} s")
            if callback is not None:
                callback(self)
        return self

    def totals(self):
        """Integrals of mass, r/x-momentum, z-momentum, energy (both phases) over the grid."""
        vol = (self.rc if self.cfg.axisym else np.ones_like(self.rc))[None, :] * self.dr * self.dz
        U = self.U
        return np.array([np.sum((U[1] + U[5]) * vol), np.sum((U[2] + U[6]) * vol),
                         np.sum((U[3] + U[7]) * vol), np.sum((U[4] + U[8]) * vol)])


def resolved_start(cfg: BNConfig, W0, refine: int = 8, crossings: float = 32.0, t0: float = 0.0) -> BNSolver:
    """A solver on ``cfg``'s grid whose state is the start-up of ``W0`` computed on a grid ``refine``
    times finer (along every axis with more than one cell) for as long as the fastest wave of ``W0`` needs
    to cross ``crossings`` cells of ``cfg``'s grid, t_sw = crossings / max_k((|u| + c)/Δr + (|u| + c)/Δz),
    then restricted conservatively (volume-weighted averages of U over each coarse cell; failure time the
    earliest of the fine cells; floors, failures and removed energy carried over).

    Why (issue #21 (B), docs/BN_CALIBRATION.md "Tension in intact LiF with a 1e-9 gas trace"): a release
    fan that starts from a discontinuity is not resolved during its first steps; the cell averages of the
    unresolved fan are not on its isentrope — even the exact solution's own averages (Godunov's exact first
    step) — and the grid emits a pulse of area ∝ Δx that a free surface reflects as tension in intact
    solid. The pulse is small once the fan spans ≳ 10 coarse cells when the coarse grid takes it over
    (LiF 50 GPa | air, 800 cells: handed over after 3 µs / 5 µs, i.e. 22 / 36 crossings of the fastest
    wave, the LiF ends at +4.3 / +8.5 MPa instead of −37.7; refine 4, 8, 16 give the same to 0.3 MPa
    after 3 µs). Both parameters are numbers of cells. The default solver start is unchanged (the crater
    does not use this: its 1e-6 void filler takes up the pulse)."""
    if refine < 1 or int(refine) != refine:
        raise ValueError(f"refine = {refine!r}; allowed: an integer >= 1")
    if not crossings > 0:
        raise ValueError(f"crossings = {crossings!r}; allowed: > 0")
    from dataclasses import replace
    W0 = np.asarray(W0, dtype=float)
    coarse = BNSolver(cfg, W0)
    coarse.t = t0
    rr = int(refine) if cfg.nr > 1 else 1
    rz = int(refine) if cfg.nz > 1 else 1
    fine = BNSolver(replace(cfg, nr=cfg.nr * rr, nz=cfg.nz * rz), np.repeat(np.repeat(W0, rz, axis=1), rr, axis=2))
    fine.t = t0
    rate = ref.max_speed(W0, coarse.dr, coarse.dz, *coarse._g)
    fine.run(t0 + crossings / rate)
    nq, nz, nr = W0.shape
    vol = fine._vol                                     # (1, nr·rr): r dr dz (axisymmetric) or dr dz
    num = (fine.U * vol).reshape(nq, nz, rz, nr, rr).sum(axis=(2, 4))
    den = np.broadcast_to(vol, fine.U.shape[1:]).reshape(nz, rz, nr, rr).sum(axis=(1, 3))
    coarse.U = num / den
    coarse.t = fine.t
    coarse.tfail = fine.tfail.reshape(nz, rz, nr, rr).min(axis=(1, 3))
    coarse.n_fixes, coarse.n_fail = fine.n_fixes, fine.n_fail
    coarse.e_filler_removed, coarse.p_min_solid = fine.e_filler_removed, fine.p_min_solid
    return coarse
