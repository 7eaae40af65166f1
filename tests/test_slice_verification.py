"""Verification of the depth-slice solver against analytic / semi-analytic solutions.

The solver (kinematics, follower load, integrator, rezoning, dashpot) is verified with a
test-only isotropic Hencky J2 material (tests/slice_refmaterial.py) for which exact
references exist; the physics runs use continuum.material.MaterialModel.
"""
from mpi4py import MPI  # noqa: F401  (before dolfinx)

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import kve, spence

from continuum.solid.piston import PrescribedPressure
from continuum.solid.problem import SliceProblem, SolverSettings
from continuum.solid.slice import run_slice
from laplace import talbot
from slice_refmaterial import HenckyJ2

G = 49e9
K = 70e9


def _run(material, pressure, r_wall0, r_out, outer_bc, t_end, **settings):
    """A verification problem: the test material under a prescribed cavity pressure p(t), no
    artificial viscosity."""
    pb = SliceProblem(material=material, piston=PrescribedPressure(pressure), r_wall0=r_wall0, r_out=r_out,
                      outer_bc=outer_bc, t_end=t_end, artificial_viscosity=False)
    return run_slice(pb, SolverSettings(**{"n_history": 400, **settings}))


# ---------------------------------------------------------------- Lamé (small strain, static)
def test_lame_wall_displacement():
    """Slowly ramped small cavity pressure, free outer surface at b = 20 a:
    u(a) = p a²/(b² − a²) [(1 − 2ν) a + b²/a] / (2G) (plane strain thick cylinder)."""
    a, b, p0 = 1e-6, 20e-6, 1e6
    nu = (3 * K - 2 * G) / (2 * (3 * K + G))
    res = _run(HenckyJ2(K=K, G=G), lambda t: p0 * min(t / 5e-9, 1.0), a, b, "free", 20e-9,
               h_wall=a / 20, grading=1.08, h_max=1e-6, damping=3e8)
    u_num = res.r_wall[-1] - a
    u_ref = p0 * a**2 / (b**2 - a**2) * ((1 - 2 * nu) * a + b**2 / a) / (2 * G)
    assert abs(u_num / u_ref - 1) < 5e-3
    assert abs(res.v_wall[-1]) < 1e-2 * abs(u_ref) / 1e-9   # at rest (damped)


# ---------------------------------------------------------------- large-strain EPP limit
GY = 5e9                      # yield stress of the reference EPP material
KY = GY / math.sqrt(3.0)      # plane-strain shear yield k = Y/√3 (Mises)


def p_epp(a, A=1.0, b0=10.0, Gm=G, k=KY):
    """Exact quasi-static cavity pressure of an incompressible Hencky/Mises elastic–perfectly-
    plastic thick cylinder (reference radii A, b0, free outer surface) expanded to radius a:
    p = ∫_a^{b} min(4G ln(r/R), 2k) dr/r with R² = r² − (a² − A²) (exact kinematics)."""
    c2 = a * a - A * A
    xmin = a * a / (b0 * b0 + c2)
    f = lambda x: min(-2.0 * Gm * math.log(1.0 - x * c2 / (a * a)), 2.0 * k) / (2.0 * x)
    xc = (1.0 - math.exp(-k / Gm)) * a * a / c2
    if xc <= xmin:
        return quad(f, xmin, 1.0)[0]
    return quad(f, xmin, min(xc, 1.0))[0] + (quad(f, xc, 1.0)[0] if xc < 1.0 else 0.0)


def test_epp_reference_reduces_to_hill_limit():
    # infinite body: p_lim = G Li2(x_c) + k ln(1/x_c), x_c = 1 − e^{−k/G}  -> Hill k(1 + ln G/k)
    xc = 1.0 - math.exp(-KY / G)
    p_inf = G * spence(1.0 - xc) + KY * math.log(1.0 / xc)
    assert abs(p_epp(30.0, b0=1e6) / p_inf - 1) < 2e-3
    assert abs(p_inf / (KY * (1 + math.log(G / KY))) - 1) < 0.02


@pytest.fixture(scope="module")
def epp_runs():
    A = 1e-6
    Kq = 50 * G                 # nearly incompressible (ν = 0.49), the reference assumes ν = 1/2
    a_grid = np.linspace(1.05, 6.0, 100)
    p_grid = np.array([p_epp(x) for x in a_grid])
    p_max = p_grid.max()
    out = {"p_max": p_max, "a_at_max": a_grid[p_grid.argmax()]}
    for name, p_hold in (("below", 0.97 * p_max), ("above", 1.03 * p_max)):
        out[name] = (p_hold, _run(HenckyJ2(K=Kq, G=G, Y=GY), lambda t, p=p_hold: p * min(t / 10e-9, 1.0),
                                  A, 10e-6, "free", 25e-9, h_wall=A / 6, grading=1.1, h_max=1e-6,
                                  damping=3e8, rezone_ratio=0.75))
    return out


def test_epp_cavity_expansion_pressure(epp_runs):
    """Held 3 % below the limit pressure of the body (free outer surface at 10 A) the cavity
    settles, 3 % above it runs away: the limit pressure is bracketed to 3 %. Held below the limit: the cavity settles where the exact large-strain pressure equals
    the applied one (pressure error < 3 %, through a flat p(a) curve, so a stringent test)."""
    p_hold, res = epp_runs["below"]
    a_end = res.r_wall[-1] / 1e-6
    i5 = np.searchsorted(res.t, res.t[-1] - 5e-9)
    assert abs(res.r_wall[-1] / res.r_wall[i5] - 1) < 0.01        # settled (< 1 % in the last 5 ns)
    assert abs(p_epp(a_end) / p_hold - 1) < 0.03
    assert a_end < epp_runs["a_at_max"]                        # on the rising branch
    assert res.info["n_rezone"] >= 1                           # rezoning exercised


def test_epp_limit_pressure_runaway(epp_runs):
    """3 % above the limit pressure of the body the cavity expands without bound."""
    p_hold, res = epp_runs["above"]
    assert res.r_wall[-1] / 1e-6 > 1.3 * epp_runs["a_at_max"]
    assert res.v_wall[-1] > 10.0                              # still running away


# ---------------------------------------------------------------- radial elastic wave
def u_wall_exact(t, a, p0, t_r, rho=2638.0, K=K, G=G):
    """Wall displacement of a cylindrical cavity in an infinite linear-elastic body under
    p(t) = p0 (1 − e^{−t/t_r}): Laplace domain ū = p̄ K1(ka) / [(λ+2G) k K0(ka) + 2G K1(ka)/a],
    k = s/c_L (from u = A K1(kr), the outgoing solution of the radial wave equation)."""
    lam = K - 2.0 * G / 3.0
    cL = math.sqrt((lam + 2 * G) / rho)

    def Fs(s):
        k = s / cL
        z = k * a
        pbar = p0 * (1.0 / s - 1.0 / (s + 1.0 / t_r))
        return pbar * kve(1, z) / ((lam + 2 * G) * k * kve(0, z) + 2 * G * kve(1, z) / a)
    return np.array([talbot(Fs, ti) for ti in t])


@pytest.fixture(scope="module")
def wave_runs():
    a, p0, t_r = 1e-6, 1e7, 0.1e-9
    out = {}
    for bc in ("dashpot", "fixed"):
        out[bc] = _run(HenckyJ2(K=K, G=G), lambda t: p0 * (1.0 - math.exp(-t / t_r)), a, 20e-6, bc, 8e-9,
                       h_wall=a / 20, grading=1.05, h_max=0.2e-6, n_history=400)
    out["ref"] = (a, p0, t_r)
    return out


T_ROUND_TRIP = 2 * 19e-6 / 7.1e3       # 2 (b − a)/c_L ≈ 5.4 ns


def test_radial_elastic_wave_vs_exact(wave_runs):
    """Before any boundary signal can return, the wall displacement follows the exact
    infinite-body solution (numerical Laplace inversion) to 1 % of its peak."""
    a, p0, t_r = wave_runs["ref"]
    res = wave_runs["dashpot"]
    m = (res.t > 0) & (res.t < T_ROUND_TRIP)
    u_ref = u_wall_exact(res.t[m], a, p0, t_r)
    err = np.max(np.abs(res.r_wall[m] - a - u_ref)) / np.max(np.abs(u_ref))
    assert err < 0.01


def test_outer_dashpot_does_not_reflect(wave_runs):
    """After the round trip to the outer boundary the dashpot (+ exterior stiffness) run still
    follows the infinite-body solution (< 2.5 % of the peak); a fixed outer boundary does not."""
    a, p0, t_r = wave_runs["ref"]
    errs = {}
    for bc in ("dashpot", "fixed"):
        res = wave_runs[bc]
        m = res.t > T_ROUND_TRIP
        u_ref = u_wall_exact(res.t[m], a, p0, t_r)
        errs[bc] = np.max(np.abs(res.r_wall[m] - a - u_ref)) / np.max(np.abs(u_ref))
    assert errs["dashpot"] < 0.025
    assert errs["fixed"] > 10 * errs["dashpot"]


@pytest.mark.parametrize("rho, k", [(2000.0, 1.0), (2638.0, 2.0)], ids=["lighter", "stiffer"])
def test_radial_wave_runs_with_the_material_models_constants(rho, k):
    """The problem has ONE material: a test material that is not LiF gets its own inertia (mass
    matrix) and its own outer boundary (dashpot impedance ρ0 c_L, exterior stiffness 2G/r), so the
    wall follows the exact solution for ITS ρ0, K, G before the round trip to the outer boundary
    (1 % of the peak, as for LiF) and after it (2.5 %). Lighter (ρ0 = 2000 kg/m³, LiF's K and G) tests
    the inertia, stiffer (LiF's ρ0, 2 K and 2 G) the outer boundary. When the solver took ρ0, K_S and G
    from the material data (LiF) whatever the model said (up to 2f4a7aa), the errors were 5.6 % / 1.9 %
    (lighter) and 0.56 % / 9.0 % (stiffer); with the model's constants 0.13 % / 1.9 % and 0.12 % / 1.8 %."""
    a, p0, t_r = 1e-6, 1e7, 0.1e-9
    Km, Gm = k * K, k * G
    res = _run(HenckyJ2(rho0=rho, K=Km, G=Gm), lambda t: p0 * (1.0 - math.exp(-t / t_r)), a, 20e-6, "dashpot",
               8e-9, h_wall=a / 20, grading=1.05, h_max=0.2e-6, n_history=400)
    t_round = 2 * 19e-6 / math.sqrt((Km + 4.0 * Gm / 3.0) / rho)
    errs = []
    for m in ((res.t > 0) & (res.t < t_round), res.t > t_round):
        u_ref = u_wall_exact(res.t[m], a, p0, t_r, rho=rho, K=Km, G=Gm)
        errs.append(np.max(np.abs(res.r_wall[m] - a - u_ref)) / np.max(np.abs(u_ref)))
    assert errs[0] < 0.01 and errs[1] < 0.025, errs


# ---------------------------------------------------------------- fast kernels vs reference
def test_compiled_kernels_match_numpy_reference():
    """The numba per-step kernels reproduce the obviously-right numpy versions
    (RadialOperators.grad/force, continuum.solid.viscosity)."""
    from continuum.solid.slice import _get_kernels
    from continuum.solid.viscosity import bulk_viscosity, signal_speed
    rng = np.random.default_rng(1)
    n = 50
    br0, br1, bt0, bt1 = (rng.normal(size=n) for _ in range(4))
    W = rng.uniform(0.5, 1.5, n)
    u = rng.normal(size=n + 1) * 1e-3
    kin, visc, force, dtmin = _get_kernels()
    Frr, Ftt = np.empty(n), np.empty(n)
    m = kin(br0, br1, bt0, bt1, W, u, Frr, Ftt)
    assert np.allclose(Frr, 1 + (br0 * u[:-1] + br1 * u[1:]) / W)
    assert np.allclose(Ftt, 1 + (bt0 * u[:-1] + bt1 * u[1:]) / W)
    assert m == min(Frr.min(), Ftt.min())
    Fo_r, Fo_t = Frr * rng.uniform(0.98, 1.02, n), Ftt * rng.uniform(0.98, 1.02, n)
    h_ref, c = rng.uniform(1e-8, 2e-8, n), rng.uniform(4e3, 8e3, n)
    divv, q = np.empty(n), np.empty(n)
    visc(Frr, Ftt, Fo_r, Fo_t, h_ref, 2638.0, c, 1e-12, 1.5, 0.06, divv, q)
    d_ref = np.log(Frr * Ftt / (Fo_r * Fo_t)) / 1e-12
    assert np.allclose(divv, d_ref)
    assert np.allclose(q, bulk_viscosity(2638.0 / (Frr * Ftt), c, h_ref * Frr, d_ref, 1.5, 0.06))
    srr, stt = rng.normal(size=n), rng.normal(size=n)
    f = np.empty(n + 1)
    force(br0, br1, bt0, bt1, srr, stt, q, Frr, Ftt, f)
    J = Frr * Ftt
    Prr, Ptt = J * (srr - q) / Frr, J * (stt - q) / Ftt
    f_ref = np.zeros(n + 1)
    f_ref[:-1] += br0 * Prr + bt0 * Ptt
    f_ref[1:] += br1 * Prr + bt1 * Ptt
    assert np.allclose(f, f_ref)
    hm, ratio = dtmin(h_ref, Frr, c, divv, 1.5, 0.06, True, h_ref)
    assert np.isclose(hm, np.min(h_ref * Frr / signal_speed(c, h_ref * Frr, divv, 1.5, 0.06)))
    assert np.isclose(ratio, Frr.min())
