"""The z-invariant block of the fused BN stage (continuum.bn.fast._stage, BNConfig.z_block_tol).

Rows above a zero-gradient z_lo that equal the lowest row have the same neighbours and metric as
that row, so their update is the lowest row's: the fused stage computes it once. Checked here:
exact (bitwise) on a column that is z-invariant by construction, and within round-off sensitivity
on the Fig. 6 problem, where the block ends under the surface's domain of influence.
"""
import numpy as np
import pytest

from continuum.bn import BNConfig, BNSolver
from continuum.bn.crater import CraterSetup, filler_e_max, initial_state, material_numbers
from continuum.bn.eos import gas_eos, lif_eos


def _solver(s: CraterSetup, tol, sigma):
    m = material_numbers()
    es, eg = lif_eos(m), gas_eos(m)
    W0, z_lo, _ = initial_state(s, es, eg, m)
    cfg = BNConfig(nr=s.nr, nz=s.nz, r_lo=0.0, r_hi=s.r_max, z_lo=z_lo, z_hi=z_lo + s.z_extent, eos_s=es, eos_g=eg,
                   cfl=s.cfl, rk=3, order=s.order, spall_strength=sigma,
                   gas_e_max=filler_e_max(m), alpha_min=s.alpha_eps, z_block_tol=tol)
    return BNSolver(cfg, W0)


def _mixture_scales(U):
    sm = (np.abs(U[1]) + np.abs(U[5])).max()
    se = (np.abs(U[4]) + np.abs(U[8])).max()
    sp = np.sqrt(2 * sm * se)
    return np.array([1.0, sm, sp, sp, se, sm, sp, sp, se])[:, None, None]


@pytest.mark.parametrize("order", [1, 2])
def test_block_is_exact_on_a_z_invariant_column(order):
    # heated column under no surface (gas_layer 0): the problem is 1D radial; the block run
    # computes one row (order 1) or two (order 2) per stage and is bit-identical to the full one
    s = CraterSetup(xi=28e9, nr=60, nz=10, r_max=1.2e-6, z_extent=1e-6, gas_layer=0.0, order=order)
    a, b = _solver(s, 1e-9, 2e9), _solver(s, None, 2e9)
    for _ in range(120):
        assert a.step() == b.step()
    assert a._nb == s.nz and b._nb == 0
    assert a.n_fail > 0                                  # the failure path ran inside the block
    assert np.array_equal(a.U, b.U) and np.array_equal(a.tfail, b.tfail)
    assert (a.n_fail, a.n_fixes, a.p_min_solid) == (b.n_fail, b.n_fixes, b.p_min_solid)
    assert np.array_equal(a.prim()[0], b.prim()[0])


def test_block_under_a_free_surface_agrees_with_the_full_grid():
    # the Fig. 6 geometry, coarse: the block shrinks from below the surface as the surface's
    # rarefaction (and the scheme's numerical precursor) descends; agreement with every row
    # computed is at the level of the problem's round-off sensitivity (measured at 500 x 300 to
    # 0.5 ns: block vs full 3e-5 of the mixture scales, full vs full with the initial energy
    # perturbed by 1e-12: 7e-5, both at opening voids)
    s = CraterSetup(xi=28e9, nr=60, nz=80, r_max=1.2e-6, z_extent=8e-6, gas_layer=1e-6)
    a, b = _solver(s, 1e-9, 6e9), _solver(s, None, 6e9)
    nb0 = a._block_rows()                               # before the first step
    a.run(0.1e-9)
    b.run(0.1e-9)
    assert a.nsteps == b.nsteps
    assert nb0 == 70 and 20 < a._nb < 70                 # the block started at the surface and shrank
    assert b.n_fail > 0 and np.array_equal(np.isfinite(a.tfail), np.isfinite(b.tfail))
    err = np.max(np.abs(a.U - b.U) / _mixture_scales(b.U))
    assert err < 1e-6, err
