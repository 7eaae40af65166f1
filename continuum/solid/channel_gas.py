r"""The hot channel as a quasi-1D gas column along z, open to vacuum at the mouth z = 0.

The heated column (the piston contract of ``continuum.solid.piston``: a γ-law gas of initial
pressure ΔP(z) = (γ−1) ρ0 e(z), e = ξ(z)/ρ_material, in the area A0 = π r_b(z)²) flows along the
channel whose cross-section A(z, t) = π r_wall(z, t)² the solid's wall sets. Per unit length, with
ρ, u, p, E = ρ(e + u²/2) (Euler equations in a duct with moving walls):

.. math::

    \partial_t(\rho A) + \partial_z(\rho u A) = 0

    \partial_t(\rho u A) + \partial_z\big((\rho u^2 + p) A\big) = p\,\partial_z A

    \partial_t(E A) + \partial_z\big((E + p)\,u A\big) = -p\,\partial_t A,\qquad p = (\gamma-1)\rho e

Without axial flow the column is the slice's piston law exactly: ρA is fixed, de = −p d(1/ρ),
so p = ΔP (A0/A)^γ. With the mouth open, the rarefaction from the free surface runs down the
channel at the hot gas's sound speed c = √(γp/ρ) and the column vents mass: the pressure drop
and the vented mass come out of the model, not from the calibrated delay law (t_d, τ).

Discretisation: finite volumes on the wall segments' reference z-intervals (cell k = wall segment
k, faces = wall nodes; the wall's small axial displacement is not followed), first-order Godunov
fluxes: HLL with Davis' wave-speed estimates (Toro 2009, §10.5) at interior faces, the exact
vacuum Riemann solution (Toro §4.6) at the mouth, a transmissive (zero-gradient) bottom face
(the channel continues below the domain, as the solid's roller says). The source p ∂_z A uses
the face areas (a uniform p at rest is in exact discrete balance); the wall's motion is split
from the fluxes and done exactly (the adiabat p' = p (A/A')^γ at fixed ρA over each sub-step);
its work is the piston work the solid receives. Explicit, sub-cycled within the solid's step at the
gas's own CFL number 0.5. Floors keep ρ, p > 0 in the emptied mouth (ρ ≥ 1e-9 ρ0, p ≥ 1e-12 ΔP).
No material number is set here: γ and ρ0 are the piston parameters', ξ(z) and r_b(z) the caller's.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from xcav.errors import InputError

CFL_GAS = 0.5


@njit(cache=True, inline="always")
def _prim(m, mom, E, A, gamma):
    rho = m / A
    u = mom / m
    p = (gamma - 1.0) * (E / A - 0.5 * rho * u * u)
    return rho, u, p


@njit(cache=True, inline="always")
def _hll(rl, ul, pl, rr, ur, pr, Af, gamma):
    """HLL flux (per unit length × face area) of (ρA, ρuA, EA) between two states."""
    cl = math.sqrt(gamma * pl / rl)
    cr = math.sqrt(gamma * pr / rr)
    sl = min(ul - cl, ur - cr)
    sr = max(ul + cl, ur + cr)
    El = pl / (gamma - 1.0) + 0.5 * rl * ul * ul
    Er = pr / (gamma - 1.0) + 0.5 * rr * ur * ur
    fl0, fl1, fl2 = rl * ul, rl * ul * ul + pl, (El + pl) * ul
    fr0, fr1, fr2 = rr * ur, rr * ur * ur + pr, (Er + pr) * ur
    if sl >= 0.0:
        return fl0 * Af, fl1 * Af, fl2 * Af
    if sr <= 0.0:
        return fr0 * Af, fr1 * Af, fr2 * Af
    d = sr - sl
    f0 = (sr * fl0 - sl * fr0 + sl * sr * (rr - rl)) / d
    f1 = (sr * fl1 - sl * fr1 + sl * sr * (rr * ur - rl * ul)) / d
    f2 = (sr * fl2 - sl * fr2 + sl * sr * (Er - El)) / d
    return f0 * Af, f1 * Af, f2 * Af


@njit(cache=True, inline="always")
def _vacuum_left(rr, ur, pr, Af, gamma):
    """Flux at a face with vacuum on the left (z < 0) and gas on the right: the exact solution
    sampled at ξ = 0 (Toro 2009, §4.6)."""
    cr = math.sqrt(gamma * pr / rr)
    if ur + cr <= 0.0:                 # the fan's head u + c has left the face: the gas state itself
        rho, u, p = rr, ur, pr
    elif ur - 2.0 * cr / (gamma - 1.0) >= 0.0:
        return 0.0, 0.0, 0.0
    else:
        g = 2.0 / (gamma + 1.0) - (gamma - 1.0) / ((gamma + 1.0) * cr) * ur
        rho = rr * g ** (2.0 / (gamma - 1.0))
        u = 2.0 / (gamma + 1.0) * (-cr + 0.5 * (gamma - 1.0) * ur)
        p = pr * g ** (2.0 * gamma / (gamma - 1.0))
    E = p / (gamma - 1.0) + 0.5 * rho * u * u
    return rho * u * Af, (rho * u * u + p) * Af, (E + p) * u * Af


@njit(cache=True)
def advance_column(q, A_old, A_new, Af_old, Af_new, dz, dt, gamma, rho_floor, p_floor, open_mouth, out_p, vent):
    """Advance the column q = (n, 3) [ρA, ρuA, EA] over dt while the cell areas go A_old -> A_new
    (face areas Af, n + 1), sub-cycled at the gas CFL; out_p: the cell pressures at the end;
    vent[0] += the mass (kg), vent[1] += the energy (J) through the mouth. Returns the sub-steps."""
    n = q.shape[0]
    F = np.empty((n + 1, 3))
    t = 0.0
    nsub = 0
    while t < dt:
        s = 0.0 if dt == 0.0 else t / dt
        A = np.empty(n)
        for k in range(n):
            A[k] = A_old[k] + s * (A_new[k] - A_old[k])
        # wave speeds -> sub-step
        smax = 0.0
        for k in range(n):
            rho, u, p = _prim(q[k, 0], q[k, 1], q[k, 2], A[k], gamma)
            c = math.sqrt(gamma * max(p, p_floor) / max(rho, rho_floor))
            smax = max(smax, (abs(u) + c) / dz[k])
        h = min(dt - t, CFL_GAS / smax) if smax > 0 else dt - t
        sh = (t + h) / dt if dt > 0 else 1.0
        # faces
        for f in range(n + 1):
            Af = Af_old[f] + s * (Af_new[f] - Af_old[f])
            if f == 0:
                rr, ur, pr = _prim(q[0, 0], q[0, 1], q[0, 2], A[0], gamma)
                rr, pr = max(rr, rho_floor), max(pr, p_floor)
                if open_mouth:
                    F[f, 0], F[f, 1], F[f, 2] = _vacuum_left(rr, ur, pr, Af, gamma)
                else:   # a wall: the mirror state
                    F[f, 0], F[f, 1], F[f, 2] = _hll(rr, -ur, pr, rr, ur, pr, Af, gamma)
            elif f == n:
                rl, ul, pl = _prim(q[n - 1, 0], q[n - 1, 1], q[n - 1, 2], A[n - 1], gamma)
                rl, pl = max(rl, rho_floor), max(pl, p_floor)
                F[f, 0], F[f, 1], F[f, 2] = _hll(rl, ul, pl, rl, ul, pl, Af, gamma)
            else:
                rl, ul, pl = _prim(q[f - 1, 0], q[f - 1, 1], q[f - 1, 2], A[f - 1], gamma)
                rr, ur, pr = _prim(q[f, 0], q[f, 1], q[f, 2], A[f], gamma)
                F[f, 0], F[f, 1], F[f, 2] = _hll(max(rl, rho_floor), ul, max(pl, p_floor),
                                                 max(rr, rho_floor), ur, max(pr, p_floor), Af, gamma)
        vent[0] -= F[0, 0] * h
        vent[1] -= F[0, 2] * h
        for k in range(n):
            rho, u, p = _prim(q[k, 0], q[k, 1], q[k, 2], A[k], gamma)
            p = max(p, p_floor)
            Afl = Af_old[k] + s * (Af_new[k] - Af_old[k])
            Afr = Af_old[k + 1] + s * (Af_new[k + 1] - Af_old[k + 1])
            q[k, 0] -= h / dz[k] * (F[k + 1, 0] - F[k, 0])
            q[k, 1] -= h / dz[k] * (F[k + 1, 1] - F[k, 1]) - h * p * (Afr - Afl) / dz[k]
            q[k, 2] -= h / dz[k] * (F[k + 1, 2] - F[k, 2])
            # floors (the emptied mouth): keep a positive density and internal energy
            if q[k, 0] < rho_floor * A[k]:
                q[k, 0] = rho_floor * A[k]
            ke = 0.5 * q[k, 1] * q[k, 1] / q[k, 0]
            pk = max((gamma - 1.0) * (q[k, 2] - ke) / A[k], p_floor)
            # then the wall's motion over the sub-step, A -> A_end at fixed ρA: the exact adiabat
            # p' = p (A/A_end)^γ (split from the fluxes; the work p dA goes to the solid)
            Ae = A_old[k] + sh * (A_new[k] - A_old[k])
            pe = max(pk * (A[k] / Ae) ** gamma, p_floor)
            q[k, 2] = pe * Ae / (gamma - 1.0) + ke
        t += h
        nsub += 1
    for k in range(n):
        rho, u, p = _prim(q[k, 0], q[k, 1], q[k, 2], A_new[k], gamma)
        out_p[k] = max(p, p_floor)
    return nsub


class GasColumn:
    """The gas column on the wall segments: cells of reference length ``dz`` (n,), initial areas
    ``A0`` (n,) = π r_b(z_k)², pressures ``p0`` (n,) = ΔP(z_k), density ``rho0`` (the piston's ρ0),
    exponent ``gamma``; ``open_mouth`` False closes z = 0 (a wall: the slice's law exactly)."""

    def __init__(self, dz, A0, p0, rho0: float, gamma: float, open_mouth: bool = True):
        dz, A0, p0 = (np.ascontiguousarray(a, dtype=float) for a in (dz, A0, p0))
        if not (dz.ndim == 1 and dz.shape == A0.shape == p0.shape and len(dz) >= 1):
            raise InputError("GasColumn.dz", dz.shape, "cell lengths, areas and pressures of one shape (n,)")
        if np.any(~(dz > 0)) or np.any(~(A0 > 0)) or np.any(~(p0 >= 0)):
            raise InputError("GasColumn.p0", float(np.min(p0)), "positive lengths and areas, pressures >= 0")
        if not (gamma > 1.0 and rho0 > 0):
            raise InputError("GasColumn.gamma", gamma, "an adiabatic exponent > 1 (and a density > 0)")
        self.dz, self.gamma, self.rho0, self.open_mouth = dz, float(gamma), float(rho0), bool(open_mouth)
        self.rho_floor = 1e-9 * self.rho0
        self.p_floor = 1e-12 * max(float(np.max(p0)), 1.0)
        self.q = np.zeros((len(dz), 3))
        self.q[:, 0] = rho0 * A0
        self.q[:, 2] = np.maximum(p0, self.p_floor) / (gamma - 1.0) * A0
        self.A = A0.copy()
        self.mass0 = float(np.sum(self.q[:, 0] * dz))
        self.vented = np.zeros(2)             # mass (kg) and energy (J) out through the mouth
        self.energy0 = 0.0
        self.p = np.maximum(p0, self.p_floor).copy()
        self.n_sub = 0
        self.energy0 = self.energy()

    def pressure(self):
        return self.p

    def energy(self) -> float:
        """Total energy of the gas (J): Σ E A dz."""
        return float(np.sum(self.q[:, 2] * self.dz))

    def mass(self) -> float:
        return float(np.sum(self.q[:, 0] * self.dz))

    def advance(self, A_new, Af_old, Af_new, dt: float):
        """Advance over dt while the cell areas go from the current ones to ``A_new`` (face areas
        ``Af_old`` -> ``Af_new``); returns the new cell pressures."""
        A_new = np.ascontiguousarray(A_new, dtype=float)
        self.n_sub += advance_column(self.q, self.A, A_new, np.ascontiguousarray(Af_old, dtype=float),
                                     np.ascontiguousarray(Af_new, dtype=float), self.dz, float(dt), self.gamma,
                                     self.rho_floor, self.p_floor, self.open_mouth, self.p, self.vented)
        self.A = A_new.copy()
        return self.p
