"""The (r, z) meridian meshes (meshes/channel.py): gmsh .msh -> DOLFINx with the boundary tags, the
size laws exactly as stated, the wall on the given profile, bad geometry as one-line input errors."""
from mpi4py import MPI  # noqa: F401  (before dolfinx)

import math

import numpy as np
import pytest

from xcav.errors import InputError
from meshes import channel as mc


def beam_radius(z, r0=0.205e-6, z_r=20e-6):
    """A beam-radius law of the Eq. 3 form, r0 sqrt(1 + (z/z_R)²) (z_R shortened so that the wall
    moves visibly over the mesh)."""
    return r0 * np.sqrt(1.0 + (np.asarray(z) / z_r) ** 2)


def _volume(data):
    import dolfinx.fem as fem
    import ufl
    R = ufl.SpatialCoordinate(data.mesh)[0]
    return fem.assemble_scalar(fem.form(2.0 * math.pi * R * ufl.dx(data.mesh)))


def test_channel_mesh_tags_sizes_and_volume(tmp_path):
    r_out, z_max, h_w, h_s = 10e-6, 30e-6, 0.04e-6, 0.08e-6
    nodes = mc.channel_nodes(beam_radius, r_out, z_max, h_wall=h_w, h_surf=h_s, q_r=1.1, q_z=1.1,
                             h_max=1e-6, h_zmax=2e-6)
    x = nodes.x
    n_r, n_z = nodes.shape
    # the wall follows the profile at every node depth; surface at z = 0, bottom at z_max
    assert np.allclose(x[:, 0, 0], beam_radius(x[:, 0, 1]), rtol=0, atol=1e-15)
    assert x[0, 0, 1] == 0.0 and x[-1, 0, 1] == pytest.approx(z_max, rel=1e-14)
    # size laws: first element at the (widest) wall = h_wall, first below the surface = h_surf,
    # geometric growth 1.1 then capped
    dr = np.diff(x[-1, :, 0])
    assert dr[0] == pytest.approx(h_w, rel=1e-9)
    assert dr[1] / dr[0] == pytest.approx(1.1, rel=1e-9)
    assert dr.max() <= 1e-6 * (1 + 1e-9) + 1e-12
    dz = np.diff(x[:, 0, 1])
    assert dz[0] == pytest.approx(h_s, rel=1e-9) and dz[1] / dz[0] == pytest.approx(1.1, rel=1e-9)
    # written to .msh, read by dolfinx.io.gmsh with the tags carried through
    data = mc.meridian_mesh(MPI.COMM_SELF, nodes, directory=tmp_path)
    assert list(tmp_path.glob("*.msh")), "the .msh file is kept in the given directory"
    assert data.mesh.topology.index_map(2).size_local == n_r * n_z
    tags, counts = np.unique(data.facet_tags.values, return_counts=True)
    assert dict(zip(tags.tolist(), counts.tolist())) == {mc.WALL_TAG: n_z, mc.OUTER_TAG: n_z,
                                                         mc.SURFACE_TAG: n_r, mc.BOTTOM_TAG: n_r}
    assert {k for k in data.physical_groups} >= {"wall", "outer", "surface", "bottom", "solid"}
    # wall facets lie on the profile, surface facets at z = 0
    import dolfinx.mesh as dmesh
    g = data.mesh.geometry.x
    data.mesh.topology.create_connectivity(1, 0)
    f2v = data.mesh.topology.connectivity(1, 0)
    gi = dmesh.entities_to_geometry(data.mesh, 1, data.facet_tags.find(mc.WALL_TAG))
    assert np.allclose(g[gi][:, :, 0], beam_radius(g[gi][:, :, 1]), rtol=1e-12, atol=0)
    gs = dmesh.entities_to_geometry(data.mesh, 1, data.facet_tags.find(mc.SURFACE_TAG))
    assert np.all(g[gs][:, :, 1] == 0.0)
    del f2v
    # volume of revolution: exact for the polygonal wall (r_w linear between the nodes)
    z = x[:, 0, 1]
    r = x[:, 0, 0]
    dz = np.diff(z)
    ra, rb = r[:-1], r[1:]
    v_hole = np.sum(math.pi * dz * (ra * ra + ra * rb + rb * rb) / 3.0)
    v_exact = math.pi * r_out ** 2 * z_max - v_hole
    assert _volume(data) == pytest.approx(v_exact, rel=1e-12)


def test_sphere_mesh_tags_and_volume():
    a, b, n_th = 1e-6, 8e-6, 24
    nodes = mc.sphere_nodes(a, b, h_wall=0.1e-6, q=1.1, h_max=1e-6, n_theta=n_th)
    data = mc.meridian_mesh(MPI.COMM_SELF, nodes)
    tags, counts = np.unique(data.facet_tags.values, return_counts=True)
    n_r = nodes.shape[0]
    assert dict(zip(tags.tolist(), counts.tolist())) == {mc.WALL_TAG: n_th, mc.OUTER_TAG: n_th,
                                                         mc.AXIS_TAG: n_r, mc.PLANE_TAG: n_r}
    # the quarter meridian revolved: a half shell made of n_θ conical frusta per radial ring.
    # Exact volume of the polygonal shell (chords of angle Δθ): 2π/3 Σ ρ³ sin... -> compare with the
    # round shell to the chord error (1 - sinc-like factor, (Δθ)²/... ≈ 4e-4 for 24 angles)
    v_round = 2.0 / 3.0 * math.pi * (b ** 3 - a ** 3)
    d = 0.5 * math.pi / n_th
    # polygon of n chords inscribed in the quarter circle, revolved (Pappus on each triangle fan):
    th = np.linspace(0, 0.5 * math.pi, n_th + 1)
    s, c = np.sin(th), np.cos(th)
    # volume of revolution of the fan of triangles (0, p_k, p_k+1) for unit radius: Σ (2π/3) r̄_k A_k... exact:
    area = 0.5 * (s[1:] * c[:-1] - s[:-1] * c[1:])           # signed triangle areas (unit radius)
    rbar = (s[:-1] + s[1:]) / 3.0                              # centroid radius (the apex at the origin)
    v_unit = np.sum(2.0 * math.pi * rbar * area)
    assert _volume(data) == pytest.approx(v_unit * (b ** 3 - a ** 3), rel=1e-12)
    assert abs(_volume(data) / v_round - 1) < 2 * d * d


@pytest.mark.parametrize("kwargs, quantity", [
    (dict(r_wall=12e-6), "ChannelMesh.r_wall"),                  # wall outside the domain
    (dict(r_wall=lambda z: 0.2e-6 - z), "ChannelMesh.r_wall"),   # wall crosses the axis
    (dict(h_wall=0.0), "ChannelMesh.h_wall"),
    (dict(h_surf=-1e-7), "ChannelMesh.h_surf"),
    (dict(q_z=0.9), "ChannelMesh.q_z"),
    (dict(z_max=float("nan")), "ChannelMesh.z_max"),
    (dict(h_surf=40e-6), "ChannelMesh.h_surf"),                  # first element longer than the depth
])
def test_bad_channel_geometry_is_one_line_input_error(kwargs, quantity):
    args = dict(r_wall=0.2e-6, r_out=10e-6, z_max=30e-6, h_wall=0.05e-6, h_surf=0.1e-6)
    args.update(kwargs)
    with pytest.raises(InputError) as e:
        mc.channel_nodes(**args)
    assert e.value.quantity == quantity
    assert "\n" not in str(e.value)


def test_bad_sphere_geometry():
    with pytest.raises(InputError, match="SphereMesh|ChannelMesh.b"):
        mc.sphere_nodes(2e-6, 1e-6, 0.1e-6)
    with pytest.raises(InputError, match="n_theta"):
        mc.sphere_nodes(1e-6, 5e-6, 0.1e-6, n_theta=1)
