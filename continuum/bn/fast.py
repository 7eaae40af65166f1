"""numba kernels of the Baer–Nunziato solver, the twins of :mod:`continuum.bn.reference`.

Same signatures, same arithmetic (checked against the numpy kernels in
``tests/test_bn_kernels.py``); single-threaded (the sweep runs one ξ per core);
``cache=True`` keeps the compiled code between processes.

Besides the twins (``rhs``, ``cons_to_prim``, ``floor_mass``, ``relax_velocity``, ``relax_pressure``,
``relax``, ``max_speed``) this module holds the
*fused stage* used by :class:`continuum.bn.solver.BNSolver` with ``kernel="numba"``:
:func:`_stage` does one Runge–Kutta stage in one pass over the rows of the grid. Per row:
the r faces of the row and the z faces above it (each face once; the faces live in small
row buffers, never in grid-sized face arrays) → the flux divergence, nozzling and hoop terms
→ per cell the RK combination, positivity, velocity / pressure relaxation with the failure
criterion, the energy bookkeeping of floors and filler, and the primitive variables of the
new state (written into a padded buffer whose components 9 and 10 are the phase sound
speeds, so a first-order face does not recompute them) with the CFL rate, the minimum
intact-solid pressure and a finiteness probe. It performs the same operations on the same
numbers as cons_to_prim → rhs → axpy → floor_mass → relax_velocity → cons_to_prim →
relax_pressure → cons_to_prim → max_speed
(only the order of the sum of the energy diagnostic differs); buffers are allocated once by
the caller.

Speed: the row loops are written branch-free (each candidate value computed, then the
region's one selected — the value is computed by the same operations as in the branchy
form, so the result is the same to the last bit) and LLVM vectorizes them (4 doubles per
instruction); see the notes at the row kernels.
"""
from __future__ import annotations

import math

import llvmlite.binding as _llvm
import numpy as np
from numba import njit

NG = 2
ATRACE = 0.05  # as continuum.bn.reference.ATRACE
AJUMP = 1e-3  # as continuum.bn.reference.AJUMP
THINC_BETA = 1.6   # as continuum.bn.reference.THINC_BETA
THINC_TB = math.tanh(THINC_BETA)
THINC_CB = math.cosh(THINC_BETA)
NW = 15       # components of the padded primitive buffer of the fused stage: 9 primitives, c_s, c_g,
              # e_s, e_g (total energy densities), e_s/ρ_s, e_g/ρ_g (see _etot)
BC_CODE = {"axis": 0, "wall": 1, "outflow": 2, "periodic": 3}
_ALIAS_CHECKS = 1024          # LLVM runtime alias-check budget for the row kernels (default 128)
_ALIAS_CHECKS_DEFAULT = 128
_ALIAS_CHECKS_UPD = 8192     # the same for the pointwise row update (more arrays)


# ---------------------------------------------------------------- face fluxes (vectorizable)
# The face kernels are written branch-free (every candidate value computed, then selected), so
# that LLVM vectorizes the loops over the faces of a row; the selected value is computed by the
# same operations as in the branchy reference (same result to the last bit). The loops read
# 22 planes of Wp and write 11 planes of F: more runtime alias checks than LLVM's default
# budget allows, so the row kernels are compiled eagerly with that budget raised (see the end
# of this section); the option is restored afterwards, nothing else in the process sees it.


@njit(cache=True, inline="always", error_model="numpy")
def _hllc(rl, unl, utl, pl, rr, unr, utr, pr, g, pinf, al, ar, pI, sc, usesc, cl, cr, el, er, el_rl, er_rr):
    """HLLC flux of one phase per unit α (continuum.bn.reference.hllc); returns (4 fluxes, S*).
    c: sound speeds, e: total energy densities, e_r: e/ρ of the two states (see _etot)."""
    sl = min(unl - cl, unr - cr)
    sr = max(unl + cl, unr + cr)
    ml = rl * (sl - unl)
    mr = rr * (sr - unr)
    ss = (ar * pr - al * pl + pI * (al - ar) + al * unl * ml - ar * unr * mr) / (al * ml - ar * mr)
    mg = 0.05 * (sr - sl)
    ss = min(max(ss, sl + mg), sr - mg)
    sl2 = min(sl, sc - 0.1 * cl)   # imposed contact speed sc where α jumps (usesc)
    sr2 = max(sr, sc + 0.1 * cr)
    ss = sc if usesc else ss
    sl = sl2 if usesc else sl
    sr = sr2 if usesc else sr
    ml = rl * (sl - unl)
    mr = rr * (sr - unr)
    fl0 = rl * unl
    fl1 = rl * unl * unl + pl
    fl2 = rl * unl * utl
    fl3 = unl * (el + pl)
    fr0 = rr * unr
    fr1 = rr * unr * unr + pr
    fr2 = rr * unr * utr
    fr3 = unr * (er + pr)
    cfl = ml / (sl - ss)
    cfr = mr / (sr - ss)
    x0 = fl0 + sl * (cfl - rl)
    y0 = fr0 + sr * (cfr - rr)
    x1 = fl1 + sl * (cfl * ss - rl * unl)
    y1 = fr1 + sr * (cfr * ss - rr * unr)
    x2 = fl2 + sl * (cfl * utl - rl * utl)
    y2 = fr2 + sr * (cfr * utr - rr * utr)
    x3 = fl3 + sl * (cfl * (el_rl + (ss - unl) * (ss + pl / ml)) - el)
    y3 = fr3 + sr * (cfr * (er_rr + (ss - unr) * (ss + pr / mr)) - er)
    L = sl >= 0.0
    SL = ss >= 0.0
    SR = sr > 0.0
    f0 = fl0 if L else (x0 if SL else (y0 if SR else fr0))
    f1 = fl1 if L else (x1 if SL else (y1 if SR else fr1))
    f2 = fl2 if L else (x2 if SL else (y2 if SR else fr2))
    f3 = fl3 if L else (x3 if SL else (y3 if SR else fr3))
    return f0, f1, f2, f3, ss


@njit(cache=True, inline="always", error_model="numpy")
def _mix(a, rs, us, cs, p_s, rg, ug, cg, p_g):
    """Mixture ρ, u, p, frozen c of a face state (continuum.bn.reference._mix)."""
    ms = a * rs
    mg = (1.0 - a) * rg
    r = ms + mg
    u = (ms * us + mg * ug) / r
    p = a * p_s + (1.0 - a) * p_g
    c = math.sqrt((ms * cs * cs + mg * cg * cg) / r)
    return r, u, p, c


@njit(cache=True, inline="always", error_model="numpy")
def _flux(a_l, rsl, unsl, utsl, psl, rgl, ungl, utgl, pgl, csl, cgl,
          a_r, rsr, unsr, utsr, psr, rgr, ungr, utgr, pgr, csr, cgr, gs, ps, gg, pg, E, relaxed):
    """Face flux from the two states (n: normal, t: tangential velocity; c: sound speeds).
    Returns the phase fluxes times the upwinded interface α (solid mass, normal momentum,
    tangential momentum, energy; the same for the gas), α*, S*_s (u_I) and p_I (the gas-phase
    acoustic interface pressure, continuum.bn.reference.interface_pressure). E: the energies
    (solid L, e/ρ, gas L, e/ρ, solid R, e/ρ, gas R, e/ρ) of the states (_etot). ``relaxed``:
    one contact S* and p_I = p* of the mixture HLLC problem for both phases and α
    (continuum.bn.reference.mixture_contact; the flux of the relaxed model), else the frozen
    7-equation fluxes (solid jump-condition contact, gas acoustic p_I)."""
    zl = rgl * cgl
    zr = rgr * cgr
    pIg = max((zr * pgl + zl * pgr + zl * zr * (ungl - ungr)) / (zl + zr), -pg * (1.0 - 1e-6))
    rl, ul, pl, cl = _mix(a_l, rsl, unsl, csl, psl, rgl, ungl, cgl, pgl)
    rr, ur, pr, cr = _mix(a_r, rsr, unsr, csr, psr, rgr, ungr, cgr, pgr)
    sl = min(ul - cl, ur - cr)
    sr = max(ul + cl, ur + cr)
    ml = rl * (sl - ul)
    mr = rr * (sr - ur)
    sm = (pr - pl + ul * ml - ur * mr) / (ml - mr)
    pm = pl + ml * (sm - ul)
    pI = pm if relaxed else pIg
    s0, s1, s2, s3, ui = _hllc(rsl, unsl, utsl, psl, rsr, unsr, utsr, psr, gs, ps, a_l, a_r, pI, sm, relaxed, csl,
                               csr, E[0], E[4], E[1], E[5])
    g0, g1, g2, g3, _ = _hllc(rgl, ungl, utgl, pgl, rgr, ungr, utgr, pgr, gg, pg, 1.0 - a_l, 1.0 - a_r, pI, ui,
                              relaxed or abs(a_l - a_r) > AJUMP, cgl, cgr, E[2], E[6], E[3], E[7])
    af = a_l if ui >= 0.0 else a_r
    ag = 1.0 - af
    return af * s0, af * s1, af * s2, af * s3, ag * g0, ag * g1, ag * g2, ag * g3, af, ui, pI


@njit(cache=True, inline="always", error_model="numpy")
def _etot(rho, u, v, p, g, pinf):
    """Total energy density of a stiffened-gas state and its ratio to ρ: (e, e/ρ) with
    e = (p + γπ)/(γ − 1) + ½ρ(u² + v²) (u, v in either order: the sum is the same bits)."""
    e = (p + g * pinf) / (g - 1.0) + 0.5 * rho * (u * u + v * v)
    return e, e / rho


@njit(cache=True, inline="always", error_model="numpy")
def _minmod(a, b):
    m = a if abs(a) < abs(b) else b
    return m if a * b > 0.0 else 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _rec(Wp, q, jl, il, jr, ir, jm, im, jp, ip):
    """MUSCL-minmod face values of component q: (cell L, cell R, face L, face R)."""
    a0 = Wp[q, jl, il]
    a1 = Wp[q, jr, ir]
    d0 = _minmod(a0 - Wp[q, jm, im], a1 - a0)
    d1 = _minmod(a1 - a0, Wp[q, jp, ip] - a1)
    return a0, a1, a0 + 0.5 * d0, a1 - 0.5 * d1


@njit(cache=True, inline="always", error_model="numpy")
def _face1(Wp, jl, il, jr, ir, ni, ti, havec, gs, ps, gg, pg, relaxed):
    """First-order face between cells (jl, il) and (jr, ir); sound speeds from Wp[9], Wp[10]
    (``havec``) or computed (the same expression)."""
    if havec:
        csl = Wp[9, jl, il]
        csr = Wp[9, jr, ir]
        cgl = Wp[10, jl, il]
        cgr = Wp[10, jr, ir]
        E = (Wp[11, jl, il], Wp[13, jl, il], Wp[12, jl, il], Wp[14, jl, il],
             Wp[11, jr, ir], Wp[13, jr, ir], Wp[12, jr, ir], Wp[14, jr, ir])
    else:
        csl = math.sqrt(gs * (Wp[4, jl, il] + ps) / Wp[1, jl, il])
        csr = math.sqrt(gs * (Wp[4, jr, ir] + ps) / Wp[1, jr, ir])
        cgl = math.sqrt(gg * (Wp[8, jl, il] + pg) / Wp[5, jl, il])
        cgr = math.sqrt(gg * (Wp[8, jr, ir] + pg) / Wp[5, jr, ir])
        e1, e2 = _etot(Wp[1, jl, il], Wp[2, jl, il], Wp[3, jl, il], Wp[4, jl, il], gs, ps)
        e3, e4 = _etot(Wp[5, jl, il], Wp[6, jl, il], Wp[7, jl, il], Wp[8, jl, il], gg, pg)
        e5, e6 = _etot(Wp[1, jr, ir], Wp[2, jr, ir], Wp[3, jr, ir], Wp[4, jr, ir], gs, ps)
        e7, e8 = _etot(Wp[5, jr, ir], Wp[6, jr, ir], Wp[7, jr, ir], Wp[8, jr, ir], gg, pg)
        E = (e1, e2, e3, e4, e5, e6, e7, e8)
    return _flux(Wp[0, jl, il], Wp[1, jl, il], Wp[ni, jl, il], Wp[ti, jl, il], Wp[4, jl, il],
                 Wp[5, jl, il], Wp[ni + 4, jl, il], Wp[ti + 4, jl, il], Wp[8, jl, il], csl, cgl,
                 Wp[0, jr, ir], Wp[1, jr, ir], Wp[ni, jr, ir], Wp[ti, jr, ir], Wp[4, jr, ir],
                 Wp[5, jr, ir], Wp[ni + 4, jr, ir], Wp[ti + 4, jr, ir], Wp[8, jr, ir], csr, cgr, gs, ps, gg, pg, E,
                 relaxed)


@njit(cache=True, inline="always", error_model="numpy")
def _thinc(am, a0, ap):
    """THINC face values (right, left) of α in a cell (continuum.bn.reference.thinc)."""
    lo = min(am, ap)
    d = abs(ap - am)
    th = 1.0 if ap >= am else -1.0
    mono = (ap - a0) * (a0 - am) > 0.0
    c = (a0 - lo) / (d if mono else 1.0) if mono else 0.5
    A = (math.exp(th * THINC_BETA * (2.0 * c - 1.0)) / THINC_CB - 1.0) / THINC_TB
    right = lo + 0.5 * d * (1.0 + th * (THINC_TB + A) / (1.0 + A * THINC_TB))
    left = lo + 0.5 * d * (1.0 + th * A)
    return (right if mono else a0), (left if mono else a0)


@njit(cache=True, inline="always", error_model="numpy")
def _face2(Wp, jl, il, jr, ir, jm, im, jp, ip, ni, ti, gs, ps, gg, pg, relaxed, usethinc):
    """MUSCL face between (jl, il) and (jr, ir); (jm, im) before the left cell, (jp, ip) after
    the right one. A face whose reconstructed states leave the admissible set, or across which
    α jumps (|Δα| > AJUMP), is first order; with ``usethinc`` the α of such a jump face is the
    THINC value (continuum.bn.reference._faces). The row kernels call it with ``usethinc`` False
    for every face (a loop LLVM vectorizes: no exp) and again with True for the few jump faces."""
    c0, d0, l0, r0 = _rec(Wp, 0, jl, il, jr, ir, jm, im, jp, ip)
    c1, d1, l1, r1 = _rec(Wp, 1, jl, il, jr, ir, jm, im, jp, ip)
    cn, dn, ln, rn = _rec(Wp, ni, jl, il, jr, ir, jm, im, jp, ip)
    ct, dt, lt, rt = _rec(Wp, ti, jl, il, jr, ir, jm, im, jp, ip)
    c4, d4, l4, r4 = _rec(Wp, 4, jl, il, jr, ir, jm, im, jp, ip)
    c5, d5, l5, r5 = _rec(Wp, 5, jl, il, jr, ir, jm, im, jp, ip)
    cgn, dgn, lgn, rgn = _rec(Wp, ni + 4, jl, il, jr, ir, jm, im, jp, ip)
    cgt, dgt, lgt, rgt = _rec(Wp, ti + 4, jl, il, jr, ir, jm, im, jp, ip)
    c8, d8, l8, r8 = _rec(Wp, 8, jl, il, jr, ir, jm, im, jp, ip)
    bad = ((abs(d0 - c0) > AJUMP) | (l0 <= 0.0) | (l0 >= 1.0) | (r0 <= 0.0) | (r0 >= 1.0)
           | (l1 <= 0.0) | (r1 <= 0.0) | (l5 <= 0.0) | (r5 <= 0.0)
           | (l4 + ps <= 0.0) | (r4 + ps <= 0.0) | (l8 + pg <= 0.0) | (r8 + pg <= 0.0))
    l0 = c0 if bad else l0
    l1 = c1 if bad else l1
    ln = cn if bad else ln
    lt = ct if bad else lt
    l4 = c4 if bad else l4
    l5 = c5 if bad else l5
    lgn = cgn if bad else lgn
    lgt = cgt if bad else lgt
    l8 = c8 if bad else l8
    r0 = d0 if bad else r0
    r1 = d1 if bad else r1
    rn = dn if bad else rn
    rt = dt if bad else rt
    r4 = d4 if bad else r4
    r5 = d5 if bad else r5
    rgn = dgn if bad else rgn
    rgt = dgt if bad else rgt
    r8 = d8 if bad else r8
    if usethinc:
        jump = abs(d0 - c0) > AJUMP     # a material interface: α from THINC, the phase states first order
        tr, _ = _thinc(Wp[0, jm, im], c0, d0)
        _, tl = _thinc(c0, d0, Wp[0, jp, ip])
        l0 = tr if jump else l0
        r0 = tl if jump else r0
    csl = math.sqrt(gs * (l4 + ps) / l1)
    csr = math.sqrt(gs * (r4 + ps) / r1)
    cgl = math.sqrt(gg * (l8 + pg) / l5)
    cgr = math.sqrt(gg * (r8 + pg) / r5)
    e1, e2 = _etot(l1, ln, lt, l4, gs, ps)
    e3, e4 = _etot(l5, lgn, lgt, l8, gg, pg)
    e5, e6 = _etot(r1, rn, rt, r4, gs, ps)
    e7, e8 = _etot(r5, rgn, rgt, r8, gg, pg)
    return _flux(l0, l1, ln, lt, l4, l5, lgn, lgt, l8, csl, cgl,
                 r0, r1, rn, rt, r4, r5, rgn, rgt, r8, csr, cgr, gs, ps, gg, pg, (e1, e2, e3, e4, e5, e6, e7, e8),
                 relaxed)


def _rfaces_py(Wp, jj, order, havec, relaxed, gs, ps, gg, pg, F):
    """Faces f = 0..nr of padded row jj (between cells f+1 and f+2) into F (11, nr+1)."""
    n = F.shape[1]
    if order >= 2:
        for f in range(n):
            o = _face2(Wp, jj, f + 1, jj, f + 2, jj, f, jj, f + 3, 2, 3, gs, ps, gg, pg, relaxed, False)
            for q in range(11):
                F[q, f] = o[q]
        for f in range(n):
            if abs(Wp[0, jj, f + 2] - Wp[0, jj, f + 1]) > AJUMP:
                o = _face2(Wp, jj, f + 1, jj, f + 2, jj, f, jj, f + 3, 2, 3, gs, ps, gg, pg, relaxed, True)
                for q in range(11):
                    F[q, f] = o[q]
    elif havec:
        for f in range(n):
            o = _face1(Wp, jj, f + 1, jj, f + 2, 2, 3, True, gs, ps, gg, pg, relaxed)
            for q in range(11):
                F[q, f] = o[q]
    else:
        for f in range(n):
            o = _face1(Wp, jj, f + 1, jj, f + 2, 2, 3, False, gs, ps, gg, pg, relaxed)
            for q in range(11):
                F[q, f] = o[q]


def _zfaces_py(Wp, fz, order, havec, relaxed, gs, ps, gg, pg, F):
    """z faces fz (between padded rows fz+1 and fz+2, i.e. interior rows fz−1 and fz) into F (11, nr)."""
    n = F.shape[1]
    j0 = fz + 1
    if order >= 2:
        for i in range(n):
            ii = i + NG
            o = _face2(Wp, j0, ii, j0 + 1, ii, j0 - 1, ii, j0 + 2, ii, 3, 2, gs, ps, gg, pg, relaxed, False)
            for q in range(11):
                F[q, i] = o[q]
        for i in range(n):
            ii = i + NG
            if abs(Wp[0, j0 + 1, ii] - Wp[0, j0, ii]) > AJUMP:
                o = _face2(Wp, j0, ii, j0 + 1, ii, j0 - 1, ii, j0 + 2, ii, 3, 2, gs, ps, gg, pg, relaxed, True)
                for q in range(11):
                    F[q, i] = o[q]
    elif havec:
        for i in range(n):
            ii = i + NG
            o = _face1(Wp, j0, ii, j0 + 1, ii, 3, 2, True, gs, ps, gg, pg, relaxed)
            for q in range(11):
                F[q, i] = o[q]
    else:
        for i in range(n):
            ii = i + NG
            o = _face1(Wp, j0, ii, j0 + 1, ii, 3, 2, False, gs, ps, gg, pg, relaxed)
            for q in range(11):
                F[q, i] = o[q]


def _divrow_py(Wp, jj, Fr, Fzl, Fzh, dr, dz, rc, rf, axisym, D):
    """dU/dt of the cells of padded row jj from their faces (r: Fr, z: Fzl below, Fzh above)
    into D (9, nr): flux divergence (axisymmetric: face radii), nozzling terms with the face
    α*, u_I, p_I, hoop source. Face fluxes are stored (mass, normal, tangential, energy) per phase."""
    n = D.shape[1]
    for i in range(n):
        ii = i + NG
        a = Wp[0, jj, ii]
        wp_ = rf[i + 1] if axisym else 1.0
        wm_ = rf[i] if axisym else 1.0
        wc = rc[i] if axisym else 1.0
        d1 = -(wp_ * Fr[0, i + 1] - wm_ * Fr[0, i]) / (wc * dr) - (Fzh[0, i] - Fzl[0, i]) / dz
        d2 = -(wp_ * Fr[1, i + 1] - wm_ * Fr[1, i]) / (wc * dr) - (Fzh[2, i] - Fzl[2, i]) / dz
        d3 = -(wp_ * Fr[2, i + 1] - wm_ * Fr[2, i]) / (wc * dr) - (Fzh[1, i] - Fzl[1, i]) / dz
        d4 = -(wp_ * Fr[3, i + 1] - wm_ * Fr[3, i]) / (wc * dr) - (Fzh[3, i] - Fzl[3, i]) / dz
        d5 = -(wp_ * Fr[4, i + 1] - wm_ * Fr[4, i]) / (wc * dr) - (Fzh[4, i] - Fzl[4, i]) / dz
        d6 = -(wp_ * Fr[5, i + 1] - wm_ * Fr[5, i]) / (wc * dr) - (Fzh[6, i] - Fzl[6, i]) / dz
        d7 = -(wp_ * Fr[6, i + 1] - wm_ * Fr[6, i]) / (wc * dr) - (Fzh[5, i] - Fzl[5, i]) / dz
        d8 = -(wp_ * Fr[7, i + 1] - wm_ * Fr[7, i]) / (wc * dr) - (Fzh[7, i] - Fzl[7, i]) / dz
        afp = Fr[8, i + 1]
        afm = Fr[8, i]
        uip = Fr[9, i + 1]
        uim = Fr[9, i]
        pip = Fr[10, i + 1]
        pim = Fr[10, i]
        d0 = -(uip * (afp - a) + uim * (a - afm)) / dr
        noz = (wp_ * pip * (afp - a) + wm_ * pim * (a - afm)) / (wc * dr)
        nze = (wp_ * pip * uip * (afp - a) + wm_ * pim * uim * (a - afm)) / (wc * dr)
        d2 += noz
        d6 -= noz
        d4 += nze
        d8 -= nze
        h2 = d2 + a * Wp[4, jj, ii] / wc
        h6 = d6 + (1.0 - a) * Wp[8, jj, ii] / wc
        d2 = h2 if axisym else d2
        d6 = h6 if axisym else d6
        afp = Fzh[8, i]
        afm = Fzl[8, i]
        uip = Fzh[9, i]
        uim = Fzl[9, i]
        pip = Fzh[10, i]
        pim = Fzl[10, i]
        d0 -= (uip * (afp - a) + uim * (a - afm)) / dz
        noz = (pip * (afp - a) + pim * (a - afm)) / dz
        nze = (pip * uip * (afp - a) + pim * uim * (a - afm)) / dz
        d3 += noz
        d7 -= noz
        d4 += nze
        d8 -= nze
        D[0, i] = d0
        D[1, i] = d1
        D[2, i] = d2
        D[3, i] = d3
        D[4, i] = d4
        D[5, i] = d5
        D[6, i] = d6
        D[7, i] = d7
        D[8, i] = d8


_A3 = "float64[:, :, ::1]"
_A2 = "float64[:, ::1]"
_A1 = "float64[::1]"
_llvm.set_option("", f"-vectorize-memory-check-threshold={_ALIAS_CHECKS}")
try:
    _rfaces = njit(f"void({_A3}, int64, int64, boolean, boolean, float64, float64, float64, float64, {_A2})",
                   cache=True, error_model="numpy")(_rfaces_py)
    _zfaces = njit(f"void({_A3}, int64, int64, boolean, boolean, float64, float64, float64, float64, {_A2})",
                   cache=True, error_model="numpy")(_zfaces_py)
    _divrow = njit(f"void({_A3}, int64, {_A2}, {_A2}, {_A2}, float64, float64, {_A1}, {_A1}, boolean, {_A2})",
                   cache=True, error_model="numpy")(_divrow_py)
finally:
    _llvm.set_option("", f"-vectorize-memory-check-threshold={_ALIAS_CHECKS_DEFAULT}")


@njit(cache=True, error_model="numpy")
def _row_rhs(Wp, j, dr, dz, rc, rf, axisym, order, havec, relaxed, gs, ps, gg, pg, Fr, Fzl, Fzh, D):
    """dU/dt of interior row j into D; Fzl must hold the row's lower z faces, its upper ones
    are left in Fzh (the next row's lower faces)."""
    _rfaces(Wp, j + NG, order, havec, relaxed, gs, ps, gg, pg, Fr)
    _zfaces(Wp, j + 1, order, havec, relaxed, gs, ps, gg, pg, Fzh)
    _divrow(Wp, j + NG, Fr, Fzl, Fzh, dr, dz, rc, rf, axisym, D)


@njit(cache=True, error_model="numpy")
def _rhs(Wp, dr, dz, rc, rf, axisym, order, gs, ps, gg, pg, relaxed):
    nz = Wp.shape[1] - 2 * NG
    nr = Wp.shape[2] - 2 * NG
    havec = Wp.shape[0] >= NW
    dU = np.empty((9, nz, nr))
    Fr = np.empty((11, nr + 1))
    Fzl = np.empty((11, nr))
    Fzh = np.empty((11, nr))
    D = np.empty((9, nr))
    _zfaces(Wp, 0, order, havec, relaxed, gs, ps, gg, pg, Fzl)
    for j in range(nz):
        _row_rhs(Wp, j, dr, dz, rc, rf, axisym, order, havec, relaxed, gs, ps, gg, pg, Fr, Fzl, Fzh, D)
        for q in range(9):
            for i in range(nr):
                dU[q, j, i] = D[q, i]
        Fzl, Fzh = Fzh, Fzl
    return dU


def rhs(Wp, dr, dz, rc, rf, axisym, order, gs, ps, gg, pg, relaxed=True):
    return _rhs(np.ascontiguousarray(Wp, dtype=float), float(dr), float(dz), np.ascontiguousarray(rc, dtype=float),
                np.ascontiguousarray(rf, dtype=float), bool(axisym), int(order),
                float(gs), float(ps), float(gg), float(pg), bool(relaxed))


# ---------------------------------------------------------------- pointwise kernels
@njit(cache=True, inline="always", error_model="numpy")
def _c2p_cell(U, j, i, gs, ps, gg, pg, amin, rho_floor, W, jw, iw):
    """Positivity + primitives of cell (j, i) of U into W[:, jw, iw]; returns the number of fixes."""
    cnt = 0
    a = min(max(U[0, j, i], amin), 1.0 - amin)
    U[0, j, i] = a
    W[0, jw, iw] = a
    for k in range(2):
        b = 1 + 4 * k
        al = a if k == 0 else 1.0 - a
        g = gs if k == 0 else gg
        pinf = ps if k == 0 else pg
        m = U[b, j, i]
        if m < al * rho_floor:
            m = al * rho_floor
            cnt += 1
        U[b, j, i] = m
        rho = m / al
        ur = U[b + 1, j, i] / m
        uz = U[b + 2, j, i] / m
        rhoe = U[b + 3, j, i] / al - 0.5 * rho * (ur * ur + uz * uz)
        p = (g - 1.0) * rhoe - g * pinf
        pfloor = -pinf * (1.0 - 1e-6) + 1e-9
        if p < pfloor:
            p = pfloor
            cnt += 1
            U[b + 3, j, i] = al * ((p + g * pinf) / (g - 1.0) + 0.5 * rho * (ur * ur + uz * uz))
        W[b, jw, iw] = rho
        W[b + 1, jw, iw] = ur
        W[b + 2, jw, iw] = uz
        W[b + 3, jw, iw] = p
    return cnt


@njit(cache=True, error_model="numpy")
def _cons_to_prim(U, gs, ps, gg, pg, amin, rho_floor, W):
    nz, nr = U.shape[1], U.shape[2]
    cnt = 0
    for j in range(nz):
        for i in range(nr):
            cnt += _c2p_cell(U, j, i, gs, ps, gg, pg, amin, rho_floor, W, j, i)
    return cnt


def cons_to_prim(U, gs, ps, gg, pg, amin, rho_floor):
    W = np.empty_like(U)
    n = _cons_to_prim(U, float(gs), float(ps), float(gg), float(pg), float(amin), float(rho_floor), W)
    return W, int(n)


@njit(cache=True, inline="always", error_model="numpy")
def _store_relaxed(U, j, i, a, m2, m3, e4, m6, m7, e8, nf, t, tfail):
    """Write a relaxed cell's values back (the phase densities U[1], U[5] do not change); a cell
    that failed now gets its failure time. Returns 1 if it failed now."""
    U[0, j, i] = a
    U[2, j, i] = m2
    U[3, j, i] = m3
    U[4, j, i] = e4
    U[6, j, i] = m6
    U[7, j, i] = m7
    U[8, j, i] = e8
    if nf:
        tfail[j, i] = t
        return 1
    return 0


@njit(cache=True, inline="always", error_model="numpy")
def _relax_cell(U, j, i, gs, ps, gg, pg, avoid, sigma, t, tfail, emax, amin):
    """Velocity + pressure relaxation of cell (j, i) in place (``_relax_vals`` on its values);
    returns 1 if it failed now (and sets its failure time)."""
    a, m2, m3, e4, m6, m7, e8, nf = _relax_vals(
        U[0, j, i], U[1, j, i], U[2, j, i], U[3, j, i], U[4, j, i], U[5, j, i], U[6, j, i], U[7, j, i],
        U[8, j, i], gs, ps, gg, pg, avoid, sigma, tfail[j, i], emax, amin)
    return _store_relaxed(U, j, i, a, m2, m3, e4, m6, m7, e8, nf, t, tfail)


@njit(cache=True, error_model="numpy")
def _relax(U, gs, ps, gg, pg, avoid, sigma, t, tfail, emax, amin):
    nz, nr = U.shape[1], U.shape[2]
    cnt = 0
    for j in range(nz):
        for i in range(nr):
            cnt += _relax_cell(U, j, i, gs, ps, gg, pg, avoid, sigma, t, tfail, emax, amin)
    return cnt


def relax(U, gs, ps, gg, pg, avoid, sigma, t, tfail, emax=np.inf, amin=0.0):
    return int(_relax(U, float(gs), float(ps), float(gg), float(pg), float(avoid), float(sigma), float(t), tfail,
                      float(emax), float(amin)))


@njit(cache=True, error_model="numpy")
def _floor_mass(U, amin, rho_floor):
    nz, nr = U.shape[1], U.shape[2]
    cnt = 0
    for j in range(nz):
        for i in range(nr):
            a = min(max(U[0, j, i], amin), 1.0 - amin)
            U[0, j, i] = a
            for b in (1, 5):
                al = a if b == 1 else 1.0 - a
                if U[b, j, i] < al * rho_floor:
                    U[b, j, i] = al * rho_floor
                    cnt += 1
    return cnt


def floor_mass(U, amin, rho_floor):
    return int(_floor_mass(U, float(amin), float(rho_floor)))


@njit(cache=True, error_model="numpy")
def _relax_velocity(U):
    for j in range(U.shape[1]):
        for i in range(U.shape[2]):
            (U[2, j, i], U[3, j, i], U[4, j, i], U[6, j, i], U[7, j, i], U[8, j, i]) = _vrelax_vals(
                U[1, j, i], U[2, j, i], U[3, j, i], U[4, j, i], U[5, j, i], U[6, j, i], U[7, j, i], U[8, j, i])


def relax_velocity(U):
    _relax_velocity(U)


@njit(cache=True, error_model="numpy")
def _relax_pressure(U, gs, ps, gg, pg, avoid, sigma, t, tfail, emax, amin):
    cnt = 0
    for j in range(U.shape[1]):
        for i in range(U.shape[2]):
            a, m2, m3, e4, m6, m7, e8, nf = _prelax_vals(
                U[0, j, i], U[1, j, i], U[2, j, i], U[3, j, i], U[4, j, i], U[5, j, i], U[6, j, i], U[7, j, i],
                U[8, j, i], gs, ps, gg, pg, avoid, sigma, tfail[j, i], emax, amin)
            cnt += _store_relaxed(U, j, i, a, m2, m3, e4, m6, m7, e8, nf, t, tfail)
    return cnt


def relax_pressure(U, gs, ps, gg, pg, avoid, sigma, t, tfail, emax=np.inf, amin=0.0):
    return int(_relax_pressure(U, float(gs), float(ps), float(gg), float(pg), float(avoid), float(sigma), float(t),
                               tfail, float(emax), float(amin)))


@njit(cache=True, inline="always", error_model="numpy")
def _rate_cell(W, j, i, dr, dz, gs, ps, gg, pg):
    """CFL rate of one cell (continuum.bn.reference.max_speed) and its two sound speeds."""
    cs = math.sqrt(gs * (W[4, j, i] + ps) / W[1, j, i])
    cg = math.sqrt(gg * (W[8, j, i] + pg) / W[5, j, i])
    rs = (abs(W[2, j, i]) + cs) / dr + (abs(W[3, j, i]) + cs) / dz
    rg = (abs(W[6, j, i]) + cg) / dr + (abs(W[7, j, i]) + cg) / dz
    b = 0.0
    if W[0, j, i] > ATRACE:
        b = max(b, rs)
    if 1.0 - W[0, j, i] > ATRACE:
        b = max(b, rg)
    return b, cs, cg


@njit(cache=True, error_model="numpy")
def _max_speed(W, dr, dz, gs, ps, gg, pg):
    nz, nr = W.shape[1], W.shape[2]
    b = 0.0
    for j in range(nz):
        for i in range(nr):
            r, _, _ = _rate_cell(W, j, i, dr, dz, gs, ps, gg, pg)
            b = max(b, r)
    return b


def max_speed(W, dr, dz, gs, ps, gg, pg):
    return float(_max_speed(W, float(dr), float(dz), float(gs), float(ps), float(gg), float(pg)))


# ---------------------------------------------------------------- fused stage (solver path)
@njit(cache=True, inline="always", error_model="numpy")
def _post_cell(U, j, i, gs, ps, gg, pg, amin, rho_floor, dr, dz, avoid, Wo):
    """Primitives of the final state of cell (j, i) into the padded Wo (with c_s, c_g);
    returns (fixes, CFL rate, intact-solid pressure or +inf)."""
    jw = j + NG
    iw = i + NG
    nfix = _c2p_cell(U, j, i, gs, ps, gg, pg, amin, rho_floor, Wo, jw, iw)
    rate, cs, cg = _rate_cell(Wo, jw, iw, dr, dz, gs, ps, gg, pg)
    Wo[9, jw, iw] = cs
    Wo[10, jw, iw] = cg
    Wo[11, jw, iw], Wo[13, jw, iw] = _etot(Wo[1, jw, iw], Wo[2, jw, iw], Wo[3, jw, iw], Wo[4, jw, iw], gs, ps)
    Wo[12, jw, iw], Wo[14, jw, iw] = _etot(Wo[5, jw, iw], Wo[6, jw, iw], Wo[7, jw, iw], Wo[8, jw, iw], gg, pg)
    pm = Wo[4, jw, iw] if Wo[0, jw, iw] > 1.0 - avoid else np.inf
    return nfix, rate, pm


@njit(cache=True, inline="always", error_model="numpy")
def _fill_ghosts_axis(V, kind_lo, kind_hi, n, o_lo, o_hi, qa, qb):
    """Ghosts along the last axis of V (nq, other, n+4) for the cross-lines o_lo..o_hi-1:
    reflection (axis, wall: normal-velocity components qa, qb change sign), zero gradient
    (outflow) or periodic copy."""
    nq = V.shape[0]
    for side in range(2):
        kind = kind_lo if side == 0 else kind_hi
        for k in range(2):
            if side == 0:
                gi = 1 - k
                si = NG + k
                so = NG
                sp = gi + n
            else:
                gi = n + NG + k
                si = n + NG - 1 - k
                so = n + NG - 1
                sp = gi - n
            src = si if kind <= 1 else (so if kind == 2 else sp)
            for q in range(nq):
                sgn = -1.0 if (kind <= 1 and (q == qa or q == qb)) else 1.0
                for o in range(o_lo, o_hi):
                    V[q, o, gi] = sgn * V[q, o, src]


@njit(cache=True, error_model="numpy")
def _fill_ghosts(P, kinds):
    """Ghost cells of the padded array P (nq, nz+4, nr+4) as continuum.bn.solver.pad
    (kinds: BC_CODE of r_lo, r_hi, z_lo, z_hi): r sides on the interior rows first, then the
    z sides on every column (corners included)."""
    nz = P.shape[1] - 2 * NG
    nr = P.shape[2] - 2 * NG
    _fill_ghosts_axis(P, kinds[0], kinds[1], nr, NG, nz + NG, 2, 6)
    _fill_ghosts_axis(P.transpose(0, 2, 1), kinds[2], kinds[3], nz, 0, nr + 2 * NG, 3, 7)


@njit(cache=True, error_model="numpy")
def _prim_pad(U, gs, ps, gg, pg, amin, rho_floor, dr, dz, avoid, kinds, Wo):
    """Primitives of U into the padded buffer Wo (+ ghosts); returns (fixes, rate, p_min)."""
    nz, nr = U.shape[1], U.shape[2]
    nfix = 0
    rate = 0.0
    pmin = np.inf
    for j in range(nz):
        for i in range(nr):
            n, r, pm = _post_cell(U, j, i, gs, ps, gg, pg, amin, rho_floor, dr, dz, avoid, Wo)
            nfix += n
            rate = max(rate, r)
            pmin = min(pmin, pm)
    _fill_ghosts(Wo, kinds)
    return nfix, rate, pmin


@njit(cache=True, error_model="numpy")
def _stage(Wp, dr, dz, rc, rf, axisym, order, gs, ps, gg, pg, kind, dt, U0, U1, Uo, volr,
           dorelax, avoid, sigma, t, tfail, emax, amin, rho_floor, kinds, Wo, nb, tol):
    """One RK stage: Uo = combination(U0, U1 + dt·L(Wp)) (kind 0: U1 + dt·L; 1: ½U0 + ½(·);
    2: ¾U0 + ¼(·); 3: U0/3 + ⅔(·)), then positivity, relaxation and the primitives of Uo into Wo.

    ``nb``: the lowest nb rows of U0, U1 (and tfail) are identical to row 0 (a z-invariant block
    above a zero-gradient z_lo boundary; 0 or 1: none). Such a row has the same neighbours and
    the same metric as row 0, so its update *is* row 0's: rows 1 … nb − order − 1 are copied
    from row 0 instead of computed, and the z face below the first computed row is row 0's upper
    face. The computed rows up to nb − 1 are compared with row 0 after the update: those within
    ``tol`` (relative to row 0's scale of each variable) stay in the block (they take row 0's
    values), the block ends below the first one that differs.
    Returns (fixes of the stage fix, new failures, energy removed, fixes of the new primitives,
    CFL rate, min intact-solid pressure, finiteness probe: 0 if every value of Uo is finite,
    the new nb)."""
    nz = Wp.shape[1] - 2 * NG
    nr = Wp.shape[2] - 2 * NG
    havec = Wp.shape[0] >= NW
    Fr = np.empty((11, nr + 1))
    Fzl = np.empty((11, nr))
    Fzh = np.empty((11, nr))
    D = np.empty((9, nr))
    R = np.empty((4, nr))
    nfix1 = 0
    nfail = 0
    nfix2 = 0
    erem = 0.0
    rate = 0.0
    pmin = np.inf
    fin = 0.0
    # first computed row above the block (its lower face is a block face: rows j0 - order ...
    # j0 + order - 1 are block rows); with no usable block every row is computed
    j0 = nb - order if nb - order >= 2 else 1
    _zfaces(Wp, 0, order, havec, dorelax, gs, ps, gg, pg, Fzl)
    j = 0
    while j < nz:
        _row_rhs(Wp, j, dr, dz, rc, rf, axisym, order, havec, dorelax, gs, ps, gg, pg, Fr, Fzl, Fzh, D)
        n1, nf, n2 = _update_row(j, kind, dt, U0, U1, D, volr, dorelax, gs, ps, gg, pg, avoid, sigma, t, tfail,
                                 emax, amin, rho_floor, dr, dz, Uo, Wo, R)
        m = j0 if j == 0 else 1          # row 0 stands for itself and the copied rows 1 … j0 − 1
        nfix1 += m * n1
        nfail += m * nf
        nfix2 += m * n2
        for i in range(nr):
            erem += m * R[0, i]
            rate = max(rate, R[1, i])
            pmin = min(pmin, R[2, i])
            fin += R[3, i]
        if j == 0 and j0 > 1:
            _copy_row0(Uo, Wo, tfail, 1, j0)
            j = j0                       # Fzl now holds row 0's upper face = the face below row j0
        else:
            j += 1
        Fzl, Fzh = Fzh, Fzl
    nb_new = 0
    if j0 > 1:
        nb_new = j0
        while nb_new < nb and _row_close(Uo, tfail, nb_new, tol):
            nb_new += 1
        _copy_row0(Uo, Wo, tfail, j0, nb_new)   # the block is exactly uniform again
    _fill_ghosts(Wo, kinds)
    return nfix1, nfail, erem, nfix2, rate, pmin, fin, nb_new


@njit(cache=True, error_model="numpy")
def _copy_row0(Uo, Wo, tfail, ja, jb):
    """Rows ja … jb − 1 of Uo, tfail and the padded Wo := row 0."""
    for q in range(Uo.shape[0]):
        for j in range(ja, jb):
            Uo[q, j, :] = Uo[q, 0, :]
    for q in range(Wo.shape[0]):
        for j in range(ja, jb):
            Wo[q, j + NG, :] = Wo[q, NG, :]
    for j in range(ja, jb):
        tfail[j, :] = tfail[0, :]


@njit(cache=True, error_model="numpy")
def _row_close(U, tfail, j, tol):
    """Row j of U equals row 0 within tol of row 0's mixture scales — volume fraction: 1;
    masses: max (α ρ)_s + (α ρ)_g; energies: max (α E)_s + (α E)_g; momenta: max sqrt(2 ρ E),
    the momentum of a flow carrying all the energy — and has the same failure times. (Mixture,
    not per-phase scales: the trace phase's round-off is relative to what it is a trace of.)"""
    nr = U.shape[2]
    for i in range(nr):
        if tfail[j, i] != tfail[0, i]:
            return False
    sm = 0.0
    se = 0.0
    sp = 0.0
    for i in range(nr):
        m = abs(U[1, 0, i]) + abs(U[5, 0, i])
        e = abs(U[4, 0, i]) + abs(U[8, 0, i])
        sm = max(sm, m)
        se = max(se, e)
        sp = max(sp, math.sqrt(2.0 * m * e))
    for q in range(U.shape[0]):
        s = 1.0 if q == 0 else (sm if (q == 1 or q == 5) else (se if (q == 4 or q == 8) else sp))
        for i in range(nr):
            if not abs(U[q, j, i] - U[q, 0, i]) <= tol * s:
                return False
    return True


# ---------------------------------------------------------------- pointwise stage update (vectorizable)
# The same arithmetic as _c2p_cell / _relax_cell / _rate_cell, written branch-free on scalars
# (every branch computed, then selected) so that the loop over the cells of a row vectorizes.
# Reductions (counts are integers; sums, max, min go through row buffers) keep the loop free of
# floating-point reductions, which LLVM would not vectorize without reassociation.


@njit(cache=True, inline="always", error_model="numpy")
def _c2p_phase(al, m, mu, mv, E, g, pinf, rho_floor):
    """Positivity + primitives of one phase from (α, αρ, αρu_r, αρu_z, αE):
    returns (αρ, αE, ρ, u_r, u_z, p, fixes) (continuum.bn.reference.cons_to_prim)."""
    low = m < al * rho_floor
    m = al * rho_floor if low else m
    rho = m / al
    ur = mu / m
    uz = mv / m
    rhoe = E / al - 0.5 * rho * (ur * ur + uz * uz)
    p = (g - 1.0) * rhoe - g * pinf
    pfloor = -pinf * (1.0 - 1e-6) + 1e-9
    bad = p < pfloor
    p = pfloor if bad else p
    Ef = al * ((p + g * pinf) / (g - 1.0) + 0.5 * rho * (ur * ur + uz * uz))
    E = Ef if bad else E
    return m, E, rho, ur, uz, p, np.int64(low) + np.int64(bad)


@njit(cache=True, inline="always", error_model="numpy")
def _vrelax_vals(u1, u2, u3, u4, u5, u6, u7, u8):
    """Velocity relaxation of one cell (continuum.bn.reference.relax_velocity); returns
    (αρu_r,s, αρu_z,s, E_s, αρu_r,g, αρu_z,g, E_g)."""
    ms = u1
    mg = u5
    m = ms + mg
    urs = u2 / ms
    uzs = u3 / ms
    urg = u6 / mg
    uzg = u7 / mg
    ur = (u2 + u6) / m
    uz = (u3 + u7) / m
    u4 += ms * (ur * (ur - urs) + uz * (uz - uzs))
    u8 += mg * (ur * (ur - urg) + uz * (uz - uzg))
    return ms * ur, ms * uz, u4, mg * ur, mg * uz, u8


@njit(cache=True, inline="always", error_model="numpy")
def _relax_vals(u0, u1, u2, u3, u4, u5, u6, u7, u8, gs, ps, gg, pg, avoid, sigma, tf, emax, amin):
    """Velocity then pressure relaxation of one cell (_vrelax_vals, _prelax_vals)."""
    u2, u3, u4, u6, u7, u8 = _vrelax_vals(u1, u2, u3, u4, u5, u6, u7, u8)
    return _prelax_vals(u0, u1, u2, u3, u4, u5, u6, u7, u8, gs, ps, gg, pg, avoid, sigma, tf, emax, amin)


@njit(cache=True, inline="always", error_model="numpy")
def _increment(zk, pk, pik, zj, pj, pij):
    """x = p − p_k of the pressure relaxation (continuum.bn.reference._increment)."""
    d = pj - pk
    bk = pk + pik
    qa = zk + zj
    qb = zk * (pk + pij) + zj * bk - zj * d
    qc = -zj * d * bk
    sq = math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))
    pos = qb > 0.0
    return -2.0 * qc / (qb + sq if pos else 1.0) if pos else (sq - qb) / (2.0 * qa)


@njit(cache=True, inline="always", error_model="numpy")
def _prelax_vals(u0, u1, u2, u3, u4, u5, u6, u7, u8, gs, ps, gg, pg, avoid, sigma, tf, emax, amin):
    """Pressure relaxation (and failure test) of one velocity-relaxed cell from its conservative
    values (continuum.bn.reference.relax_pressure); branch-free (every branch computed, one
    selected) so that the row loops vectorize. Returns
    (α, αρu_r,s, αρu_z,s, E_s, αρu_r,g, αρu_z,g, E_g, failed now)."""
    ms = u1
    mg = u5
    ur = u2 / ms
    uz = u3 / ms
    kin_s = 0.5 * ms * (ur * ur + uz * uz)
    kin_g = 0.5 * mg * (ur * ur + uz * uz)
    a = u0
    es = u4 - kin_s
    eg = u8 - kin_g
    egmax = mg * emax if a > ATRACE else np.inf
    eg = egmax if eg > egmax else eg
    p_s = (gs - 1.0) * es / a - gs * ps
    intact = (1.0 - a) < avoid
    unfailed = not np.isfinite(tf)
    newfail = intact & (p_s < -sigma) & unfailed
    hold = intact & unfailed & (p_s < 0.0) & (p_s >= -sigma)   # a failed cell never holds tension again
    # held (intact solid under tension, p_s < 0): no pressure relaxation, both phases keep their energy
    hs = es + kin_s
    hg = eg + kin_g
    # pressure relaxation in increments (continuum.bn.reference.relax)
    ag = 1.0 - a
    p_g = (gg - 1.0) * eg / ag - gg * pg
    zs = a / gs
    zg = ag / gg
    dp = p_g - p_s
    xs = _increment(zs, p_s, ps, zg, p_g, pg)
    xg = _increment(zg, p_g, pg, zs, p_s, ps)
    gb = abs(xs - dp) < abs(xs)
    x_s = xg + dp if gb else xs
    x_g = xg if gb else xs - dp
    p = p_g + xg if gb else p_s + xs
    bps = (p_g + ps) + xg if gb else (p_s + ps) + xs
    bpg = (p_g + pg) + xg if gb else (p_s + pg) + xs
    da_s = -a * x_s / (gs * bps)
    da_g = ag * x_g / (gg * bpg)
    da = da_s if bps >= bpg else da_g
    a_new = min(max(a + da, 0.0), 1.0)
    es_new = es - p * (a_new - a)
    eg_new = eg + p * (a_new - a)
    iso = eg_new > egmax
    qA = (gs - 1.0) * es
    qB = gs * ps - gg * pg
    qC = (gg - 1.0) * egmax
    S = qA + qB + qC
    a_iso = 2.0 * qA / (S + math.sqrt(max(S * S - 4.0 * qA * qB, 0.0)))
    a_new = a_iso if iso else a_new
    es_new = es if iso else es_new
    eg_new = egmax if iso else eg_new
    a_new = min(max(a_new, amin), 1.0 - amin)
    u0 = a if hold else a_new
    u4 = hs if hold else es_new + kin_s
    u8 = hg if hold else eg_new + kin_g
    return u0, u2, u3, u4, u6, u7, u8, newfail


def _update_row_py(j, kind, dt, U0, U1, D, volr, dorelax, gs, ps, gg, pg, avoid, sigma, t, tfail, emax,
                   amin, rho_floor, dr, dz, Uo, Wo, R):
    """Cells of interior row j: RK combination of U0, U1 + dt·D into Uo, positivity, relaxation
    and failure, the new primitives (+ sound speeds) into the padded Wo; per cell into R (4, nr):
    energy removed, CFL rate, intact-solid pressure (or inf), finiteness probe. Returns
    (fixes of the stage fix, new failures, fixes of the new primitives)."""
    n = D.shape[1]
    c23 = 2.0 / 3.0
    nfix1 = 0
    nfix2 = 0
    nfail = 0
    jw = j + NG
    # the RK combination first, one simple loop per kind (only the last RK3 stage divides by 3)
    if kind == 0:
        for q in range(9):
            for i in range(n):
                Uo[q, j, i] = U1[q, j, i] + dt * D[q, i]
    elif kind == 1:
        for q in range(9):
            for i in range(n):
                Uo[q, j, i] = 0.5 * U0[q, j, i] + 0.5 * (U1[q, j, i] + dt * D[q, i])
    elif kind == 2:
        for q in range(9):
            for i in range(n):
                Uo[q, j, i] = 0.75 * U0[q, j, i] + 0.25 * (U1[q, j, i] + dt * D[q, i])
    else:
        for q in range(9):
            for i in range(n):
                Uo[q, j, i] = U0[q, j, i] / 3.0 + c23 * (U1[q, j, i] + dt * D[q, i])
    for i in range(n):
        v0 = Uo[0, j, i]
        v1 = Uo[1, j, i]
        v2 = Uo[2, j, i]
        v3 = Uo[3, j, i]
        v4 = Uo[4, j, i]
        v5 = Uo[5, j, i]
        v6 = Uo[6, j, i]
        v7 = Uo[7, j, i]
        v8 = Uo[8, j, i]
        e0 = (v4 + v8) * volr[i]
        # stage fix (as floor_mass -> relax_velocity -> cons_to_prim -> relax_pressure when relaxing,
        # else cons_to_prim): α and mass floors, velocity relaxation, pressure floor, pressure relaxation
        a = min(max(v0, amin), 1.0 - amin)
        v0 = a
        lo1 = v1 < a * rho_floor
        lo5 = v5 < (1.0 - a) * rho_floor
        w1 = a * rho_floor if lo1 else v1
        w5 = (1.0 - a) * rho_floor if lo5 else v5
        y2, y3, y4, y6, y7, y8 = _vrelax_vals(w1, v2, v3, v4, w5, v6, v7, v8)
        v1 = w1 if dorelax else v1
        v5 = w5 if dorelax else v5
        v2 = y2 if dorelax else v2
        v3 = y3 if dorelax else v3
        v4 = y4 if dorelax else v4
        v6 = y6 if dorelax else v6
        v7 = y7 if dorelax else v7
        v8 = y8 if dorelax else v8
        nfix1 += (np.int64(lo1) + np.int64(lo5)) if dorelax else np.int64(0)
        v1, v4, _, _, _, _, f1 = _c2p_phase(a, v1, v2, v3, v4, gs, ps, rho_floor)
        v5, v8, _, _, _, _, f2 = _c2p_phase(1.0 - a, v5, v6, v7, v8, gg, pg, rho_floor)
        nfix1 += f1 + f2
        tf = tfail[j, i]
        x0, x2, x3, x4, x6, x7, x8, nf = _prelax_vals(v0, v1, v2, v3, v4, v5, v6, v7, v8, gs, ps, gg, pg, avoid,
                                                      sigma, tf, emax, amin)
        nf = nf & dorelax
        v0 = x0 if dorelax else v0
        v2 = x2 if dorelax else v2
        v3 = x3 if dorelax else v3
        v4 = x4 if dorelax else v4
        v6 = x6 if dorelax else v6
        v7 = x7 if dorelax else v7
        v8 = x8 if dorelax else v8
        tfail[j, i] = t if nf else tf
        nfail += np.int64(nf)
        R[0, i] = e0 - (v4 + v8) * volr[i]
        R[3, i] = (v0 * 0.0 + v1 * 0.0 + v2 * 0.0 + v3 * 0.0 + v4 * 0.0 + v5 * 0.0 + v6 * 0.0 + v7 * 0.0
                   + v8 * 0.0)   # NaN iff a value of the new state is not finite
        # primitives of the new state (as cons_to_prim) and the CFL rate (as max_speed)
        a = min(max(v0, amin), 1.0 - amin)
        v0 = a
        v1, v4, rs_, urs, uzs, p_s, f1 = _c2p_phase(a, v1, v2, v3, v4, gs, ps, rho_floor)
        v5, v8, rg_, urg, uzg, p_g, f2 = _c2p_phase(1.0 - a, v5, v6, v7, v8, gg, pg, rho_floor)
        nfix2 += f1 + f2
        Uo[0, j, i] = v0
        Uo[1, j, i] = v1
        Uo[2, j, i] = v2
        Uo[3, j, i] = v3
        Uo[4, j, i] = v4
        Uo[5, j, i] = v5
        Uo[6, j, i] = v6
        Uo[7, j, i] = v7
        Uo[8, j, i] = v8
        iw = i + NG
        Wo[0, jw, iw] = a
        Wo[1, jw, iw] = rs_
        Wo[2, jw, iw] = urs
        Wo[3, jw, iw] = uzs
        Wo[4, jw, iw] = p_s
        Wo[5, jw, iw] = rg_
        Wo[6, jw, iw] = urg
        Wo[7, jw, iw] = uzg
        Wo[8, jw, iw] = p_g
        cs = math.sqrt(gs * (p_s + ps) / rs_)
        cg = math.sqrt(gg * (p_g + pg) / rg_)
        Wo[9, jw, iw] = cs
        Wo[10, jw, iw] = cg
        es_, es_r = _etot(rs_, urs, uzs, p_s, gs, ps)
        eg_, eg_r = _etot(rg_, urg, uzg, p_g, gg, pg)
        Wo[11, jw, iw] = es_
        Wo[12, jw, iw] = eg_
        Wo[13, jw, iw] = es_r
        Wo[14, jw, iw] = eg_r
        rs = (abs(urs) + cs) / dr + (abs(uzs) + cs) / dz
        rg = (abs(urg) + cg) / dr + (abs(uzg) + cg) / dz
        b = max(0.0, rs) if a > ATRACE else 0.0
        b = max(b, rg) if 1.0 - a > ATRACE else b
        R[1, i] = b
        R[2, i] = p_s if a > 1.0 - avoid else np.inf
    return nfix1, nfail, nfix2


_llvm.set_option("", f"-vectorize-memory-check-threshold={_ALIAS_CHECKS_UPD}")
try:
    _update_row = njit(f"UniTuple(int64, 3)(int64, int64, float64, {_A3}, {_A3}, {_A2}, {_A1}, boolean, float64, "
                       f"float64, float64, float64, float64, float64, float64, {_A2}, float64, float64, float64, "
                       f"float64, float64, {_A3}, {_A3}, {_A2})",
                       cache=True, error_model="numpy")(_update_row_py)
finally:
    _llvm.set_option("", f"-vectorize-memory-check-threshold={_ALIAS_CHECKS_DEFAULT}")
