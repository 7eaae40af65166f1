"""Verification of the (r, z) channel solver (continuum/solid/channel.py) against exact solutions.

The material is the ONE constitutive model (continuum.material.MaterialModel, LiF data) at
pressures far below its yield and spall strengths, so that it is linear elastic with the bulk
modulus of its EOS at rest, K0 = ρ0 c0², and its shear modulus G; damage and melting are off so
that no threshold can switch during the test. On the quarter meridian of a spherical shell the
deformation gradient has the shear components ∂_Z u_r, ∂_R u_z at every point off the axis and the
plane, so the material's general 3×3 (spectral) path is exercised.
"""
from mpi4py import MPI  # noqa: F401  (before dolfinx)

import math

import numpy as np
import pytest

from continuum.materials import load_material
from continuum.solid.channel import ChannelProblem, ChannelSettings, SphereProblem, run_channel
from continuum.solid.piston import PrescribedPressure
from continuum.solid.problem import SliceProblem, SolverSettings, solid_material
from continuum.solid.slice import run_slice
from laplace import talbot


@pytest.fixture(scope="module")
def elastic():
    return solid_material(load_material("LiF"), {"damage": False, "melting": False})


def _u_radial(res):
    """(n_hist, n_wall) radial displacement of the sphere's wall nodes, |x| − |X|."""
    return np.hypot(res.x_wall[:, :, 0], res.x_wall[:, :, 1]) - np.hypot(res.X_wall[:, 0], res.X_wall[:, 1])


def test_static_sphere_vs_lame(elastic):
    """A slowly ramped small pressure in a spherical cavity (a = 1 µm) of a thick shell with a free
    outer surface at b = 10 a, settled by mass-proportional damping: at every wall node
    u(a) = p a³/(b³ − a³) (a/(3K) + b³/(4G a²)) (Lamé) within 0.5 %
    (measured: −0.27 % … −0.03 % with 32 angles)."""
    a, b, p0 = 1e-6, 10e-6, 1e6
    pb = SphereProblem(material=elastic, piston=PrescribedPressure(lambda t: p0 * min(t / 5e-9, 1.0)), a=a, b=b,
                       outer_bc="free", t_end=20e-9, artificial_viscosity=False)
    res = run_channel(pb, ChannelSettings(h_wall=a / 10, grading=1.1, h_max=0.5e-6, n_theta=32, damping=3e8,
                                          n_history=200))
    K, G = elastic.K0, elastic.G
    u_ref = p0 * a ** 3 / (b ** 3 - a ** 3) * (a / (3 * K) + b ** 3 / (4 * G * a ** 2))
    u = _u_radial(res)[-1]
    assert np.max(np.abs(u / u_ref - 1.0)) < 5e-3
    # at rest, and the energy balance closes with the damping's work booked
    v_last = np.abs(_u_radial(res)[-1] - _u_radial(res)[-2]) / (res.t[-1] - res.t[-2])
    assert np.max(v_last) < 1e-2 * u_ref / 1e-9       # moves < 1 % of u per ns
    assert res.energy["balance_error"] < 1e-4


# ---------------------------------------------------------------- dynamic spherical cavity
def u_sphere_exact(t, a, p0, t_r, rho, K, G):
    """Wall displacement of a spherical cavity in an infinite linear-elastic body under
    p(t) = p0 (1 − e^{−t/t_r}). Outgoing potential φ = A e^{−kρ}/ρ, k = s/c_L, u = ∂φ/∂ρ,
    σ_ρρ = (λ+2G) φ'' + 2λ φ'/ρ = −p̄ at ρ = a gives
    ū(a) = p̄ a (ka + 1) / [(λ+2G) (ka)² + 4G ka + 4G]  (Sharpe 1942; static limit p a/(4G))."""
    lam = K - 2.0 * G / 3.0
    cL = math.sqrt((lam + 2.0 * G) / rho)

    def Fs(s):
        k = s / cL
        pbar = p0 * (1.0 / s - 1.0 / (s + 1.0 / t_r))
        return pbar * a * (k * a + 1.0) / ((lam + 2 * G) * (k * a) ** 2 + 4 * G * k * a + 4 * G)
    return np.array([talbot(Fs, ti) for ti in t])


def test_exact_sphere_solution_limits():
    """The reference itself: its late-time value is the static p a/(4G), and the Talbot inversion
    of the ramped step reproduces the closed form for t_r -> 0 at one early time
    (u(a, t) of the Heaviside step, Sharpe: the damped oscillation about p a/(4G))."""
    a, p0, rho, K, G = 1e-6, 1e7, 2638.0, 70e9, 49e9
    u = u_sphere_exact(np.array([20e-9]), a, p0, 1e-12, rho, K, G)
    assert u[0] == pytest.approx(p0 * a / (4 * G), rel=1e-6)
    # Sharpe's closed form for the step: u = p a/(4G) [1 − e^{−α τ}(cos βτ − ... )] with
    # ω0 = c_L·2√(1−2ν)/(a(1−ν))... checked through its initial slope: u̇(0+) = p0/(ρ c_L)
    lam = K - 2 * G / 3
    cL = math.sqrt((lam + 2 * G) / rho)
    t = np.array([1e-13, 2e-13])
    us = u_sphere_exact(t, a, p0, 1e-16, rho, K, G)
    assert (us[1] - us[0]) / 1e-13 == pytest.approx(p0 / (rho * cL), rel=0.02)


def test_dynamic_sphere_vs_exact(elastic):
    """A spherical cavity (a = 1 µm) under a pressure step (rise time 0.05 ns) in a shell with the
    dashpot at b = 10 a: before the round trip 2(b − a)/c_L the wall displacement at every wall
    node follows the exact infinite-body solution to 2 % of its peak (measured 0.86 % at the axis
    node, 0.67 % elsewhere, 20 elements per a, 32 angles)."""
    a, b, p0, t_r = 1e-6, 10e-6, 1e7, 0.05e-9
    K, G, rho = elastic.K0, elastic.G, elastic.rho0
    cL = math.sqrt((K + 4 * G / 3) / rho)
    T = 2 * (b - a) / cL
    pb = SphereProblem(material=elastic, piston=PrescribedPressure(lambda t: p0 * (1 - math.exp(-t / t_r))),
                       a=a, b=b, outer_bc="dashpot", t_end=T, artificial_viscosity=False)
    res = run_channel(pb, ChannelSettings(h_wall=a / 20, grading=1.05, h_max=0.25e-6, n_theta=32, n_history=300))
    m = res.t > 0
    u_ref = u_sphere_exact(res.t[m], a, p0, t_r, rho, K, G)
    u = _u_radial(res)[m]
    err = np.max(np.abs(u - u_ref[:, None]), axis=0) / np.max(np.abs(u_ref))
    assert np.all(err < 0.02), err
    assert np.median(err) < 0.01
    assert res.energy["balance_error"] < 1e-3


# ---------------------------------------------------------------- z-invariant strip = the slice
def test_strip_reproduces_slice_elastic(elastic):
    """A z-invariant strip of the channel (rollers on top and bottom, a straight wall at 1 µm, the
    slice's radial mesh, dashpot at 20 µm) under a cavity pressure p(t) = p0 (1 − e^{−t/0.1 ns})
    follows the depth slice's wall history to 0.1 % of its peak (measured 0.03 %)."""
    a, p0, t_r = 1e-6, 1e7, 0.1e-9
    law = PrescribedPressure(lambda t: p0 * (1 - math.exp(-t / t_r)))
    kw = dict(h_wall=a / 20, grading=1.05, h_max=0.2e-6, n_history=400)
    sl = run_slice(SliceProblem(material=elastic, piston=law, r_wall0=a, r_out=20e-6, outer_bc="dashpot", t_end=8e-9,
                                artificial_viscosity=False), SolverSettings(**kw))
    ch = run_channel(ChannelProblem(material=elastic, piston=law, r_wall=a, r_out=20e-6, z_max=0.2e-6,
                                    surface_bc="roller", t_end=8e-9, artificial_viscosity=False),
                     ChannelSettings(**kw, h_surf=0.1e-6, grading_z=1.0))
    us = sl.r_wall - a
    for j in range(ch.r_wall.shape[1]):
        uc = np.interp(sl.t, ch.t, ch.r_wall[:, j] - a)
        assert np.max(np.abs(uc - us)) / np.max(np.abs(us)) < 1e-3
    assert ch.energy["balance_error"] < 1e-4


def _strip_vs_slice_390(t_end, n_wall=8):
    """The z-invariant strip of the channel at 390 µm under ξ2 and the depth slice there: the same
    material (the LiF model the slice tests use: J2, damage, melting), the same gas piston
    (per-depth law with the unloading delay), the same radial mesh, shock viscosity on, rezoning
    off in both (the channel has none)."""
    from lif_testdata import lif_model_data
    from coupling.beam import Beam
    from continuum.solid.piston import piston_params
    mat = lif_model_data()
    beam = Beam(pulse_energy=81e-6, fwhm=0.41e-6, photon_energy_eV=9000.0, m2=3.0, formula="LiF",
                density=2638.0, attenuation_length=475e-6)
    z = 390e-6
    rb, xi = float(beam.r_beam(z)), float(beam.xi_axis(z))
    pp = piston_params(mat)
    kw = dict(n_wall=n_wall, grading=1.06, h_max=1e-6, rezone=False, n_history=400)
    sl = run_slice(SliceProblem(material=solid_material(mat), piston=pp, r_wall0=rb, xi=xi, depth=z, r_out=40e-6,
                                t_end=t_end), SolverSettings(**kw))
    hz = rb / n_wall
    ch = run_channel(ChannelProblem(material=solid_material(mat), piston=pp, r_wall=rb, xi=xi, depth0=z, z_max=hz,
                                    r_out=40e-6, surface_bc="roller", t_end=t_end),
                     ChannelSettings(**kw, h_surf=0.999 * hz, grading_z=1.0))
    return sl, ch


def test_strip_reproduces_slice_390um_first_3ns():
    """ξ2 at 390 µm, the real material and gas piston, through the shock and the 8-fold expansion
    (3 ns): the strip's wall radius follows the slice's to 0.1 % of r_max (measured 0.02 % at 10 ns,
    see the slow test)."""
    sl, ch = _strip_vs_slice_390(3e-9)
    rc = np.interp(sl.t, ch.t, ch.r_wall[:, 0])
    assert np.max(np.abs(rc - sl.r_wall)) / sl.r_max < 1e-3
    assert ch.r_max[0] > 7 * ch.X_wall[0, 0]
    assert ch.energy["balance_error"] < 0.01


@pytest.mark.slow
def test_strip_reproduces_slice_390um_through_the_unloading():
    """As above to 10 ns (the unloading starts at 6.5 ns at 390 µm): r(t) within 1 % of r_max — the
    issue's bound (measured 0.019 %, r_final 2.00476 vs 2.00480 µm, energy balance 0.20 % vs the
    slice's 0.21 %; before the viscosity took the cell's length along the compression it was
    1.06 %)."""
    sl, ch = _strip_vs_slice_390(10e-9)
    rc = np.interp(sl.t, ch.t, ch.r_wall[:, 0])
    assert np.max(np.abs(rc - sl.r_wall)) / sl.r_max < 0.01
    assert abs(ch.r_final[0] / sl.r_wall[-1] - 1) < 0.01
    assert ch.energy["balance_error"] < 0.01


@pytest.mark.slow
def test_dynamic_sphere_converges_at_order_above_1_4(elastic):
    """The dynamic spherical cavity (as above) refined twice (10, 20, 40 elements per a; 16, 32, 64
    angles; h_max 0.5, 0.25, 0.125 µm): the largest wall error before the round trip falls at an
    observed order (log-log slope over the three levels) above 1.4 (measured on the symmetry-plane
    node: 2.00 % -> 0.669 % -> 0.2015 %, order 1.66; axis node 2.14 % -> 0.86 % -> 0.22 %)."""
    a, b, p0, t_r = 1e-6, 10e-6, 1e7, 0.05e-9
    K, G, rho = elastic.K0, elastic.G, elastic.rho0
    T = 2 * (b - a) / math.sqrt((K + 4 * G / 3) / rho)
    errs, hs = [], []
    for k, (nw, nth, hm) in enumerate([(10, 16, 0.5e-6), (20, 32, 0.25e-6), (40, 64, 0.125e-6)]):
        pb = SphereProblem(material=elastic, piston=PrescribedPressure(lambda t: p0 * (1 - math.exp(-t / t_r))),
                           a=a, b=b, outer_bc="dashpot", t_end=T, artificial_viscosity=False)
        res = run_channel(pb, ChannelSettings(h_wall=a / nw, grading=1.05, h_max=hm, n_theta=nth, n_history=300))
        m = res.t > 0
        u_ref = u_sphere_exact(res.t[m], a, p0, t_r, rho, K, G)
        errs.append(np.max(np.abs(_u_radial(res)[m] - u_ref[:, None])) / np.max(np.abs(u_ref)))
        hs.append(a / nw)
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert order > 1.4, (errs, order)
    assert errs[-1] < 0.005
