"""The numba kernels of continuum/bn agree with the plain numpy reference kernels (round-off)."""
import numpy as np
import pytest

from continuum.bn import BNConfig, BNSolver, StiffenedGas, prim_to_cons
from continuum.bn import fast, reference
from continuum.bn.solver import pad


def _state(nz, nr, seed, smooth):
    rng = np.random.default_rng(seed)
    W = np.zeros((9, nz, nr))
    if smooth:   # small α variations: the faces stay second order (|Δα| < AJUMP)
        W[0] = 0.5 + 4e-4 * rng.standard_normal((nz, nr))
    else:
        W[0] = rng.uniform(0.1, 0.9, (nz, nr))
    W[1] = rng.uniform(1, 3, (nz, nr))
    W[5] = rng.uniform(0.5, 2, (nz, nr))
    for q in (2, 3, 6, 7):
        W[q] = rng.normal(size=(nz, nr))
    W[4] = rng.uniform(0.5, 3, (nz, nr))
    W[8] = rng.uniform(0.5, 3, (nz, nr))
    return W


@pytest.mark.parametrize("axisym", [True, False])
@pytest.mark.parametrize("smooth", [True, False])
@pytest.mark.parametrize("order", [1, 2])
def test_rhs_numba_equals_reference(axisym, smooth, order):
    nz, nr = 7, 9
    W = _state(nz, nr, 1, smooth)
    dr, dz = 0.1, 0.2
    rf = dr * np.arange(nr + 1)
    rc = 0.5 * (rf[1:] + rf[:-1])
    for bc in ({"r_lo": "axis", "r_hi": "outflow", "z_lo": "wall", "z_hi": "periodic"},
               {"r_lo": "periodic", "r_hi": "periodic", "z_lo": "outflow", "z_hi": "wall"}):
        Wp = pad(W, bc)
        a = reference.rhs(Wp, dr, dz, rc, rf, axisym, order, 1.4, 0.5, 1.6, 0.0)
        b = fast.rhs(Wp, dr, dz, rc, rf, axisym, order, 1.4, 0.5, 1.6, 0.0)
        assert np.max(np.abs(a - b)) < 1e-12 * np.max(np.abs(a))


def test_relax_and_cons_to_prim_numba_equal_reference():
    W = _state(6, 8, 3, False)
    W[4, 0, :4] = -2.0          # some cells in tension (π_s = 2.5: admissible), some failing
    gs, ps, gg, pg = 1.4, 2.5, 1.6, 0.0
    U = prim_to_cons(W, StiffenedGas(gs, ps), StiffenedGas(gg, pg))
    U[0, 1, :] = 1 - 1e-5       # intact rows
    U1, U2 = U.copy(), U.copy()
    t1 = np.full(U.shape[1:], np.inf)
    t2 = t1.copy()
    n1 = reference.relax(U1, gs, ps, gg, pg, 1e-3, 1.0, 0.5, t1)
    n2 = fast.relax(U2, gs, ps, gg, pg, 1e-3, 1.0, 0.5, t2)
    assert n1 == n2
    assert np.max(np.abs(U1 - U2)) < 1e-12 * np.max(np.abs(U1))
    assert np.array_equal(np.isfinite(t1), np.isfinite(t2))
    W1, f1 = reference.cons_to_prim(U1.copy(), gs, ps, gg, pg, 1e-9, 1e-6)
    W2, f2 = fast.cons_to_prim(U1.copy(), gs, ps, gg, pg, 1e-9, 1e-6)
    assert f1 == f2 and np.max(np.abs(W1 - W2)) < 1e-12 * np.max(np.abs(W1))


def test_pressure_relaxation_conserves_and_equilibrates():
    W = _state(4, 5, 7, False)
    gs, ps, gg, pg = 4.4, 6e8 / 1e9, 1.4, 0.0
    U = prim_to_cons(W, StiffenedGas(gs, ps), StiffenedGas(gg, pg))
    tot0 = (U[1] + U[5]).copy(), (U[2] + U[6]).copy(), (U[4] + U[8]).copy()
    t = np.full(U.shape[1:], np.inf)
    reference.relax(U, gs, ps, gg, pg, 1e-3, np.inf, 0.0, t)
    Wr, _ = reference.cons_to_prim(U.copy(), gs, ps, gg, pg, 1e-12, 1e-12)
    assert np.allclose(U[1] + U[5], tot0[0], rtol=1e-14)
    assert np.allclose(U[2] + U[6], tot0[1], rtol=1e-13, atol=1e-13)
    assert np.allclose(U[4] + U[8], tot0[2], rtol=1e-13)
    assert np.allclose(Wr[4], Wr[8], rtol=1e-9)            # one pressure
    assert np.allclose(Wr[2], Wr[6], rtol=1e-12)           # one velocity


def test_full_run_numba_equals_reference():
    AIR = StiffenedGas(1.4, 0.0)
    WATER = StiffenedGas(4.4, 6e8)
    nr, nz = 14, 10
    rr, zz = np.meshgrid((np.arange(nr) + 0.5) / nr, (np.arange(nz) + 0.5) / nz)
    W = np.zeros((9, nz, nr))
    W[0] = np.where(zz < 0.5, 1 - 1e-6, 1e-6)
    W[1], W[5] = 1000.0, 1.0
    W[4] = W[8] = np.where(rr ** 2 + (zz - 0.3) ** 2 < 0.1, 1e9, 1e5)
    out = []
    for k in ("reference", "numba"):
        cfg = BNConfig(nr=nr, nz=nz, r_lo=0, r_hi=1, z_lo=0, z_hi=1, eos_s=WATER, eos_g=AIR, kernel=k)
        s = BNSolver(cfg, W)
        for _ in range(15):
            s.step()
        out.append(s.U.copy())
    # one RHS agrees to 1e-12 (test above); over a whole run the different summation order of
    # the parallel kernel grows round-off in the hot trace-phase cells: measured 2.3e-9
    assert np.max(np.abs(out[0] - out[1]) / (np.abs(out[0]) + 1e-3 * np.abs(out[0]).max(axis=(1, 2), keepdims=True))) < 1e-8


def _crater_pair(order, sigma=2e9):
    from continuum.bn.crater import CraterSetup, filler_e_max, initial_state, material_numbers
    from continuum.bn.eos import gas_eos, lif_eos

    m = material_numbers()
    es, eg = lif_eos(m), gas_eos(m)
    s = CraterSetup(xi=28e9, nr=40, nz=30, r_max=1e-6, z_extent=3e-6, gas_layer=1e-6)
    W0, z_lo, _ = initial_state(s, es, eg, m)
    out = []
    for fused in (True, False):
        cfg = BNConfig(nr=s.nr, nz=s.nz, r_lo=0.0, r_hi=s.r_max, z_lo=z_lo, z_hi=z_lo + s.z_extent, eos_s=es,
                       eos_g=eg, cfl=s.cfl, rk=3, order=order, spall_strength=sigma,
                       gas_e_max=filler_e_max(m), alpha_min=s.alpha_eps, z_block_tol=None)
        sol = BNSolver(cfg, W0)
        sol._fused = fused   # False: the step composed of the numba twins (rhs, cons_to_prim, relax, max_speed)
        out.append(sol)
    return out


@pytest.mark.parametrize("order", [1, 2])
def test_fused_stage_equals_the_composed_numba_twins_bit_for_bit(order):
    # the solver's fused stage performs the same operations on the same numbers as
    # cons_to_prim -> rhs -> axpy -> floor_mass -> relax_velocity -> cons_to_prim -> relax_pressure
    # -> cons_to_prim -> max_speed: identical state,
    # failure clock, counters; only the energy diagnostic is summed in another order
    a, b = _crater_pair(order)
    for _ in range(40):
        assert a.step() == b.step()
    assert a.n_fail > 0 and (a.n_fixes > 0 or order == 2)   # failure and positivity paths exercised
    assert np.array_equal(a.U, b.U)
    assert np.array_equal(a.tfail, b.tfail)
    assert (a.n_fail, a.n_fixes, a.p_min_solid, a.n_rhs) == (b.n_fail, b.n_fixes, b.p_min_solid, b.n_rhs)
    # the composed path takes the difference of two grid sums: round-off of the total energy
    assert abs(a.e_filler_removed - b.e_filler_removed) <= 1e-13 * abs(b.totals()[3])
    assert np.array_equal(a.prim()[0], b.prim()[0])


def test_fused_path_cache_follows_changes_of_U():
    a, b = _crater_pair(1)
    for _ in range(3):
        a.step()
        b.step()
    v = a.prim_view()
    assert not v.flags.writeable and np.array_equal(v, b.prim()[0])
    a.U[1, :, :5] *= 1.01       # in place: the cached primitives are stale until invalidate()
    b.U[1, :, :5] *= 1.01
    a.invalidate()
    assert np.array_equal(a.prim()[0], b.prim()[0])
    a.U = a.U.copy()            # assignment invalidates by itself
    a.step()
    b.step()
    assert np.array_equal(a.U, b.U)
