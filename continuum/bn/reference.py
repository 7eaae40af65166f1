"""Plain numpy reference kernels of the Baer–Nunziato solver (obviously right, small grids).

Every function here has a numba twin in :mod:`continuum.bn.fast` with the same signature
and the same arithmetic; ``tests/test_bn_kernels.py`` checks that they agree to round-off.
Array layout: primitive ``W`` and conservative ``U`` are ``(9, nz, nr)`` (see
:mod:`continuum.bn.solver` for the variable order); padded arrays carry 2 ghost cells on
every side.
"""
from __future__ import annotations

import math

import numpy as np

NG = 2  # ghost layers (MUSCL needs two)
ATRACE = 0.05  # volume fraction below which a phase does not limit the time step
THINC_BETA = 1.6   # THINC steepness β (Sun, Inaba & Xiao 2016, JCP 323, 1: β = 1.6)
THINC_TB = math.tanh(THINC_BETA)
THINC_CB = math.cosh(THINC_BETA)
AJUMP = 1e-3  # |Δα| across a face above which the face is first order


def minmod(a, b):
    return np.where(a * b > 0.0, np.where(np.abs(a) < np.abs(b), a, b), 0.0)


def hllc(rl, unl, utl, pl, rr, unr, utr, pr, g, pinf, al, ar, pI, sc=None, force=False):
    """HLLC-type flux of one stiffened-gas phase across a volume-fraction jump, per unit α.

    Three waves S_L < S* < S_R (Davis estimates S_L = min(u_L − c_L, u_R − c_R),
    S_R = max(u_L + c_L, u_R + c_R)). The star pressures follow from Rankine–Hugoniot across
    S_L and S_R, p*_K = p_K + ρ_K (S_K − u_K)(S* − u_K), and S* from the BN momentum jump
    condition across the phase contact (where α jumps, cf. Schwendeman, Wahle & Kapila 2006;
    Tokareva & Toro 2010):  α_L p*_L − α_R p*_R = p_I (α_L − α_R). For α_L = α_R this is the
    HLLC of Toro, Spruce & Speares (1994); for α_R → 0 it gives p*_L = p_I (a free surface).
    The star states and fluxes F*_K = F_K + S_K (U*_K − U_K) are Toro's (2009, §10.4).
    ``sc`` (optional) imposes the contact speed where |α_L − α_R| > AJUMP: the gas phase uses
    the solid's S* there (the speed
    that also carries α), so that α* and the gas star state always come from the same side
    and the gas volume and mass move together (one contact: u_g = u_s after velocity
    relaxation). The gas star pressures then follow from Rankine–Hugoniot with that S*.
    ``force``: impose ``sc`` at every face (the relaxed, one-velocity flux of :func:`rhs`).
    Returns (mass, normal momentum, tangential momentum, energy) fluxes and S*.
    """
    cl = np.sqrt(g * (pl + pinf) / rl)
    cr = np.sqrt(g * (pr + pinf) / rr)
    sl = np.minimum(unl - cl, unr - cr)
    sr = np.maximum(unl + cl, unr + cr)
    ml = rl * (sl - unl)
    mr = rr * (sr - unr)
    ss = (ar * pr - al * pl + pI * (al - ar) + al * unl * ml - ar * unr * mr) / (al * ml - ar * mr)
    # The jump condition does not bound S* by (S_L, S_R) (a trace phase can ask for anything):
    # keep S* inside the signal-speed bounds with a margin, so ρ*_K = ρ_K (S_K − u_K)/(S_K − S*)
    # stays finite and positive and α is never carried faster than a sound wave.
    mg = 0.05 * (sr - sl)
    ss = np.minimum(np.maximum(ss, sl + mg), sr - mg)
    if sc is not None:   # imposed contact speed where α jumps; widen the outer waves to contain it
        use = (np.abs(al - ar) > AJUMP) | force
        ss = np.where(use, sc, ss)
        sl = np.where(use, np.minimum(sl, ss - 0.1 * cl), sl)
        sr = np.where(use, np.maximum(sr, ss + 0.1 * cr), sr)
        ml = rl * (sl - unl)
        mr = rr * (sr - unr)
    el = (pl + g * pinf) / (g - 1.0) + 0.5 * rl * (unl * unl + utl * utl)
    er = (pr + g * pinf) / (g - 1.0) + 0.5 * rr * (unr * unr + utr * utr)
    fl = (rl * unl, rl * unl * unl + pl, rl * unl * utl, unl * (el + pl))
    fr = (rr * unr, rr * unr * unr + pr, rr * unr * utr, unr * (er + pr))
    ul = (rl, rl * unl, rl * utl, el)
    ur = (rr, rr * unr, rr * utr, er)
    cfl = ml / (sl - ss)
    cfr = mr / (sr - ss)
    usl = (cfl, cfl * ss, cfl * utl, cfl * (el / rl + (ss - unl) * (ss + pl / ml)))
    usr = (cfr, cfr * ss, cfr * utr, cfr * (er / rr + (ss - unr) * (ss + pr / mr)))
    sel = ss
    out = []
    for q in range(4):
        fsl = fl[q] + sl * (usl[q] - ul[q])
        fsr = fr[q] + sr * (usr[q] - ur[q])
        f = np.where(sl >= 0.0, fl[q], np.where(sel >= 0.0, fsl, np.where(sr > 0.0, fsr, fr[q])))
        out.append(f)
    return out[0], out[1], out[2], out[3], ss


def interface_pressure(WL, WR, ni, gs, ps, gg, pg):
    """p_I at a face: the gas-phase acoustic interface pressure (Baer & Nunziato's p_I = p_g,
    evaluated at the face), p_I = (Z_R p_L + Z_L p_R + Z_L Z_R (u_L − u_R))/(Z_L + Z_R) with
    the gas states only (Z = ρ_g c_g), kept above the gas EOS limit −π_g.

    The solid sees the gas (void) pressure at an interface, and the gas is pushed by its own
    pressure only: −∇(α_g p_g) + p_I ∇α_g = −α_g ∇p_g for p_I = p_g. (A mixture-averaged
    p_I carries the solid's tension into the gas momentum of a trace gas next to an opened
    void — GPa forces on a kg/m³ phase — and blows up.) Equals p when p and u are uniform."""
    cl = np.sqrt(gg * (WL[8] + pg) / WL[5])
    cr = np.sqrt(gg * (WR[8] + pg) / WR[5])
    zl = WL[5] * cl
    zr = WR[5] * cr
    pI = (zr * WL[8] + zl * WR[8] + zl * zr * (WL[ni + 4] - WR[ni + 4])) / (zl + zr)
    return np.maximum(pI, -pg * (1.0 - 1e-6))


def _mix(a, rs, us, cs, p_s, rg, ug, cg, p_g):
    """Mixture density, velocity, pressure and frozen sound speed of one face state:
    ρ = α_s ρ_s + α_g ρ_g, u = Σ α_k ρ_k u_k / ρ, p = Σ α_k p_k, c_f² = Σ α_k ρ_k c_k² / ρ."""
    ms = a * rs
    mg = (1.0 - a) * rg
    r = ms + mg
    u = (ms * us + mg * ug) / r
    p = a * p_s + (1.0 - a) * p_g
    c = np.sqrt((ms * cs * cs + mg * cg * cg) / r)
    return r, u, p, c


def mixture_contact(al, rsl, usl, csl, psl, rgl, ugl, cgl, pgl, ar, rsr, usr, csr, psr, rgr, ugr, cgr, pgr):
    """Contact speed S* and contact pressure p* of the mixture HLLC Riemann problem at a face
    (the relaxed flux, see :func:`rhs`): Toro (2009) eq. (10.37), (10.36) with the mixture
    state of :func:`_mix` on each side and Davis bounds S_L = min(u_L − c_L, u_R − c_R),
    S_R = max(u_L + c_L, u_R + c_R) of the frozen mixture sound speed (c_f ≥ the relaxed,
    Wood sound speed, so the bounds contain the relaxed waves). S* = u, p* = p when p and u
    are uniform (whatever α, ρ_k)."""
    rl, ul, pl, cl = _mix(al, rsl, usl, csl, psl, rgl, ugl, cgl, pgl)
    rr, ur, pr, cr = _mix(ar, rsr, usr, csr, psr, rgr, ugr, cgr, pgr)
    sl = np.minimum(ul - cl, ur - cr)
    sr = np.maximum(ul + cl, ur + cr)
    ml = rl * (sl - ul)
    mr = rr * (sr - ur)
    ss = (pr - pl + ul * ml - ur * mr) / (ml - mr)
    return ss, pl + ml * (ss - ul)


def thinc(am, a0, ap):
    """THINC face values (right face, left face) of the volume fraction in a cell with value a0
    between neighbours am, ap (Xiao, Honma & Kono 2005, Int. J. Numer. Meth. Fluids 48, 1023;
    the form of Sun, Inaba & Xiao 2016, JCP 323, 1, eqs. (10)–(12)): a tanh step of steepness
    β = THINC_BETA between min(am, ap) and max(am, ap) holding the cell average a0. Cells that
    are not monotone keep a0 (first order)."""
    lo = np.minimum(am, ap)
    d = np.abs(ap - am)
    th = np.where(ap >= am, 1.0, -1.0)
    mono = (ap - a0) * (a0 - am) > 0.0
    c = np.where(mono, (a0 - lo) / np.where(mono, d, 1.0), 0.5)
    A = (np.exp(th * THINC_BETA * (2.0 * c - 1.0)) / THINC_CB - 1.0) / THINC_TB
    right = lo + 0.5 * d * (1.0 + th * (THINC_TB + A) / (1.0 + A * THINC_TB))
    left = lo + 0.5 * d * (1.0 + th * A)
    return np.where(mono, right, a0), np.where(mono, left, a0)


def _faces(Wp, axis, order, gs, ps, gg, pg):
    """Left/right face states along ``axis`` (1 = z, 2 = r) with minmod MUSCL and positivity
    fallback; with ``order`` ≥ 2 the volume fraction at a face across which α jumps
    (|Δα| > AJUMP: a material interface) is the THINC value (:func:`thinc`), the phase states
    there first order."""
    n = Wp.shape[axis]
    if axis == 2:
        sl = lambda a, b: Wp[:, NG:-NG, a:n - b] if b else Wp[:, NG:-NG, a:]  # noqa: E731
    else:
        sl = lambda a, b: Wp[:, a:n - b, NG:-NG] if b else Wp[:, a:, NG:-NG]  # noqa: E731
    # cells 1 .. n-2 (padded index) carry slopes; faces f = 0..N between cells 1+f and 2+f
    wm, w0, wp = sl(0, 2), sl(1, 1), sl(2, 0)
    if order >= 2:
        d = minmod(w0 - wm, wp - w0)
    else:
        d = np.zeros_like(w0)
    if axis == 2:
        WL = w0[:, :, :-1] + 0.5 * d[:, :, :-1]
        WR = w0[:, :, 1:] - 0.5 * d[:, :, 1:]
        W1, W2 = w0[:, :, :-1], w0[:, :, 1:]
    else:
        WL = w0[:, :-1, :] + 0.5 * d[:, :-1, :]
        WR = w0[:, 1:, :] - 0.5 * d[:, 1:, :]
        W1, W2 = w0[:, :-1, :], w0[:, 1:, :]
    # first order where α jumps (material interfaces, voids): limited primitive slopes of a
    # trace phase across a jump produce states far from either cell (and crash the run)
    bad = ((np.abs(W2[0] - W1[0]) > AJUMP) | (WL[0] <= 0.0) | (WL[0] >= 1.0) | (WR[0] <= 0.0) | (WR[0] >= 1.0)
           | (WL[1] <= 0.0) | (WR[1] <= 0.0) | (WL[5] <= 0.0) | (WR[5] <= 0.0)
           | (WL[4] + ps <= 0.0) | (WR[4] + ps <= 0.0) | (WL[8] + pg <= 0.0) | (WR[8] + pg <= 0.0))
    WL = np.where(bad[None], W1, WL)
    WR = np.where(bad[None], W2, WR)
    if order >= 2:
        tr, tl = thinc(wm[0], w0[0], wp[0])
        jump = np.abs(W2[0] - W1[0]) > AJUMP
        if axis == 2:
            WL[0] = np.where(jump, tr[:, :-1], WL[0])
            WR[0] = np.where(jump, tl[:, 1:], WR[0])
        else:
            WL[0] = np.where(jump, tr[:-1, :], WL[0])
            WR[0] = np.where(jump, tl[1:, :], WR[0])
    return WL, WR


def rhs(Wp, dr, dz, rc, rf, axisym, order, gs, ps, gg, pg, relaxed=True):
    """dU/dt of the BN model (see :mod:`continuum.bn.solver` for the discretization).

    ``relaxed`` (instantaneous velocity and pressure relaxation follows every stage): one
    contact per face for both phases and the volume fraction, S* and p_I = p* of the mixture
    HLLC problem (:func:`mixture_contact`). Otherwise (frozen 7-equation fluxes): the solid
    contact from the BN jump condition with the gas acoustic p_I (:func:`interface_pressure`)."""
    W = Wp[:, NG:-NG, NG:-NG]
    nz, nr = W.shape[1:]
    dU = np.zeros((9, nz, nr))
    geo = 1.0 if axisym else 0.0
    a = W[0]
    for axis in (2, 1):
        WL, WR = _faces(Wp, axis, order, gs, ps, gg, pg)
        if axis == 2:
            ni, ti, h = 2, 3, dr
            wf = rf[None, :] if axisym else np.ones((1, nr + 1))
            wc = rc[None, :] if axisym else np.ones((1, nr))
        else:
            ni, ti, h = 3, 2, dz
            wf = np.ones((1, 1))
            wc = np.ones((1, 1))
        if relaxed:
            csl = np.sqrt(gs * (WL[4] + ps) / WL[1])
            csr = np.sqrt(gs * (WR[4] + ps) / WR[1])
            cgl = np.sqrt(gg * (WL[8] + pg) / WL[5])
            cgr = np.sqrt(gg * (WR[8] + pg) / WR[5])
            sm, pI = mixture_contact(WL[0], WL[1], WL[ni], csl, WL[4], WL[5], WL[ni + 4], cgl, WL[8],
                                     WR[0], WR[1], WR[ni], csr, WR[4], WR[5], WR[ni + 4], cgr, WR[8])
        else:
            sm, pI = None, interface_pressure(WL, WR, ni, gs, ps, gg, pg)
        fs = hllc(WL[1], WL[ni], WL[ti], WL[4], WR[1], WR[ni], WR[ti], WR[4], gs, ps, WL[0], WR[0], pI,
                  sm, relaxed)
        fg = hllc(WL[5], WL[ni + 4], WL[ti + 4], WL[8], WR[5], WR[ni + 4], WR[ti + 4], WR[8], gg, pg,
                  1.0 - WL[0], 1.0 - WR[0], pI, fs[4], relaxed)
        ui = fs[4]
        af = np.where(ui >= 0.0, WL[0], WR[0])
        ag = 1.0 - af
        F = np.zeros((9,) + af.shape)
        F[1], F[ni], F[ti], F[4] = af * fs[0], af * fs[1], af * fs[2], af * fs[3]
        F[5], F[ni + 4], F[ti + 4], F[8] = ag * fg[0], ag * fg[1], ag * fg[2], ag * fg[3]
        if axis == 2:
            Fp, Fm = F[:, :, 1:], F[:, :, :-1]
            wp_, wm_ = wf[:, 1:], wf[:, :-1]
            afp, afm, uip, uim, pip, pim = af[:, 1:], af[:, :-1], ui[:, 1:], ui[:, :-1], pI[:, 1:], pI[:, :-1]
        else:
            Fp, Fm = F[:, 1:, :], F[:, :-1, :]
            wp_, wm_ = wf, wf
            afp, afm, uip, uim, pip, pim = af[1:, :], af[:-1, :], ui[1:, :], ui[:-1, :], pI[1:, :], pI[:-1, :]
        for q in range(1, 9):
            dU[q] -= (wp_ * Fp[q] - wm_ * Fm[q]) / (wc * h)
        dU[0] -= (uip * (afp - a) + uim * (a - afm)) / h
        # nozzling: each face's α jump carries that face's p_I, u_I (Σ over phases is zero)
        noz = (wp_ * pip * (afp - a) + wm_ * pim * (a - afm)) / (wc * h)
        nze = (wp_ * pip * uip * (afp - a) + wm_ * pim * uim * (a - afm)) / (wc * h)
        dU[ni] += noz
        dU[ni + 4] -= noz
        dU[4] += nze
        dU[8] -= nze
        if axis == 2 and axisym:
            dU[2] += a * W[4] / wc
            dU[6] += (1.0 - a) * W[8] / wc
    return dU


def cons_to_prim(U, gs, ps, gg, pg, amin, rho_floor):
    """Primitive variables with positivity: α in [amin, 1−amin], ρ ≥ floor, p above the EOS limit.

    Returns (W, n_fixed). ``U`` is modified in place where a floor had to act (so the
    conservative state stays the one the primitives describe).
    """
    a = np.clip(U[0], amin, 1.0 - amin)
    U[0] = a
    W = np.empty_like(U)
    W[0] = a
    nfix = 0
    for b, al, g, pinf in ((1, a, gs, ps), (5, 1.0 - a, gg, pg)):
        m = U[b]
        low = m < al * rho_floor
        nfix += int(low.sum())
        m = np.where(low, al * rho_floor, m)
        U[b] = m
        rho = m / al
        ur = U[b + 1] / m
        uz = U[b + 2] / m
        rhoe = U[b + 3] / al - 0.5 * rho * (ur * ur + uz * uz)
        p = (g - 1.0) * rhoe - g * pinf
        pfloor = -pinf * (1.0 - 1e-6) + 1e-9   # just above the EOS limit −π
        bad = p < pfloor
        nfix += int(bad.sum())
        p = np.where(bad, pfloor, p)
        U[b + 3] = np.where(bad, al * ((p + g * pinf) / (g - 1.0) + 0.5 * rho * (ur * ur + uz * uz)), U[b + 3])
        W[b], W[b + 1], W[b + 2], W[b + 3] = rho, ur, uz, p
    return W, nfix


def floor_mass(U, amin, rho_floor):
    """α_s into [amin, 1 − amin] and the phase masses up to α_k ρ_floor, in place (the first two
    floors of :func:`cons_to_prim`, the same operations); returns the number of mass floors."""
    a = np.clip(U[0], amin, 1.0 - amin)
    U[0] = a
    nfix = 0
    for b, al in ((1, a), (5, 1.0 - a)):
        m = U[b]
        low = m < al * rho_floor
        nfix += int(low.sum())
        U[b] = np.where(low, al * rho_floor, m)
    return nfix


def relax_velocity(U):
    """Instantaneous velocity relaxation in place: u = Σ m_k u_k / Σ m_k, each phase gains
    ½ m_k |u − u_k|² of internal energy (total energy E_k += m_k u·(u − u_k)).

    The solver relaxes the velocities of a stage *before* the pressure floor of
    :func:`cons_to_prim` acts: the internal energy that the EOS and the floor see is the relaxed
    one (the momentum a light phase receives at a contact is shared with the other phase by the
    relaxation; its kinetic energy in the unrelaxed intermediate state may exceed its energy)."""
    ms, mg = U[1], U[5]
    m = ms + mg
    urs, uzs, urg, uzg = U[2] / ms, U[3] / ms, U[6] / mg, U[7] / mg
    ur = (U[2] + U[6]) / m
    uz = (U[3] + U[7]) / m
    U[4] += ms * (ur * (ur - urs) + uz * (uz - uzs))
    U[8] += mg * (ur * (ur - urg) + uz * (uz - uzg))
    U[2], U[3], U[6], U[7] = ms * ur, ms * uz, mg * ur, mg * uz


def relax(U, gs, ps, gg, pg, avoid, sigma, t, tfail, emax=np.inf, amin=0.0):
    """:func:`relax_velocity` then :func:`relax_pressure` (in place); returns the number of new failures."""
    relax_velocity(U)
    return relax_pressure(U, gs, ps, gg, pg, avoid, sigma, t, tfail, emax, amin)


def _increment(zk, pk, pik, zj, pj, pij):
    """x = p − p_k of the pressure relaxation: with z = α/γ, D = p_j − p_k, B = p_k + π_k,
    z_k (p_k − p)(p + π_j) + z_j (p_j − p)(p + π_k) = 0 is
    (z_k + z_j) x² + (z_k (p_k + π_j) + z_j B − z_j D) x − z_j D B = 0; its larger root (the one
    with p > −min π) in the cancellation-free form (x = 0 exactly for D = 0)."""
    d = pj - pk
    bk = pk + pik
    qa = zk + zj
    qb = zk * (pk + pij) + zj * bk - zj * d
    qc = -zj * d * bk
    sq = np.sqrt(np.maximum(qb * qb - 4.0 * qa * qc, 0.0))
    return np.where(qb > 0.0, -2.0 * qc / np.where(qb > 0.0, qb + sq, 1.0), (sq - qb) / (2.0 * qa))


def relax_pressure(U, gs, ps, gg, pg, avoid, sigma, t, tfail, emax=np.inf, amin=0.0):
    """Instantaneous pressure relaxation of a velocity-relaxed state (in place; see
    :func:`relax_velocity`); returns the number of new failures.

    Velocity: u = Σ m_k u_k / Σ m_k; each phase gains ½ m_k |u − u_k|² of internal energy.
    Pressure (Saurel, Petitpas & Berry 2009 form with p_I = p): e_k = e_k0 − p (v_k − v_k0),
    Σ α_k = 1. With the SG EOS this is δα_k = α_k (p_k − p)/(γ_k (p + π_k)), E_k' = E_k − p δα_k
    (E_k = α_k ρ_k e_k) and Σ_k α_k (p_k − p)/(γ_k (p + π_k)) = 0, whose one root on
    p > −min π_k (the left side decreases monotonically there) is found as p = p_s + x from a
    quadratic in the increment x, in the cancellation-free form; δα is taken from the phase
    farther from its EOS limit (larger p + π_k). Written in increments, a cell with p_s = p_g is left exactly as it is and the
    round-off of the dominant phase's energy is never handed to a trace phase (the absolute form
    α' = f(E_k, p), E_g' = E_s + E_g − E_s' put ε·E_s into E_g: relative errors ε E_s/E_g ~ 1e-8
    in a 1e-6 gas trace per stage, the seed of the instability of issue #21 problem 3).

    Skipped in *intact solid under tension*: α_g < avoid, never failed, and −σ ≤ p_s < 0 (the
    solid carries the tension; both phases keep their energies). The criterion has no
    dimensional constant: α_g < avoid is a volume fraction, tension is the sign of p_s (the
    former rule, p_s below a fixed 1 kPa, held a gas at 0.1 Pa as "solid under tension" and
    pinned its trace phase at 1 kPa). A cell whose
    solid pressure drops below −σ fails (spall / cavitation): it relaxes, the void opens,
    ``tfail`` records the time.

    Void filler (``emax`` < inf, J/kg): the gas phase stands for vacuum / the content of voids.
    In cells where the solid is present (α_s > ATRACE) its specific internal energy is capped
    at ``emax`` and the excess is *removed* (a thermostat on the filler), and in held cells its
    energy is reset to the hold state without touching the solid. The filler's sound speed so
    stays ≤ √(γ_g(γ_g − 1) emax) instead of the 10⁵–10¹¹ m/s its trace mass reaches from
    compression / nozzling work (which throttled the CFL step). Only the filler's energy is
    changed (α_g p_g/(γ_g − 1) per volume; the solver reports the total as
    ``e_filler_removed``); handing the excess to the LiF instead (energy conserving) pumped
    the numerical heating of the filler into LiF hot spots of 10² GPa. Gas-dominated cells
    (α_s ≤ ATRACE) keep their heat (real gas / ejecta shocks). Where the Saurel step would
    heat the filler above the cap, the cell is relaxed with the filler at E_g = m_g emax and
    the solid at its own energy E_s: with A = (γ_s−1)E_s, B = γ_s π_s − γ_g π_g,
    C = (γ_g−1)E_g, the equal pressure A/α_s − γ_s π_s = C/α_g − γ_g π_g gives
    B α_s² − (A + B + C) α_s + A = 0, whose root in (0, 1) is α_s = 2A/(S + √(S² − 4AB)),
    S = A + B + C. The relaxed α is kept in [amin, 1 − amin].
    """
    ms, mg = U[1], U[5]
    ur = U[2] / ms      # the common velocity (relax_velocity)
    uz = U[3] / ms
    kin_s = 0.5 * ms * (ur * ur + uz * uz)
    kin_g = 0.5 * mg * (ur * ur + uz * uz)
    a = U[0]
    es = U[4] - kin_s   # m_s e_s
    eg = U[8] - kin_g
    egmax = np.where(a > ATRACE, mg * emax, np.inf)
    eg = np.minimum(eg, egmax)
    p_s = (gs - 1.0) * es / a - gs * ps
    intact = (1.0 - a) < avoid
    unfailed = ~np.isfinite(tfail)
    newfail = intact & (p_s < -sigma) & unfailed
    hold = intact & unfailed & (p_s < 0.0) & (p_s >= -sigma)   # a failed cell never holds tension again
    tfail[newfail] = t
    ag = 1.0 - a
    # Pressure relaxation in increments (see the docstring): p = p_k + x_k from the phase k
    # whose pressure is nearer the root (so that p + π of a phase near its EOS limit, e.g. a gas
    # at p → 0 against LiF in tension, keeps its relative precision); δα_k from the phase with
    # the larger p + π_k (a gas at p = 0 gives 0/0), E_k' = E_k − p δα_k. p_s = p_g gives x = 0, δα = 0 exactly.
    p_g = (gg - 1.0) * eg / ag - gg * pg
    zs = a / gs
    zg = ag / gg
    dp = p_g - p_s
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = _increment(zs, p_s, ps, zg, p_g, pg)     # p − p_s
        xg = _increment(zg, p_g, pg, zs, p_s, ps)     # p − p_g
        gb = np.abs(xs - dp) < np.abs(xs)             # the root is nearer p_g
        x_s = np.where(gb, xg + dp, xs)
        x_g = np.where(gb, xg, xs - dp)
        p = np.where(gb, p_g + xg, p_s + xs)
        bps = np.where(gb, (p_g + ps) + xg, (p_s + ps) + xs)   # p + π_s
        bpg = np.where(gb, (p_g + pg) + xg, (p_s + pg) + xs)   # p + π_g
        da_s = -a * x_s / (gs * bps)
        da_g = ag * x_g / (gg * bpg)   # −δα_g
    da = np.where(bps >= bpg, da_s, da_g)   # from the phase farther from its EOS limit (p + π > 0)
    a_new = np.minimum(np.maximum(a + da, 0.0), 1.0)
    es_new = es - p * (a_new - a)
    eg_new = eg + p * (a_new - a)
    # filler heated above the cap by the relaxation: relax with the filler at its cap
    iso = eg_new > egmax
    qA = (gs - 1.0) * es
    qB = gs * ps - gg * pg
    qC = (gg - 1.0) * np.minimum(eg_new, egmax)
    S = qA + qB + qC
    a_iso = 2.0 * qA / (S + np.sqrt(np.maximum(S * S - 4.0 * qA * qB, 0.0)))
    a_new = np.where(iso, a_iso, a_new)
    es_new = np.where(iso, es, es_new)
    eg_new = np.where(iso, egmax, eg_new)
    a_new = np.where(hold, a, a_new)
    a_new = np.minimum(np.maximum(a_new, amin), 1.0 - amin)
    es_new = np.where(hold, es, es_new)
    eg_new = np.where(hold, eg, eg_new)
    U[0] = a_new
    U[4] = es_new + kin_s
    U[8] = eg_new + kin_g
    return int(newfail.sum())


def max_speed(W, dr, dz, gs, ps, gg, pg):
    """max over cells and non-trace phases of (|u_r| + c)/dr + (|u_z| + c)/dz (the CFL rate)."""
    cs = np.sqrt(gs * (W[4] + ps) / W[1])
    cg = np.sqrt(gg * (W[8] + pg) / W[5])
    rs = (np.abs(W[2]) + cs) / dr + (np.abs(W[3]) + cs) / dz
    rg = (np.abs(W[6]) + cg) / dr + (np.abs(W[7]) + cg) / dz
    # a trace phase (α_k < ATRACE) carries α-weighted, negligible fluxes; its (often huge,
    # meaningless) sound speed must not set the step
    rs = np.where(W[0] > ATRACE, rs, 0.0)
    rg = np.where(1.0 - W[0] > ATRACE, rg, 0.0)
    return float(max(rs.max(), rg.max()))
