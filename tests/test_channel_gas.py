"""The hot channel's quasi-1D gas column (continuum/solid/channel_gas.py) against exact solutions,
and its coupling to the (r, z) solid."""
from mpi4py import MPI  # noqa: F401  (before dolfinx)

import math

import numpy as np
import pytest

from continuum.solid.channel_gas import GasColumn

G, RHO0, P0 = 1.75, 2650.0, 2.5e11          # the piston's γ and ρ0 (paper), ΔP of ξ ≈ 330 kJ/cm³
C0 = math.sqrt(G * P0 / RHO0)


def _open_column(n=400, L=40e-6, steps=200, frac=0.5):
    dz = np.full(n, L / n)
    A0 = np.full(n, math.pi * 0.2e-6 ** 2)
    col = GasColumn(dz, A0, np.full(n, P0), RHO0, G, open_mouth=True)
    Af = np.full(n + 1, A0[0])
    T = frac * L / C0
    for _ in range(steps):
        col.advance(A0, Af, Af, T / steps)
    return col, (np.arange(n) + 0.5) * L / n, T, A0[0]


def test_expansion_into_vacuum_vs_exact():
    """A uniform column at rest, open to vacuum at z = 0, constant area: the exact solution is the
    centred rarefaction (Toro 2009, §4.6): the mouth is sonic, ρ* = ρ0 (2/(γ+1))^{2/(γ−1)},
    |u*| = 2c0/(γ+1), so the vented mass is ρ*|u*| A t; inside the fan p = p0 [2/(γ+1) +
    (γ−1) z/((γ+1) c0 t)]^{2γ/(γ−1)}, the head at z = c0 t. First-order Godunov, 400 cells, at
    the time the head has run half the column: vented mass within 1.5 % (measured 0.55 %),
    pressure profile within 1.5 % of p0 in L1 (measured 0.59 %), mass conserved to round-off."""
    col, z, T, A = _open_column()
    rs = RHO0 * (2 / (G + 1)) ** (2 / (G - 1))
    us = 2 * C0 / (G + 1)
    assert col.vented[0] / (rs * us * A * T) == pytest.approx(1.0, abs=0.015)
    xi = z / T
    p_ex = np.where(xi >= C0, P0, P0 * (2 / (G + 1) + (G - 1) / ((G + 1) * C0) * xi) ** (2 * G / (G - 1)))
    assert np.mean(np.abs(col.p - p_ex)) / P0 < 0.015
    assert (col.mass() + col.vented[0]) / col.mass0 - 1 == pytest.approx(0.0, abs=1e-13)
    # energy: what is left + what left through the mouth = the start (no wall work at fixed area)
    assert (col.energy() + col.vented[1]) / col.energy0 - 1 == pytest.approx(0.0, abs=1e-12)


def test_closed_column_is_the_slice_piston_adiabat():
    """Closed at the mouth, the wall expanding uniformly (A0 -> 2 A0 over 400 steps): no axial
    flow, p = ΔP (A0/A)^γ — the slice's gas-piston law — to round-off (the wall's motion is the
    exact adiabat; an explicit p ΔA update was 0.03 % off here and 0.67 % on the coupled strip)."""
    n = 10
    A0 = np.full(n, math.pi * 0.2e-6 ** 2)
    col = GasColumn(np.full(n, 1e-7), A0, np.full(n, P0), RHO0, G, open_mouth=False)
    for i in range(400):
        s0, s1 = 1 + i / 400, 1 + (i + 1) / 400
        col.advance(A0 * s1, np.full(n + 1, A0[0] * s0), np.full(n + 1, A0[0] * s1), 1e-11)
    assert np.allclose(col.p / (P0 * 0.5 ** G), 1.0, rtol=0, atol=1e-12)
    assert np.ptp(col.p) < 1e-12 * P0                     # uniform: no spurious axial flow


def test_gas_column_input_errors():
    from xcav.errors import InputError
    with pytest.raises(InputError):
        GasColumn(np.ones(3), np.ones(2), np.ones(3), RHO0, G)
    with pytest.raises(InputError, match="GasColumn.gamma"):
        GasColumn(np.ones(3), np.ones(3), np.ones(3), RHO0, 1.0)


def test_strip_with_closed_column_equals_the_piston_law():
    """Coupled to the solid: a z-invariant strip at 390 µm (ξ2's ξ and beam radius, the real LiF
    model, rollers on top and bottom) driven by the closed gas column follows the strip driven by
    the gas-piston law without unloading (the same adiabat, per segment) to round-off over the
    first 2 ns (measured 5e-15 of the wall radius), through a 7-fold expansion."""
    from lif_testdata import lif_model_data
    from continuum.solid.channel import ChannelProblem, ChannelSettings, run_channel
    from continuum.solid.piston import piston_params
    from continuum.solid.problem import solid_material
    from dataclasses import replace
    mat = lif_model_data()
    rb, xi, z = 2.2259e-7, 3.3409e11, 390e-6
    hz = rb / 4
    out = {}
    for col in (False, True):
        pp = replace(piston_params(mat), unloading=False)
        pb = ChannelProblem(material=solid_material(mat), piston=pp, r_wall=rb, xi=xi, depth0=z, z_max=2 * hz,
                            r_out=10e-6, surface_bc="roller", t_end=2e-9, gas_column=col)
        out[col] = run_channel(pb, ChannelSettings(n_wall=4, h_surf=hz, grading_z=1.0, h_max=1e-6, n_history=100))
    a, b = out[False], out[True]
    rb_ = np.interp(a.t, b.t, b.r_wall[:, 0])
    assert np.max(np.abs(rb_ - a.r_wall[:, 0])) / np.max(a.r_wall[:, 0]) < 1e-9
    assert b.info["piston"]["vented_mass_kg"] == 0.0
    assert a.r_wall[-1, 0] > 5 * rb                         # the cavity has opened (a real test)
