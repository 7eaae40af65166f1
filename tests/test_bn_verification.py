"""Verification of the Baer–Nunziato solver (continuum/bn) against exact solutions.

* single-phase limit: Sod (ideal gas) and the stiffened-gas water–air shock tube vs the
  exact Riemann solution (continuum.bn.exact), L1 errors and the observed order (log-log fit);
* a BN Riemann problem with uniform α (the phases decouple: two exact Euler solutions);
* a BN Riemann problem with an α jump vs a very fine reference run (self-convergence);
* uniform p, u across an α (and ρ) jump preserved to round-off, in (r, z);
* a uniform flow stays uniform in (r, z); a cylindrical blast stays cylindrical;
* mass, momentum, energy conserved to round-off in closed / periodic boxes.
"""
import numpy as np
import pytest

from continuum.bn import BNConfig, BNSolver, StiffenedGas
from continuum.bn.exact import sample

AIR = StiffenedGas(1.4, 0.0)
WATER = StiffenedGas(4.4, 6.0e8)   # Saurel & Abgrall 1999 water–air shock tube EOS
EPS = 1e-8
OUT = {"r_lo": "outflow", "r_hi": "outflow", "z_lo": "outflow", "z_hi": "outflow"}


def tube(n, left, right, x0, t, eos_s, eos_g, a_left, a_right, relax=True, L=1.0, kernel="numba"):
    cfg = BNConfig(nr=n, nz=1, r_lo=0.0, r_hi=L, z_lo=0.0, z_hi=1.0, eos_s=eos_s, eos_g=eos_g,
                   axisym=False, bc=dict(OUT), relax_velocity=relax, relax_pressure=relax, kernel=kernel)
    x = (np.arange(n) + 0.5) * L / n
    lft = x < x0
    W = np.zeros((9, 1, n))
    W[0] = np.where(lft, a_left, a_right)
    for b, (sl, sr) in ((1, (left[0], right[0])), (5, (left[1], right[1]))):
        W[b] = np.where(lft, sl[0], sr[0])
        W[b + 1] = np.where(lft, sl[1], sr[1])
        W[b + 3] = np.where(lft, sl[2], sr[2])
    s = BNSolver(cfg, W)
    s.run(t)
    Wf, _ = s.prim()
    return x, Wf[:, 0, :], s


def slope(ns, errs):
    return -np.polyfit(np.log(ns), np.log(errs), 1)[0]


def test_sod_single_phase_limit_converges_to_exact():
    ns = [100, 200, 400]
    errs = []
    for n in ns:
        st = (1.0, 0.0, 1.0), (0.125, 0.0, 0.1)
        x, W, s = tube(n, (st[0], st[0]), (st[1], st[1]), 0.5, 0.2, AIR, AIR, 1 - EPS, 1 - EPS)
        rho, u, p, _ = sample(x, 0.2, 0.5, st[0], st[1], AIR, AIR)
        errs.append(np.mean(np.abs(W[1] - rho)))
        assert s.n_fixes == 0
    order = slope(ns, errs)
    print("Sod L1(rho):", errs, "order", order)
    assert errs[-1] < 3e-3          # measured 2.4e-3 at 400 cells
    assert 0.6 < order < 1.3   # discontinuities limit MUSCL to ~first order in L1


def test_water_air_shock_tube_converges_to_exact():
    # Saurel & Abgrall 1999 (JCP 150, 425) §5: water (1e9 Pa, 1000 kg/m3) | air (1e5 Pa, 50 kg/m3)
    L, x0, t = 1.0, 0.7, 229e-6
    wl, ar = (1000.0, 0.0, 1e9), (50.0, 0.0, 1e5)
    ns = [100, 200, 400]
    errs = []
    for n in ns:
        # phase s = water (present on the left), phase g = air (present on the right)
        x, W, s = tube(n, (wl, (50.0, 0.0, 1e9)), ((1000.0, 0.0, 1e5), ar), x0, t, WATER, AIR,
                       1 - 1e-6, 1e-6)
        rho_ex, u_ex, p_ex, side = sample(x, t, x0, wl, ar, WATER, AIR)
        rho_mix = W[0] * W[1] + (1 - W[0]) * W[5]
        p_mix = W[0] * W[4] + (1 - W[0]) * W[8]
        errs.append((np.mean(np.abs(rho_mix - rho_ex)) / 1000.0, np.mean(np.abs(p_mix - p_ex)) / 1e9))
    e_rho = [e[0] for e in errs]
    e_p = [e[1] for e in errs]
    print("water-air L1 rho/1000:", e_rho, "p/1e9:", e_p, slope(ns, e_rho), slope(ns, e_p))
    # measured (400 cells): L1(rho)/1000 = 2.3e-3, L1(p)/1e9 = 2.3e-3; orders 0.9 (rho; THINC
    # keeps the water-air contact 2-3 cells wide; 6.2e-3 and 0.7 before) and 1.0 (p)
    assert e_rho[-1] < 8e-3 and e_p[-1] < 4e-3
    assert slope(ns, e_rho) > 0.5 and slope(ns, e_p) > 0.7


def test_bn_riemann_uniform_alpha_decouples_into_two_exact_solutions():
    # Without relaxation and with α uniform, the nozzling terms vanish: each phase solves its
    # own Euler Riemann problem (a check of the unrelaxed 7-equation fluxes).
    sl, sr = (1.0, 0.0, 1.0), (0.125, 0.0, 0.1)
    gl, gr = (0.5, 0.2, 0.4), (1.0, -0.3, 1.2)
    gas2 = StiffenedGas(1.6, 0.0)
    n = 400
    x, W, s = tube(n, (sl, gl), (sr, gr), 0.5, 0.15, AIR, gas2, 0.6, 0.6, relax=False)
    r1, u1, p1, _ = sample(x, 0.15, 0.5, sl, sr, AIR, AIR)
    r2, u2, p2, _ = sample(x, 0.15, 0.5, gl, gr, gas2, gas2)
    assert np.max(np.abs(W[0] - 0.6)) < 1e-13
    assert np.mean(np.abs(W[1] - r1)) < 3e-3
    assert np.mean(np.abs(W[4] - p1)) < 3e-3
    assert np.mean(np.abs(W[5] - r2)) < 3e-3
    assert np.mean(np.abs(W[8] - p2)) < 3e-3


def test_bn_riemann_alpha_jump_self_convergence():
    # A BN Riemann problem with a solid-contact α jump and unequal phase pressures
    # (the kind of test of Schwendeman, Wahle & Kapila 2006, §6), with instantaneous relaxation.
    # No closed form: compare with a 1600-cell reference run and fit the order.
    sl, sr = (2.0, 0.0, 2.0), (1.0, 0.0, 1.0)
    gl, gr = (1.0, 0.0, 1.0), (0.5, 0.0, 0.5)
    gas2 = StiffenedGas(1.6, 0.0)
    ref = tube(1600, (sl, gl), (sr, gr), 0.5, 0.15, AIR, gas2, 0.8, 0.3)
    xr, Wr = ref[0], ref[1]
    ns = [100, 200, 400]
    errs = []
    for n in ns:
        x, W, s = tube(n, (sl, gl), (sr, gr), 0.5, 0.15, AIR, gas2, 0.8, 0.3)
        k = 1600 // n
        coarse_ref = Wr.reshape(9, n, k).mean(axis=2)
        errs.append(np.mean(np.abs(W[0] - coarse_ref[0])) + np.mean(np.abs(W[4] - coarse_ref[4])))
    order = slope(ns, errs)
    print("BN alpha-jump self-convergence:", errs, order)
    assert order > 0.5
    assert errs[-1] < 1e-2


def _box(nr, nz, W, axisym, bc, relax=True, eos_s=WATER, eos_g=AIR, r_lo=0.0, kernel="numba"):
    cfg = BNConfig(nr=nr, nz=nz, r_lo=r_lo, r_hi=r_lo + 1.0, z_lo=0.0, z_hi=1.0, eos_s=eos_s, eos_g=eos_g,
                   axisym=axisym, bc=bc, relax_velocity=relax, relax_pressure=relax, kernel=kernel)
    return BNSolver(cfg, W)


@pytest.mark.parametrize("axisym", [True, False])
@pytest.mark.parametrize("eps,tol", [(0.1, 1e-9), (1e-6, 5e-6)])   # measured 2.6e-10, 1.3e-6
def test_uniform_p_u_preserved_across_volume_fraction_jump(axisym, eps, tol):
    # round-off; with a trace phase (α = ε) its p = (γ−1)(αE)/α − ... amplifies round-off by 1/ε
    nr, nz = 24, 20
    rr, zz = np.meshgrid((np.arange(nr) + 0.5) / nr, (np.arange(nz) + 0.5) / nz)
    inside = (rr - 0.3) ** 2 + (zz - 0.5) ** 2 < 0.25 ** 2
    W = np.zeros((9, nz, nr))
    W[0] = np.where(inside, 1 - eps, eps)
    W[1] = np.where(inside, 1000.0, 900.0)
    W[5] = np.where(inside, 2.0, 1.0)
    p0, uz0 = 1e5, 30.0
    W[4] = W[8] = p0
    W[3] = W[7] = uz0          # uniform axial flow; u_r = 0 (axis symmetry)
    bc = {"r_lo": "axis" if axisym else "wall", "r_hi": "wall", "z_lo": "periodic", "z_hi": "periodic"}
    s = _box(nr, nz, W, axisym, bc)
    for _ in range(40):
        s.step()
    Wf, _ = s.prim()
    assert np.max(np.abs(Wf[4] - p0)) / p0 < tol
    assert np.max(np.abs(Wf[8] - p0)) / p0 < tol
    assert np.max(np.abs(Wf[3] - uz0)) < tol * uz0
    assert np.max(np.abs(Wf[2])) < tol * uz0
    # and the jump moved: the interface is advected, not frozen
    assert np.abs(Wf[0] - W[0]).max() > 0.1 * (1 - 2 * eps)


def test_uniform_state_stays_uniform_in_rz():
    nr, nz = 20, 16
    W = np.zeros((9, nz, nr))
    W[0] = 0.7
    W[1], W[5] = 1000.0, 1.2
    W[4] = W[8] = 2e5
    W[3] = W[7] = -15.0
    bc = {"r_lo": "axis", "r_hi": "wall", "z_lo": "periodic", "z_hi": "periodic"}
    s = _box(nr, nz, W, True, bc)
    for _ in range(50):
        s.step()
    Wf, _ = s.prim()
    for q in range(9):
        scale = max(abs(W[q]).max(), 1.0)
        assert np.max(np.abs(Wf[q] - W[q])) / scale < 1e-11, q


def test_cylindrical_blast_stays_cylindrical():
    # planar (x, y) grid, circular over-pressure centred in the box: the shock must be round
    n = 120
    x = (np.arange(n) + 0.5) / n - 0.5
    X, Y = np.meshgrid(x, x)
    R = np.hypot(X, Y)
    W = np.zeros((9, n, n))
    W[0] = 1 - 1e-6
    W[1] = W[5] = 1.0
    W[4] = W[8] = np.where(R < 0.1, 10.0, 1.0)
    bc = dict(OUT)
    cfg = BNConfig(nr=n, nz=n, r_lo=-0.5, r_hi=0.5, z_lo=-0.5, z_hi=0.5, eos_s=AIR, eos_g=AIR, axisym=False,
                   bc=bc)
    s = BNSolver(cfg, W)
    s.run(0.08)
    Wf, _ = s.prim()
    p = Wf[4]
    # shock radius along the x axis, the y axis and the diagonals (where p first exceeds 1.2 from outside)
    h = 1.0 / n
    radii = []
    for th in np.linspace(0, np.pi / 2, 7):
        rs = np.linspace(0, 0.45, 400)
        px = np.interp(rs * np.cos(th), x, p[n // 2 - 1 + (n % 2)]) if False else None  # noqa: F841
        from scipy.ndimage import map_coordinates
        ii = (rs * np.cos(th) + 0.5) / h - 0.5
        jj = (rs * np.sin(th) + 0.5) / h - 0.5
        prof = map_coordinates(p, [jj, ii], order=1)
        radii.append(rs[np.nonzero(prof > 1.2)[0].max()])
    radii = np.array(radii)
    print("blast radii:", radii)
    assert radii.max() - radii.min() < 1.5 * h
    assert 0.2 < radii.mean() < 0.4

    # (r, z) axisymmetric grid with a cylinder of over-pressure infinite in z: z-independent
    nr, nz = 60, 8
    W = np.zeros((9, nz, nr))
    rc = (np.arange(nr) + 0.5) / nr
    W[0] = 1 - 1e-6
    W[1] = W[5] = 1.0
    W[4] = W[8] = np.where(rc < 0.2, 10.0, 1.0)[None, :] * np.ones((nz, 1))
    s = _box(nr, nz, W, True, {"r_lo": "axis", "r_hi": "outflow", "z_lo": "periodic", "z_hi": "periodic"},
             eos_s=AIR)
    s.run(0.1)
    Wf, _ = s.prim()
    assert np.max(np.abs(Wf[4] - Wf[4][:1])) < 1e-12 * Wf[4].max()
    assert np.max(np.abs(Wf[3])) < 1e-12


@pytest.mark.parametrize("axisym", [True, False])
def test_conservation_closed_box(axisym):
    nr, nz = 24, 20
    rr, zz = np.meshgrid((np.arange(nr) + 0.5) / nr, (np.arange(nz) + 0.5) / nz)
    hot = (rr - 0.2) ** 2 + (zz - 0.4) ** 2 < 0.2 ** 2
    W = np.zeros((9, nz, nr))
    W[0] = np.where(zz < 0.6, 0.7, 0.3)                # water-rich below, air-rich above
    W[1], W[5] = 1000.0, 1.0
    W[4] = W[8] = np.where(hot, 1e7, 1e5)
    W[2] = W[6] = 0.0
    W[3] = W[7] = 0.0
    walls = {"r_lo": "axis" if axisym else "wall", "r_hi": "wall", "z_lo": "wall", "z_hi": "wall"}
    s = _box(nr, nz, W, axisym, walls)
    m0 = s.totals()
    for _ in range(60):
        s.step()
    m1 = s.totals()
    assert s.n_fixes == 0     # no positivity floor acted (a floor would create mass / energy)
    assert abs(m1[0] - m0[0]) / m0[0] < 1e-13
    assert abs(m1[3] - m0[3]) / m0[3] < 1e-13
    # momentum: periodic in z (axisymmetric: the z-momentum), periodic in both (planar)
    per = {"r_lo": "axis" if axisym else "periodic", "r_hi": "wall" if axisym else "periodic",
           "z_lo": "periodic", "z_hi": "periodic"}
    W[3] = W[7] = np.where(hot, 5.0, -0.5)
    s = _box(nr, nz, W, axisym, per)
    m0 = s.totals()
    for _ in range(60):
        s.step()
    m1 = s.totals()
    assert s.n_fixes == 0
    scale = np.sum(np.abs(s.U[3] + s.U[7])) * s.dr * s.dz * (s.rc.max() if axisym else 1.0)
    assert abs(m1[2] - m0[2]) / scale < 1e-13
    if not axisym:
        assert abs(m1[1] - m0[1]) / scale < 1e-13
    assert abs(m1[0] - m0[0]) / m0[0] < 1e-13 and abs(m1[3] - m0[3]) / m0[3] < 1e-13
