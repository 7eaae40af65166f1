"""The (r, z) channel solver's parts (continuum/solid/channel.py, channel_kernel.py): the compiled
element against its numpy reference, the per-segment gas piston against the Python law, the
problem's own input checks, and a clear physical message when a wall element inverts."""
from mpi4py import MPI  # noqa: F401  (before dolfinx)

import math

import numpy as np
import pytest

from continuum.materials import load_material
from continuum.solid.channel import (ChannelProblem, ChannelSettings, Element, MeridianOperators,
                                     SegmentPistons, SphereProblem, run_channel)
from continuum.solid.piston import GasPiston, PrescribedPressure, piston_params
from continuum.solid.problem import solid_material
from xcav.errors import InputError, SolverError


@pytest.fixture(scope="module")
def lif():
    return load_material("LiF")


@pytest.fixture(scope="module")
def element():
    from meshes.channel import channel_nodes, meridian_mesh
    nodes = channel_nodes(lambda z: 0.3e-6 + 0.01 * z, 5e-6, 4e-6, 0.1e-6, 0.2e-6, 1.2, 1.2, 1e-6, 1e-6)
    ops = MeridianOperators(meridian_mesh(MPI.COMM_SELF, nodes), 2638.0)
    return Element(ops)


def test_compiled_element_matches_numpy_reference(element):
    """Kinematics (F at the points and centres, J, J0, F̄), internal forces of a random stress and
    viscous pressure, and the cell sizes: the numba kernels equal the scipy/numpy expressions to
    round-off, for a random finite displacement."""
    el = element
    rng = np.random.default_rng(3)
    X = el.ops.X
    u = 0.05 * rng.normal(size=X.shape) * 0.1e-6 + 0.2 * X * np.array([1.0, 0.3])
    m = el.kinematics(u)
    kin, J0, F = el.kinematics_reference(u)
    assert m > 0
    for a, b in zip(el.Fq, kin[:5]):
        assert np.allclose(a, b, rtol=1e-12, atol=1e-14)
    assert np.allclose(el.J0, J0, rtol=1e-12) and np.allclose(el.J, kin[5], rtol=1e-12)
    assert np.allclose(el.F, F, rtol=1e-12, atol=1e-14)
    n_q, n_c = len(el.J), len(el.J0)
    sig = rng.normal(size=(n_q, 3, 3)) * 1e9
    sig[:, 0, 1] = sig[:, 1, 0]
    sig[:, :2, 2] = sig[:, 2, :2] = 0.0
    qc = np.abs(rng.normal(size=n_c)) * 1e8
    f = el.force(sig, qc).copy()
    f_ref = el.force_reference(u, sig, qc)
    assert np.allclose(f, f_ref, rtol=1e-10, atol=1e-12 * np.max(np.abs(f_ref)))
    assert np.allclose(el.size(u), el.size_reference(u), rtol=1e-13)


def test_rigid_translation_in_z_has_no_force_and_hydrostatic_stress_is_balanced(element):
    """Two exact statements of the discrete element: a rigid axial translation gives F = I; a
    uniform hydrostatic stress −p I (in equilibrium: ∂σ_rr/∂r + (σ_rr − σ_θθ)/r = 0) gives no
    force on any interior node (the patch test; exact for the mean-dilatation F-bar, whose
    volumetric work is the exactly integrated volume change — the centre-point F-bar left 2e-5 of
    the boundary forces on the interior nodes of this graded, non-affine mesh)."""
    el = element
    X = el.ops.X
    u = np.zeros_like(X)
    u[:, 1] = 1e-7
    el.kinematics(u)
    assert np.allclose(el.F[:, :2, :2], np.eye(2), atol=1e-14) and np.allclose(el.F[:, 2, 2], 1.0)
    u[:] = 0.0
    el.kinematics(u)
    sig = np.zeros((len(el.J), 3, 3))
    for a in range(3):
        sig[:, a, a] = -1e9
    f = el.force(sig, np.zeros(len(el.J0))).copy()
    from meshes.channel import WALL_TAG, OUTER_TAG, SURFACE_TAG, BOTTOM_TAG
    bnd = np.unique(np.concatenate([el.ops.nodes(t) for t in (WALL_TAG, OUTER_TAG, SURFACE_TAG, BOTTOM_TAG)]))
    inner = np.setdiff1d(np.arange(len(X)), bnd)
    assert np.max(np.abs(f[inner])) < 1e-12 * np.max(np.abs(f))


def test_segment_pistons_equal_the_python_law(lif):
    """Each wall segment's compiled gas piston (channel_kernel.column_pressure / column_stiffness)
    equals continuum.solid.piston.GasPiston of its depth, bit for bit, through expansion, the
    unloading and the liquid stop's arming."""
    pp = piston_params(lif)
    z = np.array([0.0, 20e-6, 100e-6, 390e-6])
    xi = 3e11 * np.exp(-z / 475e-6)
    r0 = 0.2e-6 * (1 + z / 1e-3)
    col = SegmentPistons(pp, xi, r0, z, 2638.0)
    ref = [GasPiston(pp, xi=float(x), r_b=float(r), z=float(zz), rho_material=2638.0) for x, r, zz in zip(xi, r0, z)]
    out, k = np.zeros(4), np.zeros(4)
    for t, fac in [(0.0, 1.0), (1e-9, 3.0), (5e-9, 6.0), (12e-9, 0.9), (20e-9, 0.5)]:
        r = r0 * fac
        col.pressure(t, r, out)
        col.stiffness(r, k)
        assert out.tolist() == [g(t, float(rr)) for g, rr in zip(ref, r)]
        assert k.tolist() == [g.stiffness(float(rr)) for g, rr in zip(ref, r)]


@pytest.mark.parametrize("kw, quantity", [
    (dict(z_max=0.0), "ChannelProblem.z_max"),
    (dict(r_out=0.25e-6), "ChannelProblem.r_out"),
    (dict(outer_bc="open"), "ChannelProblem.outer_bc"),
    (dict(surface_bc="fixed"), "ChannelProblem.surface_bc"),
    (dict(xi=-1.0), "ChannelProblem.xi"),
    (dict(depth0=-1e-6), "ChannelProblem.depth0"),
])
def test_channel_problem_checks_its_fields(lif, kw, quantity):
    args = dict(material=solid_material(lif), piston=piston_params(lif), r_wall=0.2e-6, z_max=10e-6, xi=3e11)
    args.update(kw)
    with pytest.raises(InputError) as e:
        ChannelProblem(**args)
    assert e.value.quantity == quantity


def test_settings_and_sphere_checks(lif):
    with pytest.raises(InputError, match="ChannelSettings.n_theta"):
        ChannelSettings(n_theta=1)
    with pytest.raises(InputError, match="SphereProblem.b"):
        SphereProblem(material=solid_material(lif), piston=PrescribedPressure(lambda t: 0.0), a=1e-6, b=1.2e-6)


def test_inverted_wall_element_stops_with_a_physical_message(lif):
    """A cavity pressure far beyond anything the crystal can carry (50 TPa, hydrodynamic, no
    viscosity) on a coarse strip crushes the wall cells: the run stops with a SolverError naming
    the inverted element and the time, not a NaN."""
    mat = solid_material(lif, {"strength": False, "damage": False, "melting": False})
    pb = ChannelProblem(material=mat, piston=PrescribedPressure(lambda t: -5e13), r_wall=1e-6, r_out=4e-6,
                        z_max=0.5e-6, surface_bc="roller", t_end=5e-9, artificial_viscosity=False)
    with pytest.raises(SolverError, match=r"inverted element at R=.* um, Z=.* um, t=.* ns"):
        run_channel(pb, ChannelSettings(n_wall=2, h_surf=0.25e-6, grading_z=1.0, h_max=0.5e-6))


def test_viscosity_length_is_the_cell_length_along_the_compression():
    """On a cell of radial length Δr and axial length Δz, a compression along r gives the shock
    viscosity the length Δr, one along z the length Δz (Wilkins: the element's length along the
    wave). With the smaller side instead (the first version), the strip's far-field cells
    (1 µm × 28 nm) had a 36× too small viscosity and the hydrodynamic 390 µm strip left the depth
    slice by 1.9 %; with this length it follows it to 0.015 %."""
    from meshes.channel import channel_nodes, meridian_mesh
    nodes = channel_nodes(0.3e-6, 5e-6, 4e-6, 0.1e-6, 0.2e-6, 1.2, 1.2, 1e-6, 1e-6)   # straight wall: rectangles
    el = Element(MeridianOperators(meridian_mesh(MPI.COMM_SELF, nodes), 2638.0))
    X = el.ops.X
    cells = el.ops.cells
    dr = np.ptp(X[cells, 0], axis=1)
    dz = np.ptp(X[cells, 1], axis=1)
    u = np.zeros_like(X)
    v = np.zeros_like(X)
    v[:, 0] = -1e3 * X[:, 0]                                   # radial compression
    h_r = el.visc_length(u, v).copy()
    v[:, 0] = 0.0
    v[:, 1] = -1e3 * X[:, 1]                                   # axial compression
    h_z = el.visc_length(u, v).copy()
    assert np.allclose(h_r, dr, rtol=1e-12)
    assert np.allclose(h_z, dz, rtol=1e-12)
    assert np.max(dr / dz) > 3 and np.min(dr / dz) < 0.6        # elongated both ways: a real test


def test_fields_at_output_times_write_a_paraview_series(lif, tmp_path):
    """Output times give nodal displacement / velocity and per-cell pressure, von Mises stress,
    damage and melt; written with coupling.fields.write_xdmf_series (XDMF 3 + HDF5) they read back
    with the values of the run: the largest displacement of the last frame is the wall's."""
    import h5py
    from coupling.fields import write_xdmf_series
    mat = solid_material(lif, {"damage": False, "melting": False})
    pb = SphereProblem(material=mat, piston=PrescribedPressure(lambda t: 1e8), a=1e-6, b=4e-6, outer_bc="dashpot",
                       t_end=0.3e-9, artificial_viscosity=False, output_times=(0.0, 0.1e-9, 0.3e-9))
    res = run_channel(pb, ChannelSettings(h_wall=0.2e-6, grading=1.2, h_max=0.5e-6, n_theta=8, n_history=20))
    # taken at the first step that reaches each time (the slice's rule; steps are ~3 ps here)
    for f, t_out in zip(res.fields, (0.0, 0.1e-9, 0.3e-9)):
        assert t_out <= f["t"] < t_out + 5e-12
    assert len(res.fields) == 3
    last = res.fields[-1]
    assert np.max(np.hypot(*last["u"].T)) == pytest.approx(
        np.max(np.hypot(*(res.x_wall[-1] - res.X_wall).T)), rel=1e-12)
    assert np.all(last["pressure"] != 0.0) and np.all(last["von_mises"] >= 0.0)
    steps = [(f["t"], {"displacement_r_m": f["u"][:, 0], "displacement_z_m": f["u"][:, 1]},
              {"pressure_Pa": f["pressure"], "von_mises_Pa": f["von_mises"], "damage": f["damage"], "melt": f["melt"]})
             for f in res.fields]
    units = {"displacement_r_m": "m", "displacement_z_m": "m", "pressure_Pa": "Pa", "von_mises_Pa": "Pa",
             "damage": "1", "melt": "1"}
    path = write_xdmf_series(tmp_path / "fields.xdmf", res.X_nodes, res.quads_ccw(), "quad", steps, units)
    assert path.exists()
    with h5py.File(path.with_suffix(".h5"), "r") as h5:
        names = []
        h5.visit(names.append)
        arrays = [h5[n][()] for n in names if isinstance(h5[n], h5py.Dataset)]
    assert any(a.shape == (len(res.X_nodes),) and np.allclose(a, last["u"][:, 0]) for a in arrays)
    # counter-clockwise cells: positive areas
    p = res.X_nodes[res.quads_ccw()]
    area = np.sum(p[:, :, 0] * np.roll(p[:, :, 1], -1, axis=1) - np.roll(p[:, :, 0], -1, axis=1) * p[:, :, 1], axis=1)
    assert np.all(area > 0)
