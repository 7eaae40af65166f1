"""Hencky J2 strength of continuum.material: HEL, radial return, objectivity, softening."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from continuum.material import MaterialModel
from continuum.materials import load_material  # noqa: F401
from lif_testdata import lif_model_data

DATA = lif_model_data()
NOTHERM = {"melting": False, "damage": False}   # Y independent of heating: exact radial return


def _vm(sig):
    s = sig - np.trace(sig, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) / 3
    return np.sqrt(1.5 * np.sum(s * s, axis=(-2, -1)))


def test_uniaxial_strain_reaches_hel_consistent_with_Y_and_nu():
    mat = MaterialModel(DATA, effects=NOTHERM)
    K, G = mat.rho0 * DATA["hugoniot"]["c0"] ** 2, DATA["elastic"]["G"]
    nu = (3 * K - 2 * G) / (2 * (3 * K + G))
    assert nu == pytest.approx(DATA["elastic"]["nu"], abs=0.01)
    st = mat.init_state(1)
    sxx_prev = 0.0
    for k in range(1, 1001):
        F = np.eye(3)[None].copy()
        F[0, 0, 0] = 1.0 - 1e-5 * k
        sig = mat.update(st, F, 1e-12)
        if st["eps_p"][0] > 0:
            break
        sxx_prev = -sig[0, 0, 0]
    hel_theory = mat.Y0 * (1 - nu) / (1 - 2 * nu)
    assert sxx_prev == pytest.approx(hel_theory, rel=1e-2)          # finite-strain correction < 1 %
    assert sxx_prev == pytest.approx(DATA["strength"]["HEL"], rel=1e-2)
    # beyond the HEL the stress difference stays on the yield surface: σ_yy − σ_xx = Y
    for k in range(1, 200):
        F[0, 0, 0] -= 1e-4
        sig = mat.update(st, F, 1e-12)
    assert sig[0, 1, 1] - sig[0, 0, 0] == pytest.approx(mat.Y0, rel=1e-9)
    assert _vm(sig[0]) == pytest.approx(mat.Y0, rel=1e-9)


def _iso_uniaxial(lam, Q=None):
    F = np.diag([lam, lam ** -0.5, lam ** -0.5])
    return F if Q is None else Q @ F @ Q.T


@pytest.mark.parametrize("lam", [1.05, 0.8, 1.6])
def test_radial_return_exact_for_proportional_loading(lam):
    """One step or 200 steps of an isochoric proportional stretch give the same state."""
    mat = MaterialModel(DATA, effects=NOTHERM)
    Q = Rotation.from_euler("xyz", [0.3, -0.7, 1.1]).as_matrix()    # non-diagonal: eigen path
    one = mat.init_state(1)
    s1 = mat.update(one, _iso_uniaxial(lam, Q)[None], 1e-12)
    many = mat.init_state(1)
    for l in np.linspace(1.0, lam, 201)[1:]:
        sN = mat.update(many, _iso_uniaxial(l, Q)[None], 1e-12)
    scale = mat.Y0
    assert np.max(np.abs(s1 - sN)) < 1e-9 * scale
    assert _vm(s1[0]) == pytest.approx(mat.Y0, rel=1e-10)          # on the yield surface
    assert np.linalg.det(one["be"][0]) == pytest.approx(1.0, abs=1e-12)   # plastic incompressibility
    # accumulated equivalent plastic strain = total − elastic equivalent log strain
    eps_eq = abs(np.log(lam))
    assert one["eps_p"][0] == pytest.approx(eps_eq - mat.Y0 / (3 * mat.G), rel=1e-9)
    assert many["eps_p"][0] == pytest.approx(one["eps_p"][0], rel=1e-9)
    # dissipation Y·ε_p turned into heat (energy e = stored shear + dissipated, J = 1)
    W = mat.Y0 ** 2 / (6 * mat.G)                                  # G·|dev ε_e|², |τ_dev| = √(2/3) Y
    assert one["e"][0] * mat.rho0 == pytest.approx(W + mat.Y0 * one["eps_p"][0], rel=1e-6)


def test_objectivity_under_rigid_rotation():
    mat = MaterialModel(DATA)
    rng = np.random.default_rng(1)
    n = 50
    F1 = np.eye(3) + 0.02 * rng.standard_normal((n, 3, 3))
    F2 = F1 + 0.03 * rng.standard_normal((n, 3, 3))
    Q = Rotation.random(n, random_state=2).as_matrix()
    a = mat.init_state(n)
    mat.update(a, F1, 1e-12)
    b = {k: v.copy() for k, v in a.items()}
    sa = mat.update(a, F2, 1e-12)
    sb = mat.update(b, Q @ F2, 1e-12)
    QsQ = Q @ sa @ np.swapaxes(Q, 1, 2)
    assert np.max(np.abs(sb - QsQ)) < 1e-9 * np.max(np.abs(sa))
    assert np.max(a["eps_p"]) > 0                                   # the step was plastic somewhere
    for k in ("e", "p", "eps_p", "T", "damage"):
        assert np.allclose(a[k], b[k], rtol=1e-10, atol=1e-12)


def test_diagonal_fast_path_equals_eigen_path():
    """The 1D fast path (F, b_e diagonal) equals the general path in a rotated frame."""
    mat = MaterialModel(DATA)
    Q = Rotation.from_euler("z", 0.4).as_matrix()
    a, b = mat.init_state(3), mat.init_state(3)
    for k in range(1, 30):
        d = np.array([[1 - 0.01 * k, 1 + 0.02 * k, 1.0], [1 + 0.004 * k, 1.0, 1.0],
                      [1 - 0.03 * k, 1 + 0.05 * k, 1.0]])
        F = np.zeros((3, 3, 3))
        F[:, [0, 1, 2], [0, 1, 2]] = d
        sa = mat.update(a, F, 1e-12)
        sb = mat.update(b, Q @ F @ Q.T, 1e-12)
    assert np.max(np.abs(Q.T @ sb @ Q - sa)) < 1e-8 * np.max(np.abs(sa))
    assert np.allclose(a["e"], b["e"], rtol=1e-10)


def test_general_path_takes_the_diagonal_path_s_trapezoidal_dissipation_with_a_viscous_strength():
    """With the Bingham viscosity (η = 100 Pa s, the shipped value) the general 3×3 path in a frame
    rotated against the principal axes gives the diagonal path's stress AND energy: both take the
    trapezoidal dissipation D = ½(τ_n + τ_{n+1})·Δε − ΔW_s (the general path through the old strain's
    projections on the trial's principal directions). With the backward-Euler form the general path
    left the energy 1e-3 relative apart (the (r, z) channel's 1.1 % energy balance)."""
    mat = MaterialModel(lif_model_data(viscosity=100.0))
    Q = Rotation.from_euler("zx", (0.4, 0.7)).as_matrix()
    a, b = mat.init_state(3), mat.init_state(3)
    dt = 2e-12
    for k in range(1, 40):
        d = np.array([[1 - 0.004 * k, 1 + 0.006 * k, 1.0], [1 + 0.003 * k, 1.0 - 0.001 * k, 1.0],
                      [1 - 0.008 * k, 1 + 0.01 * k, 1.0]])
        F = np.zeros((3, 3, 3))
        F[:, [0, 1, 2], [0, 1, 2]] = d
        sa = mat.update(a, F, dt)
        sb = mat.update(b, Q @ F @ Q.T, dt)
    assert np.max(a["eps_p"]) > 0.05                               # plastic, with the overstress
    assert np.max(np.abs(Q.T @ sb @ Q - sa)) < 1e-8 * np.max(np.abs(sa))
    assert np.allclose(a["e"], b["e"], rtol=1e-9)
    assert np.allclose(a["T"], b["T"], rtol=1e-9)


def test_thermal_softening_and_melt_remove_strength():
    mat = MaterialModel(DATA)
    T0, Tm0 = DATA["reference"]["T0"], DATA["thermal"]["Tm"]
    Y = mat.yield_strength(np.zeros(3), np.array([T0, 0.5 * (T0 + Tm0), Tm0]),
                           np.full(3, Tm0), np.zeros(3, bool), np.array([False, False, True]))
    assert Y == pytest.approx([mat.Y0, 0.5 * mat.Y0, 0.0])
    # a molten point carries no deviatoric stress under shear
    st = mat.init_state(1)
    st["e_v"][:] = DATA["thermal"]["cp"] * (Tm0 - T0) + 0.5 * DATA["thermal"]["latent_heat_fusion"]
    st["e"][:] = st["e_v"]
    st["p"][:] = mat.pressure(mat.rho0, st["e_v"])
    F = np.eye(3)[None].copy()
    F[0, 0, 1] = 0.05
    sig = mat.update(st, F, 1e-12)
    assert st["melted"][0] and _vm(sig[0]) < 1e-6 * mat.Y0
    # sound speed drops from longitudinal to bulk on melting
    c_solid = MaterialModel(DATA).sound_speed(MaterialModel(DATA).init_state(1))[0]
    c0 = DATA["hugoniot"]["c0"]
    assert c_solid == pytest.approx(np.sqrt(c0 ** 2 + 4 * mat.G / (3 * mat.rho0)), rel=1e-9)
    assert mat.sound_speed(st)[0] < c_solid * 0.85


def test_strength_off_is_hydrodynamic():
    mat = MaterialModel(DATA, effects={"strength": False})
    st = mat.init_state(1)
    F = np.diag([0.9, 1.0, 1.0])[None]
    sig = mat.update(st, F, 1e-12)
    assert np.allclose(np.diag(sig[0]), -st["p"][0]) and st["p"][0] > 0


def test_inverted_element_is_a_clear_run_error():
    from xcav.errors import SolverError
    mat = MaterialModel(DATA)
    st = mat.init_state(2)
    F = np.tile(np.eye(3), (2, 1, 1))
    F[1, 0, 0] = -0.1
    with pytest.raises(SolverError, match="inverted"):
        mat.update(st, F, 1e-12)


def test_incomplete_material_data_is_an_input_error():
    import copy
    from xcav.errors import InputError
    data = copy.deepcopy(DATA)
    del data["damage"]["spall_strength"]
    with pytest.raises(InputError, match=r"\[damage\] spall_strength"):
        MaterialModel(data)


@pytest.mark.parametrize("eta, rate", [(30.0, 1e7), (3.0, 1e8)])   # overstress 3ηε̇ = 0.9 GPa ≈ 2.5 Y
def test_bingham_overstress_at_constant_strain_rate(eta, rate):
    # [strength] viscosity η: isochoric uniaxial extension at a constant true strain rate ε̇ flows, once
    # the transient (relaxation time η/G = 0.6 / 0.06 ns ≪ the 5 / 0.5 ns run) is over, at
    # σ_eq = Y + 3 η ε̇ (all the deviatoric rate is plastic at steady state); η = 0 leaves the
    # rate-independent Y. Backward Euler is exact in the steady state, so two step sizes agree.
    import copy
    for dt_steps in (400, 1600):
        data = copy.deepcopy(DATA)
        data["strength"]["viscosity"] = eta
        mat = MaterialModel(data, effects=NOTHERM)
        st = mat.init_state(1)
        t_end = 0.05 / rate                            # 5 % strain: far beyond yield (Y/E ~ 0.3 %)
        dt = t_end / dt_steps
        for k in range(1, dt_steps + 1):
            sig = mat.update(st, _iso_uniaxial(np.exp(rate * k * dt))[None], dt)
        assert _vm(sig[0]) == pytest.approx(mat.Y0 + 3 * eta * rate, rel=2e-3)
    mat0 = MaterialModel(DATA, effects=NOTHERM)
    assert mat0.eta_v == 0.0
    st = mat0.init_state(1)
    for k in range(1, 401):
        sig = mat0.update(st, _iso_uniaxial(np.exp(0.05 * k / 400))[None], 0.05 / rate / 400)
    assert _vm(sig[0]) == pytest.approx(mat0.Y0, rel=1e-9)


def test_strength_drop_at_fixed_strain_turns_stored_energy_into_heat():
    # a viscous overstress holds 1.2 GPa of shear (stored energy ~ σ²/6G); then the deformation stops and
    # the next step is long: the stress relaxes to Y at fixed F, no work is done, so the total
    # internal energy must not change — the released shear energy is heat (it was lost before:
    # the dissipation |τ_{n+1}| Δγ alone)
    import copy
    data = copy.deepcopy(DATA)
    data["strength"]["viscosity"] = 30.0
    mat = MaterialModel(data, effects=NOTHERM)
    st = mat.init_state(1)
    rate, n = 1e7, 400
    for k in range(1, n + 1):
        F = _iso_uniaxial(np.exp(rate * k * 0.05 / rate / n))[None]
        sig = mat.update(st, F, 0.05 / rate / n)
    assert _vm(sig[0]) > 3 * mat.Y0
    e0, W0, T0 = st["e"][0], st["W_s"][0], st["T"][0]
    sig = mat.update(st, F, 1e-3)                      # the same F, a long step: relaxed to the yield surface
    assert _vm(sig[0]) == pytest.approx(mat.Y0, rel=1e-5)
    assert st["W_s"][0] < 0.2 * W0
    assert st["e"][0] == pytest.approx(e0, rel=1e-12)  # energy conserved at fixed strain
    assert st["T"][0] > T0                             # the released energy heats


def test_negative_viscosity_is_a_one_line_error():
    import copy
    from xcav.errors import InputError
    data = copy.deepcopy(DATA)
    data["strength"]["viscosity"] = -1.0
    with pytest.raises(InputError, match="viscosity"):
        MaterialModel(data)
