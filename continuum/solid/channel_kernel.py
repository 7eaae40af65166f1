r"""Compiled per-step kernels of the (r, z) channel (numba): the gas piston on every wall segment.

``column_pressure(PP, t, r, out)`` evaluates, for each wall segment k, the compiled gas-piston law
``continuum.solid._piston_kernel.piston_pressure(PP[k], t, r[k])`` — the twin of
:class:`continuum.solid.piston.GasPiston` (equations and numbers there): each segment of the wall
is one depth of the piston contract, with its own ξ(z), initial radius, unloading delay and
liquid-stop state (row k of ``PP`` = ``GasPiston.as_array()`` of that depth, updated in place).
``column_stiffness`` is ``piston_stiffness`` per segment (the explicit step's bound on the wall
nodes). Tested equal to the Python law, segment by segment (``tests/test_channel_solid.py``).
No material number is set here.
"""
from __future__ import annotations

import math

import numpy as np

from numba import njit

from continuum.solid._piston_kernel import piston_pressure, piston_stiffness


@njit(cache=True)
def column_pressure(PP, t, r, out):
    for k in range(PP.shape[0]):
        out[k] = piston_pressure(PP[k], t, r[k])
    return out


@njit(cache=True)
def column_stiffness(PP, r, out):
    for k in range(PP.shape[0]):
        out[k] = piston_stiffness(PP[k], r[k])
    return out


# ---------------------------------------------------------------- the element (F-bar Q1, 2×2 Gauss)
# The strain–displacement operators D_R, D_Z, N of ``continuum.solid.channel.MeridianOperators``
# share one CSR pattern (ip, ix) per point set (Gauss points / centres); their values dR, dZ, dN
# are the assembled DOLFINx forms. These kernels apply them (and their transposes) in one pass;
# ``continuum.solid.channel`` keeps the scipy/numpy expressions as the reference they are tested
# against (``tests/test_channel_solid.py``).


@njit(cache=True)
def grad5(ip, ix, dR, dZ, dN, W, ur, uz, Frr, Frz, Fzr, Fzz, Ftt):
    """F components at the points: 1 + D_R u_r / W, D_Z u_r / W, D_R u_z / W, 1 + D_Z u_z / W, 1 + N u_r / W."""
    for q in range(ip.shape[0] - 1):
        a = 0.0
        b = 0.0
        c = 0.0
        d = 0.0
        e = 0.0
        for k in range(ip[q], ip[q + 1]):
            j = ix[k]
            a += dR[k] * ur[j]
            b += dZ[k] * ur[j]
            c += dR[k] * uz[j]
            d += dZ[k] * uz[j]
            e += dN[k] * ur[j]
        w = W[q]
        Frr[q] = 1.0 + a / w
        Frz[q] = b / w
        Fzr[q] = c / w
        Fzz[q] = 1.0 + d / w
        Ftt[q] = 1.0 + e / w


@njit(cache=True)
def fbar(n_pt, W, V, Frr, Frz, Fzr, Fzz, Ftt, J, J0, F, alive):
    """J at the points, the cell's mean dilatation J0 = Σ W J / V (V = Σ W: exact volume ratio of
    the cell, 2×2 Gauss integrates r det ∂x/∂ξ exactly), F̄ = (J0/J)^{1/3} F into F (n_q, 3, 3);
    returns min(J, F_θθ) over the live cells (``alive`` (n_cells,) uint8; <= 0: inverted, F̄ not
    set). An eroded cell (alive 0) gets F̄ = F and no say in the minimum (the solver keeps its
    material frozen)."""
    m = 1e300
    J0[:] = 0.0
    for q in range(J.shape[0]):
        J[q] = (Frr[q] * Fzz[q] - Frz[q] * Fzr[q]) * Ftt[q]
        if alive[q // n_pt]:
            m = min(m, J[q], Ftt[q])
        J0[q // n_pt] += W[q] * J[q]
    if m <= 0.0:
        return m
    for c in range(J0.shape[0]):
        J0[c] /= V[c]
    for q in range(J.shape[0]):
        al = (J0[q // n_pt] / J[q]) ** (1.0 / 3.0) if alive[q // n_pt] else 1.0
        F[q, 0, 0] = al * Frr[q]
        F[q, 0, 1] = al * Frz[q]
        F[q, 1, 0] = al * Fzr[q]
        F[q, 1, 1] = al * Fzz[q]
        F[q, 2, 2] = al * Ftt[q]
    return m


@njit(cache=True)
def internal_force(n_pt, ip, ix, dR, dZ, dN, W, V, Frr, Frz, Fzr, Fzz, Ftt, J, J0, sig, qc, S, f, alive):
    """Nodal internal forces f (n_node, 2) of the mean-dilatation F-bar element, at the Gauss points:
    P = dev τ F^{-T} + (S_c J / (V_c J0_c)) F^{-T},  S_c = (1/3) Σ_c W tr τ,  τ = J0 (σ − q I)
    (module docstring of ``continuum.solid.channel``). ``S`` (n_cells,) is scratch; eroded cells
    (``alive`` 0) carry no force."""
    f[:, :] = 0.0
    S[:] = 0.0
    for q in range(Frr.shape[0]):
        c = q // n_pt
        if alive[c]:
            S[c] += W[q] * J0[c] * ((sig[q, 0, 0] + sig[q, 1, 1] + sig[q, 2, 2]) / 3.0 - qc[c])
    for q in range(Frr.shape[0]):
        c = q // n_pt
        if not alive[c]:
            continue
        j0 = J0[c]
        qq = qc[c]
        t_rr = j0 * (sig[q, 0, 0] - qq)
        t_zz = j0 * (sig[q, 1, 1] - qq)
        t_tt = j0 * (sig[q, 2, 2] - qq)
        t_rz = j0 * 0.5 * (sig[q, 0, 1] + sig[q, 1, 0])
        tr3 = (t_rr + t_zz + t_tt) / 3.0
        pv = S[c] * J[q] / (V[c] * j0)
        a_rr = t_rr - tr3 + pv
        a_zz = t_zz - tr3 + pv
        a_tt = t_tt - tr3 + pv
        d2 = Frr[q] * Fzz[q] - Frz[q] * Fzr[q]
        i_rr = Fzz[q] / d2
        i_rz = -Frz[q] / d2
        i_zr = -Fzr[q] / d2
        i_zz = Frr[q] / d2
        P_rr = a_rr * i_rr + t_rz * i_rz
        P_rz = a_rr * i_zr + t_rz * i_zz
        P_zr = t_rz * i_rr + a_zz * i_rz
        P_zz = t_rz * i_zr + a_zz * i_zz
        P_tt = a_tt / Ftt[q]
        for k in range(ip[q], ip[q + 1]):
            j = ix[k]
            f[j, 0] += dR[k] * P_rr + dZ[k] * P_rz + dN[k] * P_tt
            f[j, 1] += dR[k] * P_zr + dZ[k] * P_zz


@njit(cache=True)
def cell_size(X, u, cells, h):
    """Per cell: min(the two medians, √2 A / longest diagonal) of the current quad (tensor-product
    vertex order 0 (0,0), 1 (1,0), 2 (0,1), 3 (1,1)); the length of the explicit step and of the
    artificial viscosity."""
    for c in range(cells.shape[0]):
        x0r = X[cells[c, 0], 0] + u[cells[c, 0], 0]
        x0z = X[cells[c, 0], 1] + u[cells[c, 0], 1]
        x1r = X[cells[c, 1], 0] + u[cells[c, 1], 0]
        x1z = X[cells[c, 1], 1] + u[cells[c, 1], 1]
        x2r = X[cells[c, 2], 0] + u[cells[c, 2], 0]
        x2z = X[cells[c, 2], 1] + u[cells[c, 2], 1]
        x3r = X[cells[c, 3], 0] + u[cells[c, 3], 0]
        x3z = X[cells[c, 3], 1] + u[cells[c, 3], 1]
        m1 = math.hypot(0.5 * (x0r + x2r - x1r - x3r), 0.5 * (x0z + x2z - x1z - x3z))
        m2 = math.hypot(0.5 * (x0r + x1r - x2r - x3r), 0.5 * (x0z + x1z - x2z - x3z))
        d1 = math.hypot(x3r - x0r, x3z - x0z)
        d2 = math.hypot(x2r - x1r, x2z - x1z)
        A = 0.5 * abs((x3r - x0r) * (x2z - x1z) - (x3z - x0z) * (x2r - x1r))
        h[c] = min(min(m1, m2), math.sqrt(2.0) * A / max(d1, d2))
    return h


@njit(cache=True)
def visc_length(X, u, v, cells, h):
    """Per cell: the thickness of the current quad along the direction n of its most compressive
    in-plane strain rate (D = sym ∇v at the centre; n the eigenvector of D's smallest eigenvalue):
    A / (|m1·n⊥| + |m2·n⊥|), m1, m2 the medians (the centre's Jacobian columns), A = |m1 × m2|.
    It is the length the artificial viscosity spreads a shock over (Wilkins 1999: the element's
    length along the wave): for a rectangle and a wave along one side, that side's length."""
    for c in range(cells.shape[0]):
        i0, i1, i2, i3 = cells[c, 0], cells[c, 1], cells[c, 2], cells[c, 3]
        ar = 0.5 * (X[i1, 0] + u[i1, 0] - X[i0, 0] - u[i0, 0] + X[i3, 0] + u[i3, 0] - X[i2, 0] - u[i2, 0])
        az = 0.5 * (X[i1, 1] + u[i1, 1] - X[i0, 1] - u[i0, 1] + X[i3, 1] + u[i3, 1] - X[i2, 1] - u[i2, 1])
        br = 0.5 * (X[i2, 0] + u[i2, 0] - X[i0, 0] - u[i0, 0] + X[i3, 0] + u[i3, 0] - X[i1, 0] - u[i1, 0])
        bz = 0.5 * (X[i2, 1] + u[i2, 1] - X[i0, 1] - u[i0, 1] + X[i3, 1] + u[i3, 1] - X[i1, 1] - u[i1, 1])
        var = 0.5 * (v[i1, 0] - v[i0, 0] + v[i3, 0] - v[i2, 0])
        vaz = 0.5 * (v[i1, 1] - v[i0, 1] + v[i3, 1] - v[i2, 1])
        vbr = 0.5 * (v[i2, 0] - v[i0, 0] + v[i3, 0] - v[i1, 0])
        vbz = 0.5 * (v[i2, 1] - v[i0, 1] + v[i3, 1] - v[i1, 1])
        det = ar * bz - br * az
        A = abs(det)
        # ∇v = [dv/dξ dv/dη] [dx/dξ dx/dη]^{-1}
        i_rr = bz / det
        i_rz = -br / det
        i_zr = -az / det
        i_zz = ar / det
        L_rr = var * i_rr + vbr * i_zr
        L_rz = var * i_rz + vbr * i_zz
        L_zr = vaz * i_rr + vbz * i_zr
        L_zz = vaz * i_rz + vbz * i_zz
        d_rr, d_zz, d_rz = L_rr, L_zz, 0.5 * (L_rz + L_zr)
        # eigenvector of the smallest eigenvalue of [[d_rr, d_rz], [d_rz, d_zz]]
        th = 0.5 * math.atan2(2.0 * d_rz, d_rr - d_zz)        # direction of the largest eigenvalue
        nr, nz = -math.sin(th), math.cos(th)                   # perpendicular: the smallest
        pr, pz = -nz, nr                                       # n⊥
        w = abs(ar * pr + az * pz) + abs(br * pr + bz * pz)
        h[c] = A / w if w > 0.0 else math.sqrt(A)
    return h


@njit(cache=True)
def shear_viscosity(n_pt, ip, ix, dR, dZ, W, vr, vz, Frr, Frz, Fzr, Fzz, J0, mu, fluid, s, power, C):
    """The meridian shear part of the artificial viscosity at the points of the fluid cells
    (``fluid`` (n_q,) uint8: no shear stiffness — molten or cracked): the rate D_rz = ½ (L_rz + L_zr)
    of L = (∂v/∂X) F^{-1} (v the step's velocity, F the points' unbarred 2×2 block), the viscous
    shear stress s = 2 μ_c D_rz (added to σ_rz = σ_zr for the forces) and its power per reference
    volume J0_c · 2 s D_rz = 4 J0_c μ_c D_rz² ≥ 0 (the heat the caller books). Elsewhere s = power = 0.
    ``C`` (n_node, 2): the Gershgorin bound of the viscous damping matrix per nodal dof,
    Σ_q W J0 μ |g_a| Σ_b |g_b| (g = ∇_x φ of the rz shear: the z gradient for v_r, the r gradient
    for v_z); the explicit (lagged-velocity) step is stable for dt < 2 M_a / C_a."""
    C[:, :] = 0.0
    for q in range(Frr.shape[0]):
        if not fluid[q]:
            s[q] = 0.0
            power[q] = 0.0
            continue
        w = W[q]
        d2 = Frr[q] * Fzz[q] - Frz[q] * Fzr[q]
        i_rr = Fzz[q] / d2
        i_rz = -Frz[q] / d2
        i_zr = -Fzr[q] / d2
        i_zz = Frr[q] / d2
        D2 = 0.0                     # 2 D_rz = Σ_a v_r,a g_z,a + v_z,a g_r,a
        sr = 0.0
        sz = 0.0
        for k in range(ip[q], ip[q + 1]):
            j = ix[k]
            gr = (dR[k] * i_rr + dZ[k] * i_zr) / w
            gz = (dR[k] * i_rz + dZ[k] * i_zz) / w
            D2 += vr[j] * gz + vz[j] * gr
            sr += abs(gz)
            sz += abs(gr)
        cc = q // n_pt
        D = 0.5 * D2
        s[q] = 2.0 * mu[cc] * D
        power[q] = J0[cc] * 2.0 * s[q] * D
        wm = w * J0[cc] * mu[cc]
        tot = sr + sz
        for k in range(ip[q], ip[q + 1]):
            j = ix[k]
            gr = (dR[k] * i_rr + dZ[k] * i_zr) / w
            gz = (dR[k] * i_rz + dZ[k] * i_zz) / w
            C[j, 0] += wm * abs(gz) * tot
            C[j, 1] += wm * abs(gr) * tot


@njit(cache=True)
def edge_shear(X, u, v, cells, fluid, k, f, P, C):
    """The edge shear viscosity of the fluid cells (``fluid`` (n_c,) uint8), after the edge viscosity
    of Caramana, Shashkov & Whalen (1998, J. Comput. Phys. 144, 70) applied to the edges' rotation
    instead of their compression: on every edge (a, b) of a fluid cell, with t the current unit edge
    vector and n ⊥ t, the part of the velocity difference across it Δv_⊥ = (v_b − v_a)·n is resisted
    by the force k_c L_d 2π r_m Δv_⊥ n on a (and its opposite on b): a viscous shear stress
    ρ c_L c Δv_⊥ (the linear viscosity ρ c_L c ℓ on the velocity gradient Δv_⊥/ℓ along the edge, ℓ its
    length: the length along the wave) on the edge's dual face (from the cell centre to the edge's
    midpoint, length L_d, at radius r_m). ``k`` (n_c,) = ρ c_L c. Its power P_c = Σ k L_d 2π r_m Δv_⊥²
    ≥ 0 per cell (the heat the caller books). A uniform translation, a homogeneous expansion and a
    z-invariant radial flow have Δv_⊥ = 0 on every edge of a structured (r, z) mesh. ``C`` (n_node,)
    the Gershgorin bound of the damping matrix per node (2 Σ k L_d 2π r_m): stable for dt < 2 M/C."""
    f[:, :] = 0.0
    C[:] = 0.0
    for c in range(cells.shape[0]):
        P[c] = 0.0
        if not fluid[c]:
            continue
        xcr = 0.0
        xcz = 0.0
        for i in range(4):
            xcr += 0.25 * (X[cells[c, i], 0] + u[cells[c, i], 0])
            xcz += 0.25 * (X[cells[c, i], 1] + u[cells[c, i], 1])
        for e in range(4):
            if e == 0:
                a, b = cells[c, 0], cells[c, 1]
            elif e == 1:
                a, b = cells[c, 2], cells[c, 3]
            elif e == 2:
                a, b = cells[c, 0], cells[c, 2]
            else:
                a, b = cells[c, 1], cells[c, 3]
            ar, az = X[a, 0] + u[a, 0], X[a, 1] + u[a, 1]
            br, bz = X[b, 0] + u[b, 0], X[b, 1] + u[b, 1]
            er, ez = br - ar, bz - az
            ell = math.hypot(er, ez)
            if ell <= 0.0:
                continue
            nr, nz = -ez / ell, er / ell
            mr, mz = 0.5 * (ar + br), 0.5 * (az + bz)
            Ld = math.hypot(xcr - mr, xcz - mz)
            kk = k[c] * Ld * 2.0 * math.pi * mr
            dvp = (v[b, 0] - v[a, 0]) * nr + (v[b, 1] - v[a, 1]) * nz
            fr, fz = kk * dvp * nr, kk * dvp * nz
            f[a, 0] += fr
            f[a, 1] += fz
            f[b, 0] -= fr
            f[b, 1] -= fz
            P[c] += kk * dvp * dvp
            C[a] += 2.0 * kk
            C[b] += 2.0 * kk


@njit(cache=True)
def hourglass_viscosity(X, u, v, cells, fluid, k, h, f, P, C):
    """The viscous hourglass resistance of the fluid cells (``fluid`` (n_c,) uint8) after Flanagan &
    Belytschko (1981, Int. J. Numer. Meth. Eng. 17, 679): a fluid cell (no shear stiffness, one mean
    dilatation) has the bilinear hourglass velocity of its nodes as a zero-energy mode. With the
    hourglass vector Γ = (1, −1, −1, 1) (tensor-product order), its part orthogonal to every linear
    field γ_a = Γ_a − (Σ_b Γ_b x_b)·∇φ_a (∇φ at the cell centre, current configuration), the
    hourglass velocity w = ¼ Σ_a γ_a v_a is resisted by f_a = −K γ_a w, K = k_c 2π r_c A_c / h_c
    (``k`` = ρ c_L c: the bulk q's linear viscosity; A_c the current area, r_c the centre's radius, h_c
    ``h`` the cell size): on a square cell the mode decays at 4 c_L c / h. Its power P_c = 4 K |w|² ≥ 0
    (the heat the caller books). A linear velocity field (translation, homogeneous expansion) has
    w = 0 exactly, and so has a z-invariant radial flow on rectangular cells. ``C`` (n_node,) the
    Gershgorin bound of the damping matrix (K |γ_a| Σ_b |γ_b| / 4): stable for dt < 2 M/C."""
    f[:, :] = 0.0
    C[:] = 0.0
    dxi = (-0.25, 0.25, -0.25, 0.25)
    det_ = (-0.25, -0.25, 0.25, 0.25)
    hv = (1.0, -1.0, -1.0, 1.0)
    for c in range(cells.shape[0]):
        P[c] = 0.0
        if not fluid[c]:
            continue
        xr = np.empty(4)
        xz = np.empty(4)
        for i in range(4):
            xr[i] = X[cells[c, i], 0] + u[cells[c, i], 0]
            xz[i] = X[cells[c, i], 1] + u[cells[c, i], 1]
        a_r = 0.0
        a_z = 0.0
        b_r = 0.0
        b_z = 0.0
        hr = 0.0
        hz = 0.0
        rc = 0.0
        for i in range(4):
            a_r += dxi[i] * xr[i]
            a_z += dxi[i] * xz[i]
            b_r += det_[i] * xr[i]
            b_z += det_[i] * xz[i]
            hr += hv[i] * xr[i]
            hz += hv[i] * xz[i]
            rc += 0.25 * xr[i]
        det = a_r * b_z - b_r * a_z
        if det == 0.0:
            continue
        g = np.empty(4)
        wr = 0.0
        wz = 0.0
        sg = 0.0
        for i in range(4):
            pr = (b_z * dxi[i] - a_z * det_[i]) / det
            pz = (-b_r * dxi[i] + a_r * det_[i]) / det
            g[i] = hv[i] - hr * pr - hz * pz
            wr += 0.25 * g[i] * v[cells[c, i], 0]
            wz += 0.25 * g[i] * v[cells[c, i], 1]
            sg += abs(g[i])
        K = k[c] * 2.0 * math.pi * rc * 4.0 * abs(det) / h[c]
        for i in range(4):
            j = cells[c, i]
            f[j, 0] -= K * g[i] * wr
            f[j, 1] -= K * g[i] * wz
            C[j] += 0.25 * K * abs(g[i]) * sg
        P[c] = 4.0 * K * (wr * wr + wz * wz)
