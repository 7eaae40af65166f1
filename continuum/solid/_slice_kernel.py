"""Compiled (numba) parts of the depth-slice solver :mod:`continuum.solid.slice`.

* ``kin``, ``visc``, ``force``, ``dtmin``: the per-step kernels of the reference (Python-driven)
  loop: kinematics at the quadrature points, artificial viscosity, B^T P nodal forces, step size
  (tested against the numpy versions RadialOperators.grad/force and continuum.solid.viscosity).
* ``advance``: the fused time loop. It runs the reference loop's step (``slice._march_reference``)
  statement for statement — kinematics, viscosity, the constitutive update of every point
  (``continuum._material_kernel.diag_point``, the point body of the reference ``diag_update``),
  forces, piston (the compiled twin of the gas-piston law, ``continuum.solid._piston_kernel``) and
  dashpot, work increments, wave speed (``sound_speed_point``, the arithmetic
  of ``MaterialModel.sound_speed``), adaptive step, history samples — for as many steps as it
  can, and returns to Python only for what stays in Python (radial field output, rezoning, a
  full history buffer, the end, an error). State arrays are updated in place.

Effects that are off are not computed (viscosity, damping, dashpot, and inside the point kernel
strength, damage, melting). The equations are those of :mod:`continuum.solid.slice`; no material
number is set here (they arrive in the material model's parameter vector).
"""
from __future__ import annotations

import hashlib
import math
from collections import namedtuple
from pathlib import Path

import numpy as np
from numba import njit

from continuum import _material_kernel as _mk
from continuum._material_kernel import DTV, diag_point, sound_speed_point
from continuum.solid import _piston_kernel as _pk
from continuum.solid._piston_kernel import piston_pressure, piston_stiffness

# The arguments of `advance` travel as named packs (numba takes namedtuples of arrays and scalars);
# the arrays in them are updated in place. The material's pack is continuum.material.MaterialParams.
# Config: the run's constants for one call (r_last, t_out, R0, Rn change between calls)
# dt_scale: the step multiplier of mass-scaled (quasi-static) dynamics; core: 1 when the cavity
# holds the hot channel's condensed matter (its area A_liq is then not part of the hole)
Config = namedtuple("Config", ["cfl", "cq", "cl", "rho0", "c_out", "G", "damping", "t_shock", "t_end",
                               "dt_hist", "r_close", "rezone_ratio", "gap", "r_last", "t_out", "R0", "Rn",
                               "sound_every", "max_steps", "bc", "use_visc", "use_damp", "rezone",
                               "dt_scale", "core"])
# Ops: the bands of the strain-displacement operators, weights, lumped mass, point radii, and the
# reference / target element lengths (all replaced by a rezone)
Ops = namedtuple("Ops", ["br0", "br1", "bt0", "bt1", "W", "M", "Rq", "h_ref", "h_target"])
Nodal = namedtuple("Nodal", ["u", "v", "a", "v_int", "f_int", "f_ext"])
# the solver's point arrays: stretches, volumetric rate, viscous pressure, wave speed, rest energy
Points = namedtuple("Points", ["Frr", "Ftt", "div_v", "qv", "c_q", "e_ref"])
Scratch = namedtuple("Scratch", ["Frr_o", "Ftt_o", "du", "f_int_new", "srr", "stt"])
# the material state arrays (the keys of MaterialModel.init_state)
MaterialState = namedtuple("MaterialState", ["F", "be", "J", "rho", "e_v", "W_s", "e", "p", "eps_p", "damage",
                                             "T", "melt_frac", "melted", "melted_ever", "Y", "sigma",
                                             "sigma_principal"])

# float scalars carried between calls of `advance` (sc)
(S_T, S_DT, S_WP, S_WINT, S_WOUT, S_WDAMP, S_EREMAP, S_RMAX, S_TRMAX, S_MELT, S_DMG, S_NEXTH,
 S_PW, S_THIN, S_TNEW) = range(15)
N_SC = 15
# int scalars carried between calls (isc)
I_NSTEPS, I_NHIST = range(2)
N_ISC = 2
BC_DASHPOT, BC_FREE, BC_FIXED = 0, 1, 2
# history buffer columns (same order as the reference history dict)
# (rdmg: the damage radius reached so far, the running maximum)
HIST_KEYS = ("t", "r", "v", "p", "KE", "IE", "Wp", "Wout", "Wdamp", "Wint", "remap", "rcav", "rdmg")
# return flags (bits) and error codes (negative)
F_END, F_HISTFULL, F_OUTPUT, F_REZONE, F_CLOSED = 1, 2, 4, 8, 16
E_MAXSTEPS, E_INVERTED, E_BADJ, E_NONFINITE = -1, -2, -3, -4


@njit(cache=True, inline="always")
def kin(br0, br1, bt0, bt1, W, u, Frr, Ftt):
    m = 1e300
    for k in range(W.shape[0]):
        Frr[k] = 1.0 + (br0[k] * u[k] + br1[k] * u[k + 1]) / W[k]
        Ftt[k] = 1.0 + (bt0[k] * u[k] + bt1[k] * u[k + 1]) / W[k]
        m = min(m, Frr[k], Ftt[k])
    return m


@njit(cache=True, inline="always")
def visc(Frr, Ftt, Frr_o, Ftt_o, h_ref, rho0, c, dt, cq, cl, divv, q):
    for k in range(Frr.shape[0]):
        J = Frr[k] * Ftt[k]
        d = np.log(J / (Frr_o[k] * Ftt_o[k])) / dt
        divv[k] = d
        if d < 0.0:
            h = h_ref[k] * Frr[k]
            q[k] = rho0 / J * (cq * cq * h * h * d * d - cl * c[k] * h * d)
        else:
            q[k] = 0.0


@njit(cache=True, inline="always")
def force(br0, br1, bt0, bt1, srr, stt, q, Frr, Ftt, f):
    f[:] = 0.0
    for k in range(Frr.shape[0]):
        J = Frr[k] * Ftt[k]
        Prr = J * (srr[k] - q[k]) / Frr[k]
        Ptt = J * (stt[k] - q[k]) / Ftt[k]
        f[k] += br0[k] * Prr + bt0[k] * Ptt
        f[k + 1] += br1[k] * Prr + bt1[k] * Ptt


@njit(cache=True, inline="always")
def dtmin(h_ref, Frr, c, divv, cq, cl, use_visc, h_target):
    m = 1e300
    ratio = 1e300
    for k in range(Frr.shape[0]):
        h = h_ref[k] * Frr[k]
        sp = c[k]
        if use_visc and divv[k] < 0.0:
            sp += 2.0 * (cl * c[k] - cq * cq * h * divv[k])
        m = min(m, h / sp)
        ratio = min(ratio, h / h_target[k])
    return m, ratio


@njit(cache=True, inline="always")
def sound_speeds(rho, e_v, melted, prm, cb2_floor, shear, strength, c):
    for k in range(rho.shape[0]):
        c[k] = sound_speed_point(rho[k], e_v[k], melted[k], prm, cb2_floor, shear, strength)


def _dependency_stamp() -> int:
    """Hash of the other files whose code or constants `advance` compiles in (the material
    point kernel and the piston law with its array layout, both inlined). numba's cache only
    watches the file of the cached function itself; `advance` is a closure over this number,
    which numba hashes into the cache key, so an edit of those files recompiles it instead of
    loading a stale binary."""
    h = hashlib.sha256()
    for mod in (_mk, _pk):
        h.update(Path(mod.__file__).read_bytes())
    return int(h.hexdigest()[:12], 16)


def _make_advance(stamp: int):
    # _nrt=False: the loop allocates nothing, and without the runtime's reference counting the
    # array arguments of the (inlined) kernels cost no atomic incref/decref pairs per point
    # (they were a quarter of the run time); every kernel it calls is inline="always"
    @njit(cache=True, _nrt=False)
    def advance(sc, isc, cfg, pp, ops, nodal, pts, scratch, ms, mp, hist):
        """Advance the run from sc/isc (t, dt, work terms, step count ...) with the constants cfg,
        the piston array pp and the packs Ops, Nodal, Points, Scratch, MaterialState,
        MaterialParams; fill the history buffer hist; return the flags / error code."""
        if stamp == 0:  # never true: ties the cache entry to the material and piston kernels' source
            return 0
        br0, br1, bt0, bt1, W, M, Rq, h_ref, h_target = ops
        u, v, a, v_int, f_int, f_ext = nodal
        Frr, Ftt, div_v, qv, c_q, e_ref = pts
        Frr_o, Ftt_o, du, f_int_new, srr, stt = scratch
        (F, be, Jst, rho, e_v, W_s, e, p, eps_p, damage, T, melt_frac, melted, melted_ever,
         Y, sigma, sig_p) = ms
        prm, eta_tab, es_tab, strength, dmg_on, melting, cb2_floor, shear = mp
        use_visc, use_damp, rezone = cfg.use_visc, cfg.use_damp, cfg.rezone
        n_q = W.shape[0]
        n_node = n_q + 1
        last = n_node - 1
        rho0 = cfg.rho0
        cfl, cq, cl = cfg.cfl, cfg.cq, cfg.cl
        damping = cfg.damping
        t_end = cfg.t_end
        R0, Rn = cfg.R0, cfg.Rn
        bc = cfg.bc
        sound_every = cfg.sound_every
        cap = hist.shape[0]
        t = sc[S_T]
        dt = sc[S_DT]
        n_steps = isc[I_NSTEPS]
        nh = isc[I_NHIST]
        flags = 0
        while t < t_end - 1e-30:
            if nh >= cap:
                flags = F_HISTFULL
                break
            n_steps += 1
            prm[DTV] = dt  # the step of the rate-dependent strength
            if n_steps > cfg.max_steps:
                flags = E_MAXSTEPS
                break
            for i in range(n_node):
                du[i] = dt * v[i]
                u[i] = u[i] + du[i]
            if bc == BC_FIXED:
                u[last] = 0.0
            t_new = t + dt
            for k in range(n_q):
                Frr_o[k] = Frr[k]
                Ftt_o[k] = Ftt[k]
            if kin(br0, br1, bt0, bt1, W, u, Frr, Ftt) <= 0.0:
                sc[S_TNEW] = t_new
                flags = E_INVERTED
                break
            bad = False
            for k in range(n_q):
                Jk = Frr[k] * Ftt[k] * 1.0
                if not (Jk > 0.0 and Jk < np.inf):
                    bad = True
            if bad:
                flags = E_BADJ
                break
            if use_visc:
                visc(Frr, Ftt, Frr_o, Ftt_o, h_ref, rho0, c_q, dt, cq, cl, div_v, qv)
            for k in range(n_q):
                (b0, b1, b2, s0, s1, s2, Jst[k], rho[k], e_v[k], W_s[k], e[k], p[k], eps_p[k],
                 damage[k], T[k], melt_frac[k], melted[k], melted_ever[k], Y[k]) = diag_point(
                    Frr[k], Ftt[k], 1.0, F[k, 0, 0], F[k, 1, 1], F[k, 2, 2],
                    be[k, 0, 0], be[k, 1, 1], be[k, 2, 2], Jst[k], e_v[k], p[k], qv[k], damage[k],
                    eps_p[k], melted_ever[k], prm, eta_tab, es_tab, strength, dmg_on, melting, h_ref[k])
                be[k, 0, 0], be[k, 1, 1], be[k, 2, 2] = b0, b1, b2
                sigma[k, 0, 0], sigma[k, 1, 1], sigma[k, 2, 2] = s0, s1, s2
                sig_p[k, 0], sig_p[k, 1], sig_p[k, 2] = s0, s1, s2
                srr[k] = s0
                stt[k] = s1
                F[k, 0, 0], F[k, 1, 1], F[k, 2, 2] = Frr[k], Ftt[k], 1.0
            force(br0, br1, bt0, bt1, srr, stt, qv, Frr, Ftt, f_int_new)
            # external force at t_new (dashpot with the half-step velocity)
            r_w = R0 + u[0]
            p_w = piston_pressure(pp, t_new, r_w)
            fe0 = 2.0 * math.pi * r_w * p_w
            fe1 = 0.0
            if bc == BC_DASHPOT:
                r_o = Rn + u[last]
                fe1 = -2.0 * math.pi * r_o * (rho0 * cfg.c_out * v[last] + 2.0 * cfg.G * u[last] / r_o)
            # work increments (trapezoid in the displacement increment), before a is replaced
            sc[S_WP] += 0.5 * (f_ext[0] + fe0) * du[0]
            sw = 0.0
            for i in range(n_node):
                sw += (f_int[i] + f_int_new[i]) * du[i]
            sc[S_WINT] += 0.5 * sw
            if bc == BC_DASHPOT:
                sc[S_WOUT] -= 0.5 * (f_ext[last] + fe1) * du[last]
            if use_damp:
                sd = 0.0
                for i in range(n_node):
                    sd += (M[i] * v[i]) * du[i]
                sc[S_WDAMP] += damping * sd
            for i in range(n_node):
                f_ext[i] = 0.0
            f_ext[0] = fe0
            if bc == BC_DASHPOT:
                f_ext[last] = fe1
            for i in range(n_node):
                f_int[i] = f_int_new[i]
                a[i] = (f_ext[i] - f_int[i]) / M[i]
            if use_damp:
                for i in range(n_node):
                    a[i] = a[i] - damping * v[i]
            if bc == BC_FIXED:
                a[last] = 0.0
            t = t_new
            # next step size
            if t < cfg.t_shock or n_steps % sound_every == 0:
                sound_speeds(rho, e_v, melted, prm, cb2_floor, shear, strength, c_q)
                if t >= cfg.t_shock:
                    for k in range(n_q):
                        c_q[k] = c_q[k] * 1.05
            h_over_sp, thin_ratio = dtmin(h_ref, Frr, c_q, div_v, cq, cl, use_visc, h_target)
            dt_new = cfl * h_over_sp * cfg.dt_scale
            kp = piston_stiffness(pp, R0 + u[0]) * 2.0 * math.pi * (R0 + u[0])
            if kp > 0:
                dt_new = min(dt_new, cfl * 2.0 / math.sqrt(kp / M[0]))
            dt_new = min(dt_new, 1.1 * dt, t_end - t if t_end - t > 1e-18 else dt)
            dt_avg = 0.5 * (dt + dt_new)
            hdt = 0.5 * dt
            for i in range(n_node):
                v_int[i] = v[i] + hdt * a[i]
                v[i] = v[i] + dt_avg * a[i]
            dt = dt_new
            r_w = R0 + u[0]
            if r_w > sc[S_RMAX]:
                sc[S_RMAX] = r_w
                sc[S_TRMAX] = t
            sc[S_PW] = p_w
            sc[S_THIN] = thin_ratio
            if r_w < cfg.r_close:
                flags = F_CLOSED
                break
            if t >= sc[S_NEXTH] or t >= t_end - 1e-30:
                sc[S_NEXTH] += cfg.dt_hist
                KE = 0.0
                for i in range(n_node):
                    KE += M[i] * (v_int[i] * v_int[i])
                KE = 0.5 * KE
                IE = 0.0
                for k in range(n_q):
                    IE += (W[k] * rho0) * (e[k] - e_ref[k])
                if not math.isfinite(KE + IE + r_w):
                    flags = E_NONFINITE
                    break
                hist[nh, 0] = t
                hist[nh, 1] = r_w
                hist[nh, 2] = v_int[0]
                hist[nh, 3] = p_w
                hist[nh, 4] = KE
                hist[nh, 5] = IE
                hist[nh, 6] = sc[S_WP]
                hist[nh, 7] = sc[S_WOUT]
                hist[nh, 8] = sc[S_WDAMP]
                hist[nh, 9] = sc[S_WINT]
                hist[nh, 10] = sc[S_EREMAP]
                # void-equivalent cavity radius (continuum.solid.slice.cavity_radius): open cracks join the hole
                gap_a = 0.0
                r_in = r_w
                Rk = R0
                for k in range(n_q):
                    Rk += h_ref[k]
                    r_out = Rk + u[k + 1]
                    Jk = Frr[k] * Ftt[k]
                    if damage[k] >= 0.5 and Jk > cfg.gap:
                        gap_a += (r_out * r_out - r_in * r_in) * (1.0 - 1.0 / Jk)
                    r_in = r_out
                # with the hot channel the hole is what its condensed matter does not fill
                hole = r_w * r_w - cfg.core * pp[_pk.P_ALIQ] / math.pi
                hist[nh, 11] = math.sqrt(max(hole, 0.0) + gap_a)
                for k in range(n_q):
                    rq = Rq[k] * Ftt[k]      # = Rq (1 + grad(u)[1]), the current radius
                    if melted_ever[k] and rq > sc[S_MELT]:
                        sc[S_MELT] = rq
                    if damage[k] >= 0.5 and rq > sc[S_DMG]:
                        sc[S_DMG] = rq
                hist[nh, 12] = sc[S_DMG]
                nh += 1
            if t >= cfg.t_out:
                flags |= F_OUTPUT
            if rezone and r_w > cfg.r_last / cfg.rezone_ratio and thin_ratio < cfg.rezone_ratio:
                flags |= F_REZONE
            if flags:
                break
        if flags == 0:
            flags = F_END
        sc[S_T] = t
        sc[S_DT] = dt
        isc[I_NSTEPS] = n_steps
        isc[I_NHIST] = nh
        return flags
    return advance


advance = _make_advance(_dependency_stamp())
