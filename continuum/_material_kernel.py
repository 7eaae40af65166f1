"""Numba point kernel of :mod:`continuum.material` (principal-space EOS/energy/return map/damage).

Same equations as the numpy reference functions of ``MaterialModel`` (see that module's
docstring); compiled so that the per-step constitutive update of ~10^3–10^4 points costs
micro-, not milliseconds. ``prm`` packs the material constants (see ``pack``).
"""
from __future__ import annotations

import numpy as np
from numba import njit

# indices into prm
# ETAV: viscosity of the Bingham overstress (0 = rate independent); DTV: the current time step,
# written by the caller before each update (MaterialModel.update, the fused slice loop)
# GF: fracture energy per unit crack area of the crack band (0 = off: a point cracks at once when
# σ_1 > σ_spall); E1: the uniaxial-strain modulus K0 + 4G/3 of the elastic unloading across the crack
# RFZ: 1 = matter that has been molten is cracked once it has solidified again (restrained solidification
# shrinkage, see ``point``), 0 = off
RHO0, K0, S, ETACAP, GRHO, GAMMA0, T0, CV, TM0, LAT, G, Y0, MDP, SPALL, ETAV, DTV, GF, E1, RFZ = range(19)
_SQ23 = np.sqrt(2.0 / 3.0)


@njit(cache=True, inline="always")
def _ref_A(eta, prm):
    """P_ref − Γρ e_ref at η (the e-independent part of the Mie–Grüneisen pressure)."""
    if eta > 0.0:
        ec = min(eta, prm[ETACAP])
        den = 1.0 - prm[S] * ec
        P = prm[K0] * ec / (den * den)
        if eta > ec:
            P += prm[K0] * (1.0 + prm[S] * ec) / (den * den * den) * (eta - ec)
    else:
        P = prm[K0] * eta
    er = P * eta / (2.0 * prm[RHO0])
    return P - prm[GRHO] * er


@njit(cache=True, inline="always")
def _energy(A, dJ, ev_old, p_old, q, D, floor, prm):
    rho0 = prm[RHO0]
    g = prm[GRHO]
    ev = (ev_old + (D - (0.5 * (p_old + A) + q) * dJ) / rho0) / (1.0 + 0.5 * g * dJ / rho0)
    p = A + g * ev
    if p < floor:
        p = floor
        ev = ev_old + (D - (0.5 * (p_old + floor) + q) * dJ) / rho0
    return ev, p


@njit(cache=True, inline="always")
def _interp(x, xt, yt):
    """Linear interpolation on the uniform grid xt (clamped at the ends)."""
    f = (x - xt[0]) / (xt[1] - xt[0])
    if f <= 0.0:
        return yt[0]
    k = int(f)
    if k >= xt.size - 1:
        return yt[-1]
    w = f - k
    return yt[k] + w * (yt[k + 1] - yt[k])


@njit(cache=True, inline="always")
def _thermo_eta(eta, prm, eta_tab, es_tab, melting):
    """The density-only part of ``_thermo``: T_s(η), e_s(η), Tm(η) (Tm only with melting)."""
    Ts = prm[T0] * np.exp(prm[GAMMA0] * eta)
    es = _interp(eta, eta_tab, es_tab)
    Tm = prm[TM0] * (1.0 - eta) ** (2.0 / 3.0) * np.exp(2.0 * prm[GAMMA0] * eta) if melting else 0.0
    return Ts, es, Tm


@njit(cache=True, inline="always")
def _thermo_e(ev, Ts, es, Tm, prm, melting):
    """(T, Tm, melt fraction, melted) at EOS energy ev, given ``_thermo_eta`` of the density."""
    eth = ev - es
    if not melting:
        return max(Ts + eth / prm[CV], 1.0), Tm, 0.0, False
    em = max(prm[CV] * (Tm - Ts), 0.0)
    if eth < em:
        T = Ts + eth / prm[CV]
    elif eth < em + prm[LAT]:
        T = Tm
    else:
        T = Tm + (eth - em - prm[LAT]) / prm[CV]
    frac = min(max((eth - em) / prm[LAT], 0.0), 1.0)
    return max(T, 1.0), Tm, frac, eth >= em


@njit(cache=True)
def _thermo(eta, ev, prm, eta_tab, es_tab, melting):
    Ts, es, Tm = _thermo_eta(eta, prm, eta_tab, es_tab, melting)
    return _thermo_e(ev, Ts, es, Tm, prm, melting)


@njit(cache=True, inline="always")
def _matrix_eta(ev, prm):
    """η of the dense matrix at P = 0 for EOS energy ev: root of K0 η − Γρ K0 η²/(2ρ0) + Γρ ev = 0
    (the tension branch P_ref = K0 η, e_ref = K0 η²/(2ρ0)) nearest to η = 0."""
    a = 0.5 * prm[GRHO] * prm[K0] / prm[RHO0]
    disc = prm[K0] * prm[K0] + 4.0 * a * prm[GRHO] * ev
    return (prm[K0] - np.sqrt(max(disc, 0.0))) / (2.0 * a)


@njit(cache=True, inline="always")
def _dev_norm(e0, e1, e2):
    m = (e0 + e1 + e2) / 3.0
    return np.sqrt((e0 - m) ** 2 + (e1 - m) ** 2 + (e2 - m) ** 2)


@njit(cache=True, inline="always")
def _yield(p, T, Tm, damaged, melted, prm, strength, damage, melting):
    if not strength:
        return 0.0
    Y = prm[Y0]
    if melting:
        if melted:
            Y = 0.0
        else:
            soft = (Tm - T) / max(Tm - prm[T0], 1.0)
            Y *= min(max(soft, 0.0), 1.0)
    if damage and damaged:
        Y = min(prm[MDP] * max(p, 0.0), Y)
    return Y


@njit(cache=True, inline="always")
def point(lam2_0, lam2_1, lam2_2, a_old, Ji, J_old, ev_old, p_old, q, dmg, prm, eta_tab, es_tab,
          strength, damage, melting, eo0=0.0, eo1=0.0, eo2=0.0, have_old=False,
          w_old=0.0, hc=0.0, de0=0.0, ever=False):
    """Update of ONE point from the trial principal stretches λ_A² (see ``point_update``).

    ``a_old``: |dev ½ ln b_e,n|, the old elastic shear strain (for the dissipation). With
    ``have_old`` the old dev elastic strain (eo0, eo1, eo2) in the trial's principal frame is known
    (diagonal F, b_e: the frame is fixed) and a rate-dependent strength takes the dissipation that
    closes the energy with the trapezoidal stress work (see the module of ``MaterialModel``).
    Crack band (``prm[GF]`` > 0 and a radial cell size ``hc`` > 0; fixed frame, direction 0 = radial):
    an intact point whose σ_1 > σ_spall with σ_1 the radial stress starts to soften instead of cracking
    at once: its radial stress is capped at σ_t = σ_spall (1 − w), and w grows with the radial strain
    increment ``de0`` while the cap is active, Δw = Δε_rr / (ε_f − σ_spall/E1), ε_f = 2 G_f/(σ_spall hc);
    at w = 1 the point is cracked. ``w_old`` is the softening at the start of the step.
    Resolidification (``prm[RFZ]`` = 1): an intact point that has been molten (``ever``) and whose phase
    at the end of the step is solid again is cracked in that step (the damaged rules): the solid cells
    carry no volume of fusion, so the restrained shrinkage of refreezing melt, which tears it, is put
    in as its outcome (see ``continuum.material``).
    Returns (dev ε_e (3), Δγ, e_v, P, σ_A (3), Y, T, melt fraction, melted, damage value, W_s) with the
    damage value 1 (cracked) or w/2 (intact or softening, < 0.5).
    A scalar njit function so that compiled drivers (``point_update``, ``diag_update``, the
    fused slice loop in ``continuum.solid._slice_kernel``) all run the same arithmetic.
    """
    twoG = 2.0 * prm[G]
    eta = 1.0 - Ji
    dJ = Ji - J_old
    e0 = 0.5 * np.log(max(lam2_0, 1e-300))
    e1 = 0.5 * np.log(max(lam2_1, 1e-300))
    e2 = 0.5 * np.log(max(lam2_2, 1e-300))
    m = (e0 + e1 + e2) / 3.0
    t0, t1, t2 = e0 - m, e1 - m, e2 - m
    nrm = np.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    A = _ref_A(eta, prm)
    Ts, es, Tm = _thermo_eta(eta, prm, eta_tab, es_tab, melting)  # fixed by η: once per point
    # crack band: the softening ramp's strain (radial opening beyond the elastic unloading)
    band = False
    wr = 0.0
    if damage and hc > 0.0 and prm[GF] > 0.0:
        ramp = 2.0 * prm[GF] / (prm[SPALL] * hc) - prm[SPALL] / prm[E1]
        band = ramp > 0.0   # cells above the characteristic length 2 G_f E1/σ_s² crack at once
        if band:
            wr = 1.0 / ramp
    wc = w_old if band else 0.0
    soft = band and (not dmg) and wc > 0.0
    cap = False     # the softening cap σ_rr = σ_t is active in this step
    cs = 0.0        # crack-opening strain of this step (normal to r), out of the elastic strain
    tr0, tr1, tr2, nrt = t0, t1, t2, nrm
    for attempt in range(4):
        floor = 0.0 if (damage and dmg) else -np.inf
        if cap:  # the crack's strain (its deviatoric part) leaves the elastic trial strain
            t0, t1, t2 = tr0 - 2.0 * cs / 3.0, tr1 + cs / 3.0, tr2 + cs / 3.0
            nrm = np.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        else:
            t0, t1, t2, nrm = tr0, tr1, tr2, nrt
        evp, pp = _energy(A, dJ, ev_old, p_old, q, 0.0, floor, prm)
        Y = 0.0
        if strength:  # the yield strength needs the predictor's T and phase only with melting
            Tp, Tmp, mp = 0.0, Tm, False
            if melting:
                Tp, Tmp, fr, mp = _thermo_e(evp, Ts, es, Tm, prm, melting)
            Y = _yield(pp, Tp, Tmp, dmg, mp, prm, strength, damage, melting)
        if strength:
            lim = _SQ23 * Ji * Y / twoG
            if nrm > lim and prm[ETAV] > 0.0 and prm[DTV] > 0.0 and Y > 0.0 and not (damage and dmg):
                # Bingham overstress σ_eq = Y + 3η ε̇_p,eq of the intact solid, backward Euler:
                # 2G L = √(2/3) J (Y + 3η √(2/3) (nrm − L)/Δt)  →  L = (lim + b nrm)/(1 + b)
                bv = Ji * prm[ETAV] / (prm[G] * prm[DTV])
                lim = (lim + bv * nrm) / (1.0 + bv)
            fac = lim / nrm if nrm > lim else 1.0
            dg = nrm * (1.0 - fac)
            # dissipation: the step as a drop of the strength at fixed strain, then the strain increment
            # at the new strength; m = the old elastic shear strain |ε_e,n| clipped to [|ε_e|, |ε^tr|]:
            #   D = G (m² − |ε_e|²) + |τ_{n+1}| (|ε^tr| − m).
            # Without a drop (m = |ε_e|) this is the backward-Euler |τ_{n+1}| Δγ, exact for proportional
            # loading at constant Y; where the strength falls within the step (melting, cracking,
            # softening, a relaxing overstress) it adds the stored shear energy the drop releases,
            # which |τ_{n+1}| Δγ alone loses
            Le = fac * nrm
            if have_old and (prm[ETAV] > 0.0 or cap):
                # the viscous overstress changes the stress within a step: take the dissipation that
                # makes e + stored shear energy follow the trapezoidal deviatoric work,
                # D = ½(τ_n + τ_{n+1})·Δε − ΔW_s with τ = 2G ε_e (Kirchhoff), Δε = ε^tr − ε_n (the whole
                # trial increment: with the crack band its crack part is dissipated too)
                f1 = fac
                w = ((eo0 + f1 * t0) * (tr0 - eo0) + (eo1 + f1 * t1) * (tr1 - eo1) + (eo2 + f1 * t2) * (tr2 - eo2))
                dW = Le * Le - (eo0 * eo0 + eo1 * eo1 + eo2 * eo2)
                D = max(0.5 * twoG * (w - dW), 0.0)
            else:
                m = min(max(a_old, Le), nrm)
                D = 0.5 * twoG * (m * m - Le * Le) + twoG * Le * (nrm - m)
        else:
            fac = 0.0
            dg = 0.0
            D = 0.0
        if cap:
            # softening crack normal to r: σ_rr ≤ σ_t = σ_spall (1 − w) through the pressure floor
            # P ≥ s_rr − σ_t (the opening at the floor works at constant energy, like the cracked voids)
            floor = twoG * fac * t0 / Ji - prm[SPALL] * (1.0 - wc)
        evn, pn = _energy(A, dJ, ev_old, p_old, q, D, floor, prm)
        s0 = twoG * fac * t0 / Ji - pn
        s1 = twoG * fac * t1 / Ji - pn
        s2 = twoG * fac * t2 / Ji - pn
        if damage and ever and (not dmg) and prm[RFZ] > 0.0:
            if not _thermo_e(evn, Ts, es, Tm, prm, melting)[3]:
                dmg = True  # molten before, solid again: torn by its restrained solidification shrinkage
                cap = False
                continue
        if soft and not dmg:
            if max(s1, s2) > s0 and max(s1, s2) > prm[SPALL] * (1.0 - wc):
                dmg = True  # the hoop / axial stress reaches the strength: that crack has no band
                cap = False
                continue
            if not cap and s0 > prm[SPALL] * (1.0 - wc):
                dw = max(de0, 0.0) * wr
                wc = min(wc + dw, 1.0)
                if wc >= 1.0:
                    dmg = True
                    continue
                cs = dw * (prm[SPALL] / prm[E1] + 1.0 / wr)   # Δε_c = ε_f Δw
                cap = True
                continue
            break
        if damage and (not dmg) and max(s0, s1, s2) > prm[SPALL]:
            if band and s0 >= max(s1, s2):
                soft = True  # starts to soften in this step: recompute with the cap
                continue
            dmg = True  # cracked in this step: recompute with the damaged rules
            continue
        break
    if damage and dmg:  # Rankine cut: granular material carries no tension
        s0, s1, s2 = min(s0, 0.0), min(s1, 0.0), min(s2, 0.0)
        if A + prm[GRHO] * evn < 0.0:
            # open voids (the bulk EOS pressure would be tensile, floored at 0): the fragments are
            # the dense matrix at P = 0, and its density, not the bulk one, sets T and Tm
            eta_m = _matrix_eta(evn, prm)
            if eta_m > eta:
                Ts, es, Tm = _thermo_eta(eta_m, prm, eta_tab, es_tab, melting)
    T, Tm, fr, mlt = _thermo_e(evn, Ts, es, Tm, prm, melting)
    W = 0.5 * twoG * fac * fac * nrm * nrm
    dval = 1.0 if dmg else 0.5 * wc
    return fac * t0, fac * t1, fac * t2, dg, evn, pn, s0, s1, s2, Y, T, fr, mlt, dval, W


@njit(cache=True)
def point_update(lam2, a_old, eo, J, J_old, ev_old, p_old, q, damaged_in, melted_ever_in, prm, eta_tab,
                 es_tab, strength, damage, melting,
                 edev, dgam, ev_out, p_out, sig, Y_out, T_out, frac_out, melted_out, dmg_out, W_out):
    """``point`` over all points; ``eo`` (n, 3) the old dev elastic strain projected on the trial's
    principal directions (``trial_spectral``), so that a rate-dependent strength takes the trapezoidal
    dissipation as on the diagonal path."""
    for i in range(J.size):
        (edev[i, 0], edev[i, 1], edev[i, 2], dgam[i], ev_out[i], p_out[i], sig[i, 0], sig[i, 1],
         sig[i, 2], Y_out[i], T_out[i], frac_out[i], melted_out[i], dmg_out[i], W_out[i]) = point(
            lam2[i, 0], lam2[i, 1], lam2[i, 2], a_old[i], J[i], J_old[i], ev_old[i], p_old[i], q[i],
            damaged_in[i], prm, eta_tab, es_tab, strength, damage, melting, eo[i, 0], eo[i, 1], eo[i, 2], True,
            ever=melted_ever_in[i])


@njit(cache=True, inline="always")
def diag_point(Fn0, Fn1, Fn2, Fo0, Fo1, Fo2, be0, be1, be2, J_old, ev_old, p_old, q, damage_old,
               eps_p_old, melted_ever_old, prm, eta_tab, es_tab, strength, damage, melting, h0=0.0):
    """Whole update of ONE point with diagonal F, b_e (the per-point body of ``diag_update``).

    ``h0``: the reference radial size of the point's cell (the crack band's width is h0 Fn0; 0: no band).
    ``damage_old`` ≥ 0.5 is cracked (majority rule of a remap); below, 2 damage_old is the softening w.

    Returns (b_e diagonal (3), σ_A (3), J, ρ, e_v, W_s, e, P, ε_p, damage, T, melt fraction,
    melted, melted_ever, Y).
    """
    l0 = (Fn0 / Fo0) ** 2 * be0
    l1 = (Fn1 / Fo1) ** 2 * be1
    l2 = (Fn2 / Fo2) ** 2 * be2
    Ji = 1.0
    Ji *= Fn0
    Ji *= Fn1
    Ji *= Fn2
    o0, o1, o2 = 0.5 * np.log(max(be0, 1e-300)), 0.5 * np.log(max(be1, 1e-300)), 0.5 * np.log(max(be2, 1e-300))
    mo = (o0 + o1 + o2) / 3.0
    d0, d1, d2, dg, ev, p, s0, s1, s2, Y, T, fr, mlt, dmg, W = point(
        l0, l1, l2, _dev_norm(o0, o1, o2),
        Ji, J_old, ev_old, p_old, q, damage_old >= 0.5,  # majority rule (remap)
        prm, eta_tab, es_tab, strength, damage, melting, o0 - mo, o1 - mo, o2 - mo, True,
        2.0 * damage_old if damage_old < 0.5 else 0.0, h0 * Fn0, np.log(Fn0 / Fo0), melted_ever_old)
    lj = np.log(Ji) / 3.0
    return (np.exp(2.0 * (d0 + lj)), np.exp(2.0 * (d1 + lj)), np.exp(2.0 * (d2 + lj)),
            s0, s1, s2, Ji, prm[RHO0] / Ji, ev, W, ev + W / prm[RHO0], p,
            eps_p_old + _SQ23 * dg, dmg, T, fr, mlt, melted_ever_old or mlt, Y)


@njit(cache=True, inline="always")
def sound_speed_point(rho, e_v, melted, prm, cb2_floor, shear, strength):
    """Longitudinal wave speed of one point: the arithmetic of ``MaterialModel.sound_speed``
    (c_B² of the Mie–Grüneisen EOS, floored, + 4G/(3ρ0) unless melted or strength off)."""
    rho0 = prm[RHO0]
    k0 = prm[K0]
    s = prm[S]
    g = prm[GRHO]
    eta = 1.0 - rho0 / rho
    ec = min(max(eta, 0.0), prm[ETACAP])
    den = 1.0 - s * ec
    if eta > 0.0:
        dP = k0 * (1.0 + s * ec) / (den * den * den)
        P = k0 * ec / (den * den) + dP * (eta - ec)
    else:
        P = k0 * eta
        dP = k0
    er = P * eta / (2.0 * rho0)
    der = (dP * eta + P) / (2.0 * rho0)
    p = P + g * (e_v - er)
    cb2 = max((rho0 * (dP - g * der) + g * p) / (rho * rho), cb2_floor)
    if strength and not melted:
        cb2 = cb2 + shear
    return np.sqrt(cb2)


@njit(cache=True)
def is_diagonal(A):
    """True when every (3, 3) matrix of A (n, 3, 3) has zero off-diagonal entries."""
    for i in range(A.shape[0]):
        for a in range(3):
            for b in range(3):
                if a != b and A[i, a, b] != 0.0:
                    return False
    return True


@njit(cache=True)
def diag_update(F_new, F_old, be_old, J_old, ev_old, p_old, q, damage_old, eps_p_old,
                melted_ever_old, prm, eta_tab, es_tab, strength, damage, melting, h0):
    """Whole update for diagonal F, b_e (fixed principal axes, e.g. the 1D radial slice);
    ``h0`` (n,) the reference radial cell sizes of the crack band (zeros: none)."""
    n = F_new.shape[0]
    be = np.zeros((n, 3, 3))
    sigma = np.zeros((n, 3, 3))
    J = np.empty(n)
    rho = np.empty(n)
    ev = np.empty(n)
    W = np.empty(n)
    e = np.empty(n)
    p = np.empty(n)
    eps_p = np.empty(n)
    damage_f = np.empty(n)
    T = np.empty(n)
    frac = np.empty(n)
    melted = np.empty(n, np.bool_)
    melted_ever = np.empty(n, np.bool_)
    Y = np.empty(n)
    sig = np.empty((n, 3))
    for i in range(n):
        (be[i, 0, 0], be[i, 1, 1], be[i, 2, 2], sig[i, 0], sig[i, 1], sig[i, 2], J[i], rho[i], ev[i],
         W[i], e[i], p[i], eps_p[i], damage_f[i], T[i], frac[i], melted[i], melted_ever[i], Y[i]) = diag_point(
            F_new[i, 0, 0], F_new[i, 1, 1], F_new[i, 2, 2], F_old[i, 0, 0], F_old[i, 1, 1], F_old[i, 2, 2],
            be_old[i, 0, 0], be_old[i, 1, 1], be_old[i, 2, 2], J_old[i], ev_old[i], p_old[i], q[i],
            damage_old[i], eps_p_old[i], melted_ever_old[i], prm, eta_tab, es_tab, strength, damage, melting,
            h0[i])
        for a in range(3):
            sigma[i, a, a] = sig[i, a]
    return be, sigma, J, rho, ev, W, e, p, eps_p, damage_f, T, frac, melted, melted_ever, Y, sig


@njit(cache=True)
def _jacobi_eig3(A, w, V):
    """Eigen-decomposition of the symmetric 3x3 A (overwritten) by cyclic Jacobi rotations.

    On return w holds the eigenvalues and the columns of V the orthonormal eigenvectors.
    Converges quadratically; a handful of sweeps reach round-off for any symmetric input.
    """
    for a in range(3):
        for b in range(3):
            V[a, b] = 1.0 if a == b else 0.0
    for sweep in range(50):
        off = A[0, 1] * A[0, 1] + A[0, 2] * A[0, 2] + A[1, 2] * A[1, 2]
        diag = A[0, 0] * A[0, 0] + A[1, 1] * A[1, 1] + A[2, 2] * A[2, 2]
        if off <= 1e-32 * diag or off == 0.0:
            break
        for p in range(2):
            for q in range(p + 1, 3):
                apq = A[p, q]
                if apq == 0.0:
                    continue
                theta = (A[q, q] - A[p, p]) / (2.0 * apq)
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + np.sqrt(theta * theta + 1.0))
                c = 1.0 / np.sqrt(t * t + 1.0)
                s = t * c
                for k in range(3):  # A <- A J (columns p, q)
                    akp, akq = A[k, p], A[k, q]
                    A[k, p] = c * akp - s * akq
                    A[k, q] = s * akp + c * akq
                for k in range(3):  # A <- Jᵀ A (rows p, q)
                    apk, aqk = A[p, k], A[q, k]
                    A[p, k] = c * apk - s * aqk
                    A[q, k] = s * apk + c * aqk
                for k in range(3):
                    vkp, vkq = V[k, p], V[k, q]
                    V[k, p] = c * vkp - s * vkq
                    V[k, q] = s * vkp + c * vkq
    for a in range(3):
        w[a] = A[a, a]


@njit(cache=True)
def _inv3(M, out):
    a, b, c = M[0, 0], M[0, 1], M[0, 2]
    d, e, f = M[1, 0], M[1, 1], M[1, 2]
    g, h, k = M[2, 0], M[2, 1], M[2, 2]
    det = a * (e * k - f * h) - b * (d * k - f * g) + c * (d * h - e * g)
    out[0, 0] = (e * k - f * h) / det
    out[0, 1] = (c * h - b * k) / det
    out[0, 2] = (b * f - c * e) / det
    out[1, 0] = (f * g - d * k) / det
    out[1, 1] = (a * k - c * g) / det
    out[1, 2] = (c * d - a * f) / det
    out[2, 0] = (d * h - e * g) / det
    out[2, 1] = (b * g - a * h) / det
    out[2, 2] = (a * e - b * d) / det


@njit(cache=True)
def trial_spectral(F_new, F_old, be_old):
    """Principal values λ_A² and vectors of b_e^tr = f b_e fᵀ, f = F_new F_old⁻¹ (all points), the old
    elastic shear strain a_old = |dev ½ ln b_e,n| and its projections on the trial's principal
    directions n_A, eo_A = n_Aᵀ (dev ½ ln b_e,n) n_A (for the trapezoidal dissipation of ``point``:
    with ε^tr diagonal in n_A, τ_n : ε^tr = 2G Σ_A eo_A ε^tr_A exactly, and the |ε_n|² terms of the
    stress work and of the stored shear energy cancel, so only the projections enter)."""
    n = F_new.shape[0]
    lam2 = np.empty((n, 3))
    N = np.empty((n, 3, 3))
    a_old = np.empty(n)
    eo = np.zeros((n, 3))
    lo = np.empty(3)
    Fi = np.empty((3, 3))
    Bo = np.empty((3, 3))
    wo = np.empty(3)
    Vo = np.empty((3, 3))
    f = np.empty((3, 3))
    fb = np.empty((3, 3))
    B = np.empty((3, 3))
    w = np.empty(3)
    V = np.empty((3, 3))
    for i in range(n):
        _inv3(F_old[i], Fi)
        for a in range(3):
            for b in range(3):
                f[a, b] = F_new[i, a, 0] * Fi[0, b] + F_new[i, a, 1] * Fi[1, b] + F_new[i, a, 2] * Fi[2, b]
        for a in range(3):
            for b in range(3):
                fb[a, b] = f[a, 0] * be_old[i, 0, b] + f[a, 1] * be_old[i, 1, b] + f[a, 2] * be_old[i, 2, b]
        for a in range(3):
            for b in range(a, 3):
                v = fb[a, 0] * f[b, 0] + fb[a, 1] * f[b, 1] + fb[a, 2] * f[b, 2]
                B[a, b] = v
                B[b, a] = v
        _jacobi_eig3(B, w, V)
        for a in range(3):
            lam2[i, a] = w[a]
            for b in range(3):
                N[i, a, b] = V[a, b]
        # |dev ½ ln b_e,n|: the old elastic shear strain (objective: from the eigenvalues only)
        for a in range(3):
            for b in range(3):
                Bo[a, b] = be_old[i, a, b]
        _jacobi_eig3(Bo, wo, Vo)
        for b in range(3):
            lo[b] = 0.5 * np.log(max(wo[b], 1e-300))
        a_old[i] = _dev_norm(lo[0], lo[1], lo[2])
        mo = (lo[0] + lo[1] + lo[2]) / 3.0
        for a in range(3):
            for b in range(3):
                c = V[0, a] * Vo[0, b] + V[1, a] * Vo[1, b] + V[2, a] * Vo[2, b]
                eo[i, a] += c * c * (lo[b] - mo)
    return lam2, N, a_old, eo


@njit(cache=True)
def general_update(F_new, F_old, be_old, J_old, ev_old, p_old, q, damage_old, eps_p_old,
                   melted_ever_old, prm, eta_tab, es_tab, strength, damage, melting):
    """Whole update for general 3x3 F (spectral return map); same outputs as ``diag_update``."""
    n = F_new.shape[0]
    lam2, N, a_old, eo = trial_spectral(F_new, F_old, be_old)
    J = np.empty(n)
    dmg_in = np.empty(n, np.bool_)
    for i in range(n):
        M = F_new[i]
        J[i] = (M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1])
                - M[0, 1] * (M[1, 0] * M[2, 2] - M[1, 2] * M[2, 0])
                + M[0, 2] * (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]))
        dmg_in[i] = damage_old[i] >= 0.5
    edev = np.empty((n, 3))
    dgam = np.empty(n)
    ev = np.empty(n)
    p = np.empty(n)
    sig = np.empty((n, 3))
    Y = np.empty(n)
    T = np.empty(n)
    frac = np.empty(n)
    melted = np.empty(n, np.bool_)
    dmg = np.empty(n)
    W = np.empty(n)
    Jsafe = np.maximum(J, 1e-300)  # the caller rejects J <= 0 after the call
    point_update(lam2, a_old, eo, Jsafe, J_old, ev_old, p_old, q, dmg_in, melted_ever_old, prm, eta_tab, es_tab,
                 strength, damage, melting, edev, dgam, ev, p, sig, Y, T, frac, melted, dmg, W)
    be = np.empty((n, 3, 3))
    sigma = np.empty((n, 3, 3))
    e = np.empty(n)
    eps_p = np.empty(n)
    damage_f = np.empty(n)
    melted_ever = np.empty(n, np.bool_)
    rho = np.empty(n)
    lb = np.empty(3)
    for i in range(n):
        lj = np.log(Jsafe[i]) / 3.0
        for a in range(3):
            lb[a] = np.exp(2.0 * (edev[i, a] + lj))
        for a in range(3):
            for b in range(3):
                sb = 0.0
                ss = 0.0
                for c in range(3):
                    nn = N[i, a, c] * N[i, b, c]
                    sb += nn * lb[c]
                    ss += nn * sig[i, c]
                be[i, a, b] = sb
                sigma[i, a, b] = ss
        e[i] = ev[i] + W[i] / prm[RHO0]
        eps_p[i] = eps_p_old[i] + _SQ23 * dgam[i]
        damage_f[i] = dmg[i]
        melted_ever[i] = melted_ever_old[i] or melted[i]
        rho[i] = prm[RHO0] / Jsafe[i]
    return be, sigma, J, rho, ev, W, e, p, eps_p, damage_f, T, frac, melted, melted_ever, Y, sig
