"""The meridian shear part of the channel's artificial viscosity (``channel_kernel.shear_viscosity``,
``ChannelSettings.shear_viscosity``): in fluid points (molten or cracked, no shear stiffness) a
viscous shear stress s = 2 μ D_rz, μ = ρ c_L c h (the bulk q's linear coefficient), its power booked
as heat. A node-row zigzag of v_r (the molten wall's isochoric mesh mode) decays at the exact rate
of the lumped-mass chain, 4 ν / h² (ν = μ/ρ); the kinetic energy it loses is the booked heat; a
z-invariant (strip) flow, a rigid axial translation and a homogeneous radial expansion carry no shear
stress."""
from mpi4py import MPI  # noqa: F401  (before dolfinx)

import math

import numpy as np

from continuum.solid.viscosity import C_LIN


def _block(h=0.1e-6, r0=50e-6, n_r=3, n_z=10):
    """A uniform block of square cells h × h far from the axis (R in [r0, r0 + n_r h], Z in [0, n_z h])."""
    from continuum.solid.channel import Element, MeridianOperators
    from meshes.channel import channel_nodes, meridian_mesh
    nodes = channel_nodes(r0, r0 + n_r * h, n_z * h, h, h, 1.0, 1.0, h, h)
    ops = MeridianOperators(meridian_mesh(MPI.COMM_SELF, nodes), 2638.0)
    return ops, Element(ops)


def _shear(ops, el, v, mu):
    from continuum.solid import channel_kernel as ck
    n_q = len(ops.W)
    s, pw, C = np.zeros(n_q), np.zeros(n_q), np.zeros((len(ops.X), 2))
    ck.shear_viscosity(el.n_pt, *el.P[:4], ops.W, np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1]),
                       *el.Fq[:4], el.J0, mu, np.ones(n_q, np.uint8), s, pw, C)
    _shear.C = C
    return s, pw


def test_zigzag_mode_decays_at_the_chain_rate_and_its_work_is_the_booked_heat():
    h, rho, c = 0.1e-6, 2638.0, 5150.0
    ops, el = _block(h)
    X = ops.X
    el.kinematics(np.zeros_like(X))
    mu = np.full(ops.n_cells, rho * C_LIN * c * h)
    lam = 4.0 * (mu[0] / rho) / h ** 2                    # velocity decay rate of the (−1)^k mode, 1/s
    row = np.rint(X[:, 1] / h).astype(int)
    A = 10.0
    v = np.zeros_like(X)
    v[:, 0] = A * (-1.0) ** row
    M = ops.M
    KE0 = 0.5 * float(np.sum(M * v[:, 0] ** 2))
    dt = 0.01 / lam
    n = 100
    heat = 0.0
    sig = np.zeros((len(ops.W), 3, 3))
    # v_r only (v_z held 0: the block's free R faces would otherwise carry the shear traction into v_z):
    # the (−1)^k mode is then an exact eigenmode of the lumped free–free chain along Z
    for _ in range(n):                                     # v' = −f(v)/M, midpoint in time (u fixed)
        s, pw = _shear(ops, el, v, mu)
        sig[:, 0, 1] = sig[:, 1, 0] = s
        f = el.force(sig, np.zeros(ops.n_cells)).copy()
        f[:, 1] = 0.0
        vh = v - 0.5 * dt * f / M[:, None]
        s, pw = _shear(ops, el, vh, mu)
        sig[:, 0, 1] = sig[:, 1, 0] = s
        f = el.force(sig, np.zeros(ops.n_cells)).copy()
        f[:, 1] = 0.0
        heat += dt * float(np.dot(ops.W, pw))
        # the viscous force's power is the booked one at the same velocity
        assert abs(float(np.sum(f * vh)) - float(np.dot(ops.W, pw))) < 1e-9 * float(np.dot(ops.W, pw))
        v = v - dt * f / M[:, None]
    # the step bound's Gershgorin estimate of the damping rate is above the mode's true rate, not far
    s, pw = _shear(ops, el, v, mu)
    rate = _shear.C[:, 0] / M
    assert lam <= rate.max() <= 4.0 * lam, (rate.max() / lam)
    amp = v[:, 0] * (-1.0) ** row
    ratio = amp / A
    assert np.allclose(ratio, math.exp(-lam * n * dt), rtol=2e-3), (ratio.min(), ratio.max(), math.exp(-lam * n * dt))
    KE1 = 0.5 * float(np.sum(M * v[:, 0] ** 2))
    assert abs((KE0 - KE1) - heat) < 2e-3 * (KE0 - KE1)    # the kinetic energy lost is the booked heat
    assert KE1 < 0.2 * KE0


def test_strip_translation_and_radial_expansion_carry_no_shear_stress():
    h = 0.1e-6
    ops, el = _block(h)
    X = ops.X
    R = X[:, 0]
    u = np.stack([0.3e-6 * (R / R.max()) ** 2, np.zeros_like(R)], axis=1)   # a z-invariant deformed strip
    assert el.kinematics(u) > 0
    mu = np.full(ops.n_cells, 1.0)
    for v in (np.stack([300.0 * (R.min() / R), np.zeros_like(R)], axis=1),      # the strip's radial flow
              np.stack([np.zeros_like(R), np.full_like(R, 500.0)], axis=1)):    # rigid axial translation
        s, pw = _shear(ops, el, v, mu)
        assert np.max(np.abs(s)) < 1e-3, np.max(np.abs(s))     # round-off of rates ~ 1e7 1/s
    # a homogeneous in-plane expansion x = (1 + a t) X: L = a I, no D_rz
    el.kinematics(np.zeros_like(X))
    s, pw = _shear(ops, el, 1e6 * X, mu)
    assert np.max(np.abs(s)) < 1e-9 * 1e6 and np.all(pw >= 0)


def _edge(ops, v, k, fluid=None):
    from continuum.solid import channel_kernel as ck
    n_c = ops.n_cells
    f, P, C = np.zeros((len(ops.X), 2)), np.zeros(n_c), np.zeros(len(ops.X))
    fl = np.ones(n_c, np.uint8) if fluid is None else fluid
    ck.edge_shear(ops.X, np.zeros_like(ops.X), np.ascontiguousarray(v), np.ascontiguousarray(ops.cells, np.int64),
                  fl, k, f, P, C)
    return f, P, C


def test_edge_viscosity_damps_the_zigzag_at_the_same_rate_and_books_its_work():
    """The edge form (``channel_kernel.edge_shear``): on square cells the (−1)^k zigzag of v_r decays at
    4 c_L c / h — the tensor form's rate 4 ν/h² with ν = c_L c h — with no axial force; the work of its
    forces is the booked power; strip flow, translation and homogeneous expansion feel no force."""
    h, rho, c = 0.1e-6, 2638.0, 5150.0
    ops, el = _block(h, r0=500e-6)
    X = ops.X
    k = np.full(ops.n_cells, rho * C_LIN * c)
    lam = 4.0 * C_LIN * c / h
    row = np.rint(X[:, 1] / h).astype(int)
    A = 10.0
    v = np.zeros_like(X)
    v[:, 0] = A * (-1.0) ** row
    M = ops.M
    KE0 = 0.5 * float(np.sum(M[:, None] * v ** 2))
    f, P, C = _edge(ops, v, k)
    assert np.max(np.abs(f[:, 1])) < 1e-12 * np.max(np.abs(f[:, 0]))
    assert np.allclose(-f[:, 0] / (M * v[:, 0]), lam, rtol=5e-3)
    assert lam <= (C / M).max() <= 4.0 * lam
    dt, n, heat = 0.01 / lam, 100, 0.0
    for _ in range(n):                                     # midpoint in time
        f, P, C = _edge(ops, v, k)
        vh = v + 0.5 * dt * f / M[:, None]
        f, P, C = _edge(ops, vh, k)
        assert abs(float(np.sum(f * vh)) + P.sum()) < 1e-9 * P.sum()
        heat += dt * P.sum()
        v = v + dt * f / M[:, None]
    assert np.allclose(v[:, 0] * (-1.0) ** row / A, math.exp(-lam * n * dt), rtol=5e-3)
    KE1 = 0.5 * float(np.sum(M[:, None] * v ** 2))
    assert abs((KE0 - KE1) - heat) < 2e-3 * (KE0 - KE1)
    R = X[:, 0]
    for w in (np.stack([300.0 * (R.min() / R), np.zeros_like(R)], axis=1),
              np.stack([np.zeros_like(R), np.full_like(R, 500.0)], axis=1), 1e6 * X):
        f, P, C = _edge(ops, w, k)
        assert np.max(np.abs(f)) < 1e-9 * np.max(np.abs(k)) * h * 2 * math.pi * R.max() * 1e3
    # not in the cells that are not fluid
    f, P, C = _edge(ops, v, k, fluid=np.zeros(ops.n_cells, np.uint8))
    assert not f.any() and not P.any()


def test_z_invariant_strip_is_unchanged_by_the_shear_viscosity():
    """The z-invariant strip at 390 µm (ξ2, the LiF model: its wall melts; gas piston; the wall-layer
    rezone on, so the shear viscosity acts from D/c_L on) to 1 ns: with the shear viscosity (tensor
    and edge forms) and without it the wall radius agrees to round-off — a z-invariant flow has no
    D_rz and no edge rotation (the issue's strip vs slice checks therefore stand unchanged)."""
    from lif_testdata import lif_model_data
    from coupling.beam import Beam
    from continuum.solid.channel import ChannelProblem, ChannelSettings, run_channel
    from continuum.solid.piston import piston_params
    from continuum.solid.problem import solid_material
    mat = lif_model_data()
    beam = Beam(pulse_energy=81e-6, fwhm=0.41e-6, photon_energy_eV=9000.0, m2=3.0, formula="LiF",
                density=2638.0, attenuation_length=475e-6)
    z = 390e-6
    rb, xi = float(beam.r_beam(z)), float(beam.xi_axis(z))
    hz = rb / 4
    runs = {}
    for sv in ("off", "tensor", "edge"):
        runs[sv] = run_channel(ChannelProblem(material=solid_material(mat), piston=piston_params(mat), r_wall=rb, xi=xi,
                                              depth0=z, z_max=2 * hz, r_out=20e-6, surface_bc="roller", t_end=1e-9),
                               ChannelSettings(n_wall=4, grading=1.1, h_max=1e-6, n_history=100, h_surf=0.999 * hz,
                                               grading_z=1.0, rezone_wall=True, shear_viscosity=sv))
    r0 = runs["off"].r_wall
    assert r0[-1, 0] > 4 * rb                              # it expanded (and melted) past the rezone's start
    for sv in ("tensor", "edge"):
        assert np.max(np.abs(runs[sv].r_wall - r0)) < 1e-12 * r0.max(), sv
        assert runs[sv].info["shear_viscosity_J"] < 1e-12 * runs[sv].energy["piston_work"][-1]


def test_shear_viscosity_setting_is_checked():
    import pytest
    from continuum.solid.channel import ChannelSettings
    from xcav.errors import InputError
    with pytest.raises(InputError, match="shear_viscosity"):
        ChannelSettings(shear_viscosity="on")


def _hg(ops, u, v, k, h):
    from continuum.solid import channel_kernel as ck
    n_c = ops.n_cells
    f, P, C = np.zeros((len(ops.X), 2)), np.zeros(n_c), np.zeros(len(ops.X))
    ck.hourglass_viscosity(ops.X, np.ascontiguousarray(u), np.ascontiguousarray(v),
                           np.ascontiguousarray(ops.cells, np.int64), np.ones(n_c, np.uint8), k, h, f, P, C)
    return f, P, C


def test_hourglass_viscosity_damps_the_checkerboard_and_leaves_linear_fields_alone():
    """The viscous hourglass resistance (``channel_kernel.hourglass_viscosity``): the checkerboard
    v_r = A (−1)^{row+col} (every cell's bilinear hourglass, the fluid cell's zero-energy mode) decays
    at 4 c_L c / h on square cells, its force's work is the booked power; on a randomly distorted
    mesh any linear velocity field (translation, expansion, shear, rotation) feels no force."""
    h, rho, c = 0.1e-6, 2638.0, 5150.0
    ops, el = _block(h, r0=500e-6)
    X = ops.X
    k = np.full(ops.n_cells, rho * C_LIN * c)
    hh = np.full(ops.n_cells, h)
    lam = 4.0 * C_LIN * c / h
    idx = np.rint((X - X.min(axis=0)) / h).astype(int)
    v = np.zeros_like(X)
    v[:, 0] = 10.0 * (-1.0) ** (idx[:, 0] + idx[:, 1])
    M = ops.M
    f, P, C = _hg(ops, np.zeros_like(X), v, k, hh)
    assert np.allclose(-f[:, 0] / (M * v[:, 0]), lam, rtol=5e-3)
    assert np.max(np.abs(f[:, 1])) < 1e-12 * np.max(np.abs(f[:, 0]))
    assert abs(float(np.sum(f * v)) + P.sum()) < 1e-12 * P.sum()
    assert lam <= (C / M).max() <= 4.0 * lam
    rng = np.random.default_rng(1)
    u = 0.2 * h * (rng.random(X.shape) - 0.5)
    xc = X + u
    for L in ([[1.0, 0.0], [0.0, 1.0]], [[0.0, 1.0], [0.0, 0.0]], [[0.0, 1.0], [-1.0, 0.0]], [[0.3, -0.7], [0.2, 0.5]]):
        w = 1e9 * xc @ np.asarray(L).T + np.array([30.0, -50.0])
        f, P, C = _hg(ops, u, w, k, hh)
        assert np.max(np.abs(f)) < 1e-9 * float(k[0]) * 2 * math.pi * 501e-6 * h * 1e3, L


def test_scene_keys_reach_the_settings():
    from pathlib import Path
    import pytest
    from coupling.scene import load_scene
    from coupling.stages.channel import channel_settings
    path = Path(__file__).resolve().parents[1] / "scenes" / "channel.toml"
    st = channel_settings(load_scene(path))
    assert st.shear_viscosity == "off" and st.hourglass_viscosity is False
    st = channel_settings(load_scene(path, ["channel.shear_viscosity=edge", "channel.hourglass_viscosity=true"]))
    assert st.shear_viscosity == "edge" and st.hourglass_viscosity is True
    with pytest.raises(Exception, match="shear_viscosity"):
        load_scene(path, ["channel.shear_viscosity=on"])


def test_miniature_channel_books_the_viscous_heat_in_its_balance(tmp_path):
    """The 3 µm miniature ξ2 channel (erosion, rezone) to 0.7 ns with the edge shear viscosity and
    the hourglass resistance on (from D/c_L ≈ 0.44 ns): their work is heat inside the balance —
    piston work = KE + IE + outflow + ejecta and the mechanical form close to 1 % (measured 0.6 % /
    0.2 % with each alone), the booked heat a small positive part of the piston work (measured
    0.66 % edge, 0.21 % hourglass)."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).parent))
    from test_channel_stage import _mini
    from continuum.materials import load_material
    from continuum.solid.channel import run_channel
    from coupling.stages.channel import _beam, channel_problem, channel_settings
    from coupling.stages.slice import _piston
    sc = _mini(tmp_path, t_end="0.7 ns", field_times=[])
    mat = load_material("LiF")
    res = run_channel(channel_problem(sc, _beam(sc, mat), mat, _piston(sc, mat, None)),
                      channel_settings(sc, shear_viscosity="edge", hourglass_viscosity=True))
    E = res.energy
    assert E["balance_error"] < 0.01 and E["mechanical_error"] < 0.01
    assert 1e-4 * E["piston_work"][-1] < res.info["shear_viscosity_J"] < 0.05 * E["piston_work"][-1]
