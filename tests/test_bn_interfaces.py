"""The BN solver at two-material interfaces (issue #21), against exact solutions.

* Abgrall criterion: a stiffened-gas LiF slab in ideal gas at uniform p, u (periodic) keeps p
  and u uniform to round-off for 1000 steps, in both kernels;
* gas-driven waves: air at high pressure against water and against LiF, and two identical
  ideal gases with a volume-fraction jump, converge to the exact Riemann solution
  (continuum.bn.exact) with no overshoot;
* the water–air contact stays a few cells wide (THINC in α at interface faces);
* LiF at 50 GPa against air at 1 atm: the LiF-side contact pressure converges to p*; with a 1e-9
  trace the tension left in intact LiF is the contact's reflection of the release's start-up pulse
  (in the exact solution's own cell averages), and none is left with the start-up resolved
  (continuum.bn.resolved_start);
* relax() has no dimensional constant: a uniform gas at 0.1 Pa stays as it is, and a
  single-phase problem gives the same mixture whatever the split of the phases.

EOS: LiF γ = 2.68, π = 3.1057e10 Pa ([bn] of continuum/data/lif.toml); air γ = 1.4; water
γ = 4.4, π = 6e8 Pa (Saurel & Abgrall 1999, JCP 150, 425).
"""
import numpy as np
import pytest

from continuum.bn import BNConfig, BNSolver, StiffenedGas, mixture, resolved_start
from continuum.bn.exact import sample, star_state

AIR = StiffenedGas(1.4, 0.0)
WATER = StiffenedGas(4.4, 6.0e8)
LIF = StiffenedGas(2.68, 3.1057e10)
OUT = {"r_lo": "outflow", "r_hi": "outflow", "z_lo": "outflow", "z_hi": "outflow"}
PER = {"r_lo": "periodic", "r_hi": "periodic", "z_lo": "outflow", "z_hi": "outflow"}


def _tube(n, a, rho_s, rho_g, p, u, eos_s, eos_g, bc, kernel="numba", L=1.0):
    cfg = BNConfig(nr=n, nz=1, r_lo=0.0, r_hi=L, z_lo=0.0, z_hi=1.0, eos_s=eos_s, eos_g=eos_g, axisym=False,
                   bc=dict(bc), kernel=kernel)
    W = np.zeros((9, 1, n))
    W[0], W[1], W[5] = a, rho_s, rho_g
    W[2] = W[6] = u
    W[4] = W[8] = p
    return BNSolver(cfg, W)


@pytest.mark.parametrize("kernel", ["reference", "numba"])
def test_abgrall_lif_slab_in_gas_stays_uniform(kernel):
    # issue #21 problem 3 (grew 1.9e-10 -> 0.30 over 800 steps). Uniform p = 1 GPa, u = 500 m/s,
    # LiF slab (α_s = 1 − 1e-6) in air (α_s = 1e-6), 100 cells, periodic, MUSCL, SSP-RK2.
    n = 100
    x = (np.arange(n) + 0.5) / n
    slab = (x > 0.3) & (x < 0.7)
    s = _tube(n, np.where(slab, 1 - 1e-6, 1e-6), 2640.0, 1.2, 1e9, 500.0, LIF, AIR, PER, kernel, L=1e-3)
    for _ in range(1000):
        s.step()
    W, _ = s.prim()
    rho, p, u, _ = mixture(W)
    assert np.max(np.abs(W[0] - 0.5)) > 0.4            # the slab is still there (smeared, not gone)
    # mixture p, u: round-off of the total-energy scheme (measured 4.6e-14, 3.3e-14)
    assert np.max(np.abs(p / 1e9 - 1)) < 1e-12
    assert np.max(np.abs(u / 500 - 1)) < 1e-12
    assert np.max(np.abs(W[2] / 500 - 1)) < 1e-12 and np.max(np.abs(W[6] / 500 - 1)) < 1e-12
    # each phase's own pressure: the trace phase's p = (γ−1)(αE)/α − γπ carries the round-off of
    # α_g = 1 − α_s (ε = 2.2e-16 of 1) relative to α_g = 1e-6, i.e. a bound ~ ε/α_min = 2.2e-10
    # (measured: solid 6e-14, trace gas in the slab 7.5e-11)
    assert np.max(np.abs(W[4] / 1e9 - 1)) < 1e-12
    assert np.max(np.abs(W[8] / 1e9 - 1)) < 2.2e-10


def _riemann(n, left, right, eos_l, eos_r, t, kernel="numba", eps=1e-6, x0=0.5):
    """Material-interface Riemann problem: phase g (eos_l = AIR) on the left, phase s on the right
    (or a uniform split for identical gases); returns x, W, solver."""
    x = (np.arange(n) + 0.5) / n
    xl = x < x0
    a = np.where(xl, eps, 1 - eps)
    cfg = BNConfig(nr=n, nz=1, r_lo=0.0, r_hi=1.0, z_lo=0.0, z_hi=1.0, eos_s=eos_r, eos_g=eos_l, axisym=False,
                   bc=dict(OUT), kernel=kernel)
    W = np.zeros((9, 1, n))
    W[0] = a
    W[1] = right[0]
    W[5] = left[0]
    W[4] = W[8] = np.where(xl, left[2], right[2])
    s = BNSolver(cfg, W)
    s.run(t)
    Wf, _ = s.prim()
    return x, Wf, s


def _l1(x, W, t, left, right, eos_l, eos_r, x0=0.5):
    rho, p, u, _ = mixture(W)
    re, ue, pe, _ = sample(x, t, x0, left, right, eos_l, eos_r)
    return (np.mean(np.abs(rho[0] - re)) / np.max(re), np.mean(np.abs(p[0] - pe)) / np.max(pe),
            np.mean(np.abs(u[0] - ue)) / np.max(np.abs(ue)), p.max() / max(left[2], right[2]))


GAS_DRIVEN = {
    # air at 1 GPa (50 kg/m3) drives water at 1 bar: p* = 0.899 GPa, u* = 399 m/s
    "air->water": ((50.0, 0.0, 1e9), (1000.0, 0.0, 1e5), AIR, WATER, 2.5e-5),
    # air at 1 GPa drives LiF at 1 bar: p* = 0.983 GPa, u* = 65.6 m/s
    "air->LiF": ((50.0, 0.0, 1e9), (2640.0, 0.0, 1e5), AIR, LIF, 1.5e-5),
}


@pytest.mark.parametrize("case", sorted(GAS_DRIVEN))
def test_gas_driven_tube_converges_to_exact(case):
    # issue #21 problem 1: these exploded in one step (max p 5e2 ... 1.4e6 x the driving pressure)
    left, right, el, er, t = GAS_DRIVEN[case]
    ns = (100, 200, 400)
    errs = []
    for n in ns:
        x, W, s = _riemann(n, left, right, el, er, t)
        errs.append(_l1(x, W, t, left, right, el, er))
        assert s.n_fixes == 0
    e_rho, e_p, e_u, pmax = (np.array(v) for v in zip(*errs))
    order_p = -np.polyfit(np.log(ns), np.log(e_p), 1)[0]
    order_u = -np.polyfit(np.log(ns), np.log(e_u), 1)[0]
    print(case, "L1 rho", e_rho, "p", e_p, "u", e_u, "orders p, u", order_p, order_u, "max p / p_drive", pmax)
    assert np.all(pmax < 1.02)                           # no overshoot of the driving pressure
    assert np.all(np.diff(e_p) < 0) and np.all(np.diff(e_u) < 0)
    assert order_p > 0.6 and order_u > 0.6
    assert e_p[-1] < 0.015 and e_u[-1] < 0.015


def test_identical_gases_with_volume_fraction_jump_are_sod():
    # issue #21 problem 1: two identical ideal gases, the driving one in phase g (α_g = 1 − 1e-6)
    # against phase s (α_s = 1 − 1e-6), Sod's states: the mixture is Sod's single-gas solution
    # (was: 1.35–1.57 x overshoot, L1(p) 0.4 not converging, hundreds of positivity fixes)
    left, right = (1.0, 0.0, 1.0), (0.125, 0.0, 0.1)
    ns = (100, 200, 400)
    errs = []
    for n in ns:
        x, W, s = _riemann(n, left, right, AIR, AIR, 0.2)
        errs.append(_l1(x, W, 0.2, left, right, AIR, AIR))
        assert s.n_fixes == 0
    e_rho, e_p, e_u, pmax = (np.array(v) for v in zip(*errs))
    order = -np.polyfit(np.log(ns), np.log(e_p), 1)[0]
    print("identical gases: L1 rho", e_rho, "p", e_p, "u", e_u, "order", order, "max p", pmax)
    # measured at 100/200/400: L1(p) 6.5e-3, 3.2e-3, 1.6e-3 (order 1.0)
    assert np.all(pmax < 1.0 + 1e-9)
    assert np.all(np.diff(e_p) < 0) and order > 0.8
    assert e_rho[-1] < 0.004 and e_p[-1] < 0.004


def test_water_air_interface_stays_sharp():
    # issue #21 problem 5: the water–air contact of the Saurel & Abgrall (1999) tube smeared like
    # first order, 26 cells (5–95 % of α) at 800 and 60 at 3200; THINC in α at the interface
    # faces (continuum.bn.reference.thinc): measured 3 and 2 cells, L1(ρ)/1000 1.3e-3, 3.0e-4
    L, x0, t = 1.0, 0.7, 229e-6
    wl, ar = (1000.0, 0.0, 1e9), (50.0, 0.0, 1e5)
    for n, wmax, emax in ((800, 4, 2e-3), (3200, 4, 5e-4)):
        x = (np.arange(n) + 0.5) * L / n
        cfg = BNConfig(nr=n, nz=1, r_lo=0.0, r_hi=L, z_lo=0.0, z_hi=1.0, eos_s=WATER, eos_g=AIR, axisym=False,
                       bc=dict(OUT))
        W = np.zeros((9, 1, n))
        lft = x < x0
        W[0] = np.where(lft, 1 - 1e-6, 1e-6)
        W[1] = np.where(lft, 1000.0, 1000.0)
        W[5] = 50.0
        W[4] = W[8] = np.where(lft, 1e9, 1e5)
        s = BNSolver(cfg, W)
        s.run(t)
        Wf, _ = s.prim()
        a = Wf[0, 0]
        width = int(np.sum((a > 0.05) & (a < 0.95)))
        rho_ex, _, _, _ = sample(x, t, x0, wl, ar, WATER, AIR)
        rho = a * Wf[1, 0] + (1 - a) * Wf[5, 0]
        e = np.mean(np.abs(rho - rho_ex)) / 1000.0
        print(n, "interface width", width, "cells; L1(rho)/1000", e)
        assert width <= wmax and e < emax


def test_uniform_gas_at_a_tenth_of_a_pascal_stays_as_it_is():
    # issue #21 problem 4: relax() held any cell with α_g < 1e-3 and p_s < 1 kPa as "solid under
    # tension" and pinned its gas at 1 kPa (p_s = 0.09999, p_g = 1000 after one step)
    n = 20
    s = _tube(n, 1 - 1e-6, 1e-6, 1e-6, 0.1, 0.0, AIR, AIR, PER)
    for _ in range(20):
        s.step()
    W, _ = s.prim()
    assert np.max(np.abs(W[4] / 0.1 - 1)) < 1e-13 and np.max(np.abs(W[8] / 0.1 - 1)) < 1e-13
    assert np.max(np.abs(W[0] - (1 - 1e-6))) < 1e-15


def test_single_phase_result_independent_of_the_phase_split():
    # issue #21 problem 4: the same gas in both phases, Sod, split α_s = 1 − 1e-6, 0.5, 0.2:
    # the mixture agrees to round-off (the split differed by 1e-6 in ρ)
    left, right = (1.0, 0.0, 1.0), (0.125, 0.0, 0.1)
    n = 200
    x = (np.arange(n) + 0.5) / n
    out = []
    for a in (1 - 1e-6, 0.5, 0.2):
        cfg = BNConfig(nr=n, nz=1, r_lo=0.0, r_hi=1.0, z_lo=0.0, z_hi=1.0, eos_s=AIR, eos_g=AIR, axisym=False,
                       bc=dict(OUT))
        W = np.zeros((9, 1, n))
        W[0] = a
        for b in (1, 5):
            W[b] = np.where(x < 0.5, left[0], right[0])
            W[b + 3] = np.where(x < 0.5, left[2], right[2])
        s = BNSolver(cfg, W)
        for _ in range(150):
            s.step()
        Wf, _ = s.prim()
        out.append(np.array(mixture(Wf)[:3]))
    for o in out[1:]:
        d = np.max(np.abs(o - out[0]), axis=(1, 2)) / np.max(np.abs(out[0]), axis=(1, 2))
        print("split difference rho, p, u:", d)
        assert np.all(d < 1e-12)


def test_lif_air_contact_pressure_converges_without_tension():
    # issue #21 problem 2: LiF at 50 GPa against air at 1 atm (exact p* = 11.54 MPa, u* = 2803.4
    # m/s; the LiF release reaches p* only 1 m/s below its escape velocity, so 1 MPa of p* is
    # 0.08 m/s of LiF velocity). The LiF side released to 0 - 1.8 MPa and did not improve from 800
    # to 3200 cells.
    # Now (1e-6 gas trace): the LiF at the contact (the 3 cells before it with α_s > 0.99) is at
    # +0.96 % at 800 cells, +0.26 % at 3200 (the contact star pressure); intact LiF never in tension
    # at the end (min p_s 3.4 / 4.9 MPa).
    # NOT met: the LiF plateau 8 - 48 cells behind the contact (the window below) is +10.2 % at 800
    # cells (+0.37 % at 3200). Why (measured, docs/BN_CALIBRATION.md "LiF–air contact"): the contact
    # pressure has a start-up, self-similar in t/Δx — at 800 cells 1.8, 4.2, 6.6, 9.8, 11.3, 12.3,
    # 12.0, 11.7 MPa at t = 5, 10, ..., 40 µs, at 1600 cells the same values at half the times —
    # while the shocked-air layer between contact and air shock (growing at S − u* ≈ 560 m/s) spans
    # fewer than ≈ 10 cells; the LiF releases along its isentrope at that contact pressure and keeps
    # the history as left-going waves (Z_mix ≈ 6.5e6 Pa s/m: the trace gas, expanded ×400 from 50
    # GPa, dominates the plateau's compressibility), so the plateau is not uniform at 800 cells
    # (3.5 - 8 MPa far from the contact, 13.7 MPa behind a wave front 0.064 from it). The window
    # is not in the smeared contact (3 cells wide); THINC and the relaxation are not the cause (first
    # order: contact at 2.75 MPa; a trace gas density of 1000 instead of 1.2 kg/m3: the same to 4 digits).
    left, right = (2640.0, 0.0, 50e9), (1.2, 0.0, 1.01325e5)
    ps_, us_ = star_state(left, right, LIF, AIR)
    assert abs(ps_ / 11.54e6 - 1) < 1e-3 and abs(us_ - 2803.4) < 0.1
    t = 4e-5
    errs, errc = [], []
    for n in (800, 3200):
        x = (np.arange(n) + 0.5) / n
        xl = x < 0.5
        cfg = BNConfig(nr=n, nz=1, r_lo=0.0, r_hi=1.0, z_lo=0.0, z_hi=1.0, eos_s=LIF, eos_g=AIR, axisym=False,
                       bc=dict(OUT))
        W = np.zeros((9, 1, n))
        W[0] = np.where(xl, 1 - 1e-6, 1e-6)
        W[1], W[5] = 2640.0, 1.2
        W[4] = W[8] = np.where(xl, left[2], right[2])
        s = BNSolver(cfg, W)
        s.run(t)
        Wf, _ = s.prim()
        _, p, _, _ = mixture(Wf)
        xc = 0.5 + us_ * t
        near = (x > xc - 0.06) & (x < xc - 0.01)        # LiF star state behind the contact
        errs.append(abs(p[0, near].mean() / ps_ - 1))
        ic = int(np.nonzero(Wf[0, 0] > 0.99)[0].max())  # last LiF cell before the contact
        errc.append(abs(p[0, ic - 2:ic + 1].mean() / ps_ - 1))
        assert Wf[4, 0][Wf[0, 0] > 0.5].min() > 0.0      # no tension in intact LiF
        assert s.n_fixes == 0
    print("LiF-air contact: relative error of p* at the contact", errc, "and in the plateau window", errs,
          "at 800, 3200 cells")
    assert errc[0] < 0.02 and errc[1] < 0.01 and errc[1] < errc[0]
    assert errs[1] < 0.01 and errs[1] < 0.2 * errs[0]


def _lif_isentrope_density(p):
    """LiF density on the isentrope of its 50 GPa, 2640 kg/m3 state at pressure p."""
    return 2640.0 * ((p + LIF.pinf) / (50e9 + LIF.pinf)) ** (1 / LIF.gamma)


def _tube_run(n, eps, lif, rho, u, p, t0, t_end):
    """The LiF | air tube's BN run from cell states (``lif``: the cells that are LiF, the other phase a
    1e-`eps` trace; the trace LiF on the air side on the LiF's 50 GPa isentrope at p): (most negative
    p_s of intact LiF (α_s > 0.5) over the run, the same at t_end)."""
    s = _tube(n, np.where(lif, 1 - eps, eps), np.where(lif, rho, _lif_isentrope_density(p)), np.where(lif, 1.2, rho),
              p, u, LIF, AIR, OUT)
    s.t = t0
    pmin = [np.inf]

    def low(sol):
        Wv = sol.prim_view()
        pmin[0] = min(pmin[0], float(Wv[4, 0][Wv[0, 0] > 0.5].min()))
    s.run(t_end, callback=low)
    Wv = s.prim_view()
    return pmin[0], float(Wv[4, 0][Wv[0, 0] > 0.5].min())


def _lif_air_tube_min_ps(n, eps, t0, t_end, fresh_lif=False):
    """LiF 50 GPa | air 1 atm (1e-`eps` trace), started at t0 from the exact solution sampled at the
    cell centres (t0 = 0: the discontinuity); ``fresh_lif``: the LiF left of the exact contact put
    back at its initial state (the air layer resolved, the LiF release from a discontinuity).
    Returns the most negative p_s of intact LiF (α_s > 0.5) over the run."""
    left, right = (2640.0, 0.0, 50e9), (1.2, 0.0, 1.01325e5)
    x = (np.arange(n) + 0.5) / n
    rho, u, p, side = sample(x, t0, 0.5, left, right, LIF, AIR) if t0 > 0 else (
        np.where(x < 0.5, 2640.0, 1.2), 0 * x, np.where(x < 0.5, 50e9, 1.01325e5), (x > 0.5).astype(int))
    lif = side == 0
    if fresh_lif:
        lif = x < 0.5 + star_state(left, right, LIF, AIR)[1] * t0
        rho, u, p = np.where(lif, 2640.0, rho), np.where(lif, 0.0, u), np.where(lif, 50e9, p)
    return _tube_run(n, eps, lif, rho, u, p, t0, t_end)[0]


def test_lif_air_tension_with_a_1e9_trace_is_the_start_up_of_the_lif_release():
    # issue #21 (B), diagnosis (docs/BN_CALIBRATION.md "Tension in intact LiF with a 1e-9 gas
    # trace"): the same tube started from the exact solution at t0 = 5 us (the LiF fan over 36
    # cells at 800, 72 at 1600) never puts intact LiF into tension (measured min p_s 9.3 / 9.2
    # MPa, exact p* = 11.5 MPa), also with the air in front of the contact put back at rest
    # (1.7 MPa); with the LiF side put back to its initial discontinuity (the air layer resolved)
    # the tension is there again (-134 MPa, as from t = 0: -137). ~10 s
    assert _lif_air_tube_min_ps(800, 1e-9, 5e-6, 40e-6) > 5e6
    assert _lif_air_tube_min_ps(1600, 1e-9, 2.5e-6, 40e-6) > 5e6
    assert _lif_air_tube_min_ps(800, 1e-9, 5e-6, 40e-6, fresh_lif=True) < -50e6


def _lif_release_end(n, eps, single):
    """The LiF 50 GPa release of the LiF | air tube from its discontinuity: (most negative p_s of intact
    LiF over the run, the same at t = 40 µs). ``single``: the same release with no interface — the right
    state is LiF on the release isentrope at the exact (p*, u*), so the exact solution is the bare fan."""
    left, right = (2640.0, 0.0, 50e9), (1.2, 0.0, 1.01325e5)
    ps, us = star_state(left, right, LIF, AIR)[:2]
    x = (np.arange(n) + 0.5) / n
    rho_star = _lif_isentrope_density(ps)
    lif = np.ones(n, bool) if single else x < 0.5
    rho = np.where(x < 0.5, 2640.0, rho_star if single else 1.2)
    u = np.where(x < 0.5, 0.0, us if single else 0.0)
    p = np.where(x < 0.5, 50e9, ps if single else 1.01325e5)
    return (*_tube_run(n, eps, lif, rho, u, p, 0.0, 40e-6), ps)


def test_the_release_start_up_tension_is_the_scheme_s_and_leaves_the_bare_fan_exact():
    # issue #21 (B): the same 50 GPa -> p* release with NO interface (single material, 1e-9 trace) also
    # goes through a start-up tension, self-similar in t/dx (measured min p_s -101.3 / -101.4 / -101.4 MPa
    # at 800 / 1600 / 3200 cells; LiF | air -137.5 / -137.2 / -137.1), so "no tension at any time" is not a
    # target for this scheme; but the bare fan's start-up leaves: at 40 us its intact LiF is at p* (11.54
    # MPa) to 0.1 %. ~2 s
    pmin, pend, ps = _lif_release_end(800, 1e-9, single=True)
    assert pmin < -50e6
    assert abs(pend - ps) < 1e-3 * ps


def _tension_area(s, n, ps, us, t):
    """(most negative p_s of intact LiF at the end, ∫ min(p_s − p*, 0) dx over intact LiF more than 0.02
    behind the exact contact: the area of the tension pulse, Pa m)."""
    W = s.prim_view()
    x = (np.arange(n) + 0.5) / n
    lif = (W[0, 0] > 0.5) & (x < 0.5 + us * t - 0.02)
    return float(W[4, 0][W[0, 0] > 0.5].min()), float(np.sum(np.minimum(W[4, 0][lif] - ps, 0.0)) / n)


def _lif_air_from_cell_averages(n, t0, eps=1e-9, t_end=40e-6, K=2000):
    """The LiF | air tube started at t0 from the exact solution's *cell averages* (mass, momentum and
    energy of each material averaged over each cell on K sub-points; a cell holding both materials gets
    α_s = its LiF length fraction): the conservative projection a cell-average scheme holds at best
    (Godunov's exact-flux scheme holds it after its first step). Returns (p_s end, tension area)."""
    left, right = (2640.0, 0.0, 50e9), (1.2, 0.0, 1.01325e5)
    ps, us = star_state(left, right, LIF, AIR)[:2]
    xs = (np.arange(n)[:, None] + (np.arange(K)[None, :] + 0.5) / K) / n
    rho, u, p, side = (v.reshape(n, K) for v in sample(xs.ravel(), t0, 0.5, left, right, LIF, AIR))
    ph = []
    for k, e in ((0, LIF), (1, AIR)):
        w = side == k
        cnt = np.maximum(w.sum(1), 1)
        m = np.sum(np.where(w, rho, 0.0), 1) / cnt
        m = np.where(w.any(1), m, 1.0)
        uk = np.sum(np.where(w, rho * u, 0.0), 1) / cnt / m
        E = np.sum(np.where(w, e.rho_e(p) + 0.5 * rho * u * u, 0.0), 1) / cnt
        ph.append((w.mean(1), m, uk, e.pressure(E - 0.5 * m * uk * uk)))
    (fs, rs, u_s, p_s), (_, rg, ug, pg) = ph
    has_s, has_g = fs > 0, fs < 1    # a trace phase at the other's p, u (the tube's trace densities)
    W = np.zeros((9, 1, n))
    W[0] = np.clip(fs, eps, 1 - eps)
    W[4], W[8] = np.where(has_s, p_s, pg), np.where(has_g, pg, p_s)
    W[2], W[6] = np.where(has_s, u_s, ug), np.where(has_g, ug, u_s)
    W[1], W[5] = np.where(has_s, rs, _lif_isentrope_density(W[4, 0])), np.where(has_g, rg, 1.2)
    cfg = BNConfig(nr=n, nz=1, r_lo=0.0, r_hi=1.0, z_lo=0.0, z_hi=1.0, eos_s=LIF, eos_g=AIR, axisym=False,
                   bc=dict(OUT))
    s = BNSolver(cfg, W)
    s.t = t0
    s.run(t_end)
    return _tension_area(s, n, ps, us, t_end)


def test_lif_air_tension_is_the_contact_s_reflection_of_the_release_start_up_pulse():
    # issue #21 (B), cause (docs/BN_CALIBRATION.md "Tension in intact LiF with a 1e-9 gas trace"): the
    # start-up of the release emits a right-going compression pulse (bare fan: +181 MPa, Δp = +Z Δu, at
    # u* + c* at 40 us, area ∝ Δx) that a low-impedance contact reflects as a tension pulse (Δp = −Z Δu),
    # which runs left with the fan's tail (both C− characteristics of the star state). Measured with the
    # right state replaced by a phase g of LiF's EOS at the exact (p*, u*) and density ρ*/k (impedance Z*/√k,
    # reflection coefficient R = (1 − √k)/(1 + √k); the exact solution is the bare fan for every k, with
    # the same α jump): end p_s 11.66 / 1.54 / −12.07 / −25.44 MPa for k = 1 / 4 / 16 / 100 (R = 0, −1/3,
    # −0.6, −0.82); air: −37.7. ~3 s
    left, right = (2640.0, 0.0, 50e9), (1.2, 0.0, 1.01325e5)
    ps, us = star_state(left, right, LIF, AIR)[:2]
    n = 800
    x = (np.arange(n) + 0.5) / n
    lif = x < 0.5
    rho_star = _lif_isentrope_density(ps)
    end = []
    for k in (1.0, 4.0, 16.0, 100.0):
        s = _tube(n, np.where(lif, 1 - 1e-9, 1e-9), np.where(lif, 2640.0, rho_star), np.where(lif, 1.2, rho_star / k),
                  np.where(lif, 50e9, ps), np.where(lif, 0.0, us), LIF, LIF, OUT)
        s.run(40e-6)
        end.append(_tension_area(s, n, ps, us, 40e-6)[0])
    print("end p_s of intact LiF for k = 1, 4, 16, 100:", end)
    assert abs(end[0] / ps - 1) < 0.02                 # R = 0: no pulse comes back, the LiF is at p*
    assert np.all(np.diff(end) < -5e6) and end[-1] < -15e6


def test_lif_air_tension_is_in_the_exact_solution_s_own_cell_averages():
    # issue #21 (B): the tension pulse is not the scheme's flux, relaxation or non-conservative terms:
    # started from the exact solution's 800-cell averages at the time of the scheme's first step
    # (0.4 Δx / c0; what Godunov's exact-flux scheme holds then), the tube ends with the same tension as
    # from the discontinuity (measured −38.2 vs −37.7 MPa at 40 us, tension areas −2.03e6 vs −2.06e6 Pa m);
    # from the averages at 1 us (fan over 4 cells) still −31.8; at 5 us (fan over 21 cells) none (+8.5 MPa,
    # p* = 11.5). The area of the pulse is ∝ Δx (−2.06e6, −0.95e6 at 800, 1600 cells from the
    # discontinuity), its peak decays only by numerical diffusion. ~6 s
    left, right = (2640.0, 0.0, 50e9), (1.2, 0.0, 1.01325e5)
    ps, us = star_state(left, right, LIF, AIR)[:2]
    c0 = np.sqrt(LIF.gamma * (50e9 + LIF.pinf) / 2640.0)
    out = {}
    for n in (800, 1600):
        x = (np.arange(n) + 0.5) / n
        s = _tube(n, np.where(x < 0.5, 1 - 1e-9, 1e-9), 2640.0, 1.2, np.where(x < 0.5, 50e9, 1.01325e5), 0.0, LIF, AIR,
                  OUT)
        s.run(40e-6)
        out[n] = _tension_area(s, n, ps, us, 40e-6)
    pe1, a1 = _lif_air_from_cell_averages(800, 0.4 / 800 / c0)
    pe2, _ = _lif_air_from_cell_averages(800, 1e-6)
    pe3, _ = _lif_air_from_cell_averages(800, 5e-6)
    print("from the discontinuity (800, 1600):", out, "from the exact averages at step 1:", pe1, a1, "1 us:", pe2,
          "5 us:", pe3)
    assert out[800][0] < -30e6
    assert abs(pe1 / out[800][0] - 1) < 0.05 and abs(a1 / out[800][1] - 1) < 0.05
    assert pe2 < -20e6 and pe3 > 0.5 * ps
    assert 1.8 < out[800][1] / out[1600][1] < 2.6


def test_lif_air_contact_with_a_resolved_start_up_leaves_no_tension_with_a_1e9_trace():
    # issue #21 (B), the fix: the start-up of the release resolved (continuum.bn.resolved_start: the first
    # 32 crossings of the fastest wave's cell, 4.4 us here, on a grid 8x finer, then restricted
    # conservatively). The same tube started from the discontinuity on the 800 cells ends at -37.7 MPa and
    # cannot do better (the test above: the exact solution's own averages give it). Measured: +7.64 MPa at
    # 800 cells (+7.77 at 1600; with the 1e-6 trace +6.62 instead of +3.44), both kernels the same.
    # Mass and energy are conserved through the restriction (no wave has reached the ends). ~4 s
    left, right = (2640.0, 0.0, 50e9), (1.2, 0.0, 1.01325e5)
    ps, us = star_state(left, right, LIF, AIR)[:2]
    n = 800
    x = (np.arange(n) + 0.5) / n
    cfg = BNConfig(nr=n, nz=1, r_lo=0.0, r_hi=1.0, z_lo=0.0, z_hi=1.0, eos_s=LIF, eos_g=AIR, axisym=False, bc=dict(OUT))
    W = np.zeros((9, 1, n))
    W[0] = np.where(x < 0.5, 1 - 1e-9, 1e-9)
    W[1], W[5] = 2640.0, 1.2
    W[4] = W[8] = np.where(x < 0.5, 50e9, 1.01325e5)
    T0 = BNSolver(cfg, W).totals()
    s = resolved_start(cfg, W)
    T1 = s.totals()
    c0 = np.sqrt(LIF.gamma * (50e9 + LIF.pinf) / 2640.0)
    assert abs(s.t / (32 / (c0 * n + c0 * 1.0)) - 1) < 1e-12   # the CFL rate: (|u| + c)/Δx + (|u| + c)/Δz, Δz = 1
    assert abs(T1[0] / T0[0] - 1) < 1e-14 and abs(T1[3] / T0[3] - 1) < 1e-14
    s.run(40e-6)
    pend = _tension_area(s, n, ps, us, 40e-6)[0]
    print("resolved start-up: end p_s of intact LiF", pend, "p*", ps)
    assert 0.0 < pend < ps and s.n_fixes == 0


def test_resolved_start_restricts_conservatively_in_axisymmetric_2d():
    # the restriction of continuum.bn.resolved_start weights the fine cells by their volume r dr dz: a
    # closed axisymmetric box (axis, walls) with a pressure and volume-fraction jump keeps its mass and
    # energy to round-off through the refined start and the restriction (an unweighted average would not)
    nz, nr = 4, 6
    cfg = BNConfig(nr=nr, nz=nz, r_lo=0.0, r_hi=1e-3, z_lo=0.0, z_hi=1e-3, eos_s=LIF, eos_g=AIR, axisym=True,
                   bc={"r_lo": "axis", "r_hi": "wall", "z_lo": "wall", "z_hi": "wall"}, kernel="reference")
    W = np.zeros((9, nz, nr))
    inner = (np.arange(nr) < 3)[None, :] & (np.arange(nz) < 2)[:, None]
    W[0] = np.where(inner, 1 - 1e-6, 0.3)
    W[1], W[5] = 2640.0, 1.2
    W[4] = W[8] = np.where(inner, 1e9, 1e5)
    T0 = BNSolver(cfg, W).totals()
    s = resolved_start(cfg, W, refine=2, crossings=2.0)
    T1 = s.totals()
    assert s.t > 0 and s.U.shape == (9, nz, nr)
    assert abs(T1[0] / T0[0] - 1) < 1e-13 and abs(T1[3] / T0[3] - 1) < 1e-13
