r"""Meshes of the axisymmetric (r, z) meridian plane (gmsh -> .msh -> DOLFINx), structured quads.

Two geometries, both topologically a rectangle of (n_r × n_z) bilinear quadrilaterals whose node
positions are computed here and handed to gmsh as a discrete surface (nodes + elements, so the
size laws hold exactly, as in ``meshes.radial``), tagged with physical groups and written to a
``.msh`` file that ``dolfinx.io.gmsh.read_from_msh`` reads back with its boundary tags.

*Channel* (:func:`channel_nodes`): coordinates x = (r, z), z the depth below the free surface
(z ≥ 0 into the crystal). The solid is

.. math::  r_w(z) \le r \le r_{out},\qquad 0 \le z \le z_{max},

with the cavity wall r = r_w(z) (the heated radius: a callable, e.g. the beam radius of Eq. 3, or
an array given on the z nodes), the free surface z = 0, the far radial boundary r = r_out and the
bottom z = z_max (the channel continues below it; the solver puts a plane-strain roller there,
where the solution is the depth slice's). Element-size laws (the parameters):

* radial, at every depth: the k-th element from the wall has length h_wall q_r^k until h_max
  (``meshes.radial.graded_nodes``, the slice's law), scaled to the local span r_out − r_w(z);
* axial: the k-th element below the surface has length h_surf q_z^k until h_zmax (the same law
  on [0, z_max]).

*Spherical cavity* (:func:`sphere_nodes`, the verification geometry): a quarter of the spherical
shell a ≤ ρ ≤ b, r = ρ sin θ, z = ρ cos θ, 0 ≤ θ ≤ π/2 (θ = 0 the axis r = 0, θ = π/2 the
symmetry plane z = 0), radial law as above, n_theta equal angles.

Boundary tags (facets, dim 1): ``wall`` 1 (the cavity wall), ``outer`` 2 (far boundary),
``surface`` 3 (channel: z = 0), ``bottom`` 4 (channel: z = z_max), ``axis`` 5 (sphere: r = 0),
``plane`` 6 (sphere: z = 0); cells ``solid`` 10. Bad geometry (the wall outside the domain,
non-positive sizes, a grading below 1) raises ``xcav.errors.InputError`` naming the quantity
(``ChannelMesh.<field>``): one line.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np

from xcav.errors import InputError

from meshes.radial import graded_nodes, save_model_atomically, write_and_read_msh

WALL_TAG, OUTER_TAG, SURFACE_TAG, BOTTOM_TAG, AXIS_TAG, PLANE_TAG, SOLID_TAG = 1, 2, 3, 4, 5, 6, 10
TAG_NAMES = {WALL_TAG: "wall", OUTER_TAG: "outer", SURFACE_TAG: "surface", BOTTOM_TAG: "bottom",
             AXIS_TAG: "axis", PLANE_TAG: "plane"}


def _positive(name: str, v) -> float:
    if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
        raise InputError(f"ChannelMesh.{name}", v, "a positive finite length")
    return float(v)


def _grading(name: str, q) -> float:
    if not (isinstance(q, (int, float)) and math.isfinite(q) and q >= 1.0):
        raise InputError(f"ChannelMesh.{name}", q, "a geometric grading ratio >= 1")
    return float(q)


def _law(x0: float, x1: float, h0: float, q: float, h_max: float | None, name: str) -> np.ndarray:
    """Nodes of the graded size law on [x0, x1] (``meshes.radial.graded_nodes``; x0 may be 0)."""
    if not (h0 < x1 - x0):
        raise InputError(f"ChannelMesh.{name}", h0, f"a first element shorter than the span {x1 - x0:.4g} m")
    # graded_nodes wants a positive start; the law is translation invariant (shift by the span, not
    # by a fixed length, so that round-off stays at the scale of the span)
    shift = 0.0 if x0 > 0 else (x1 - x0)
    return graded_nodes(x0 + shift, x1 + shift, h0, q, h_max) - shift


@dataclass(frozen=True)
class StructuredMesh:
    """Node coordinates (n_z + 1, n_r + 1, 2) of a structured meridian mesh and its kind."""
    x: np.ndarray
    kind: str                  # "channel" | "sphere"

    @property
    def shape(self) -> tuple[int, int]:
        return self.x.shape[1] - 1, self.x.shape[0] - 1        # (n_r, n_z)


def channel_nodes(r_wall, r_out: float, z_max: float, h_wall: float, h_surf: float,
                  q_r: float = 1.06, q_z: float = 1.06, h_max: float | None = None,
                  h_zmax: float | None = None) -> StructuredMesh:
    """Nodes of the channel mesh (module docstring). ``r_wall``: a callable r_w(z) (vectorised) or a
    number (a straight wall)."""
    r_out, z_max = _positive("r_out", r_out), _positive("z_max", z_max)
    h_wall, h_surf = _positive("h_wall", h_wall), _positive("h_surf", h_surf)
    q_r, q_z = _grading("q_r", q_r), _grading("q_z", q_z)
    if h_max is not None:
        _positive("h_max", h_max)
    if h_zmax is not None:
        _positive("h_zmax", h_zmax)
    z = _law(0.0, z_max, h_surf, q_z, h_zmax, "h_surf")
    rw = np.asarray(r_wall(z) if callable(r_wall) else np.full_like(z, float(r_wall)), dtype=float)
    if rw.shape != z.shape or not np.all(np.isfinite(rw)) or np.any(rw <= 0):
        raise InputError("ChannelMesh.r_wall", float(np.min(rw)) if rw.size else rw,
                         "a positive finite wall radius at every depth")
    if np.any(rw + h_wall >= r_out):
        raise InputError("ChannelMesh.r_wall", float(np.max(rw)),
                         f"a wall radius inside the domain: below r_out - h_wall = {r_out - h_wall:.4g} m")
    # one radial law, drawn at the widest wall (its first element is then at most h_wall everywhere)
    s = _law(float(rw.max()), r_out, h_wall, q_r, h_max, "h_wall")
    s = (s - s[0]) / (s[-1] - s[0])
    x = np.empty((len(z), len(s), 2))
    x[:, :, 0] = rw[:, None] + (r_out - rw)[:, None] * s[None, :]
    x[:, :, 1] = z[:, None]
    return StructuredMesh(x, "channel")


def sphere_nodes(a: float, b: float, h_wall: float, q: float = 1.06, h_max: float | None = None,
                 n_theta: int = 16) -> StructuredMesh:
    """Nodes of the quarter spherical shell a ≤ ρ ≤ b (module docstring)."""
    a, b, h_wall = _positive("a", a), _positive("b", b), _positive("h_wall", h_wall)
    q = _grading("q_r", q)
    if not b > a:
        raise InputError("ChannelMesh.b", b, f"an outer radius > the cavity radius {a:.4g} m")
    if not (isinstance(n_theta, int) and n_theta >= 2):
        raise InputError("ChannelMesh.n_theta", n_theta, "an integer >= 2")
    rho = _law(a, b, h_wall, q, h_max, "h_wall")
    th = np.linspace(0.0, 0.5 * math.pi, n_theta + 1)
    x = np.empty((len(th), len(rho), 2))
    x[:, :, 0] = rho[None, :] * np.sin(th)[:, None]
    x[:, :, 1] = rho[None, :] * np.cos(th)[:, None]
    x[0, :, 0] = 0.0                  # exactly on the axis
    x[-1, :, 1] = 0.0                 # exactly on the plane
    return StructuredMesh(x, "sphere")


def _boundary_tags(kind: str) -> tuple[int, int, int, int]:
    """Tags of the sides (i = 0, i = n_r, j = 0, j = n_z)."""
    if kind == "channel":
        return WALL_TAG, OUTER_TAG, SURFACE_TAG, BOTTOM_TAG
    return WALL_TAG, OUTER_TAG, AXIS_TAG, PLANE_TAG


def write_meridian_msh(path: str | Path, mesh: StructuredMesh) -> Path:
    """Write the structured mesh to a gmsh .msh file (atomic): a discrete surface of quads and its
    four discrete boundary curves, each a physical group."""
    import gmsh
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    x = mesh.x
    nz1, nr1 = x.shape[0], x.shape[1]
    idx = np.arange(nz1 * nr1).reshape(nz1, nr1) + 1            # gmsh node tags, 1-based
    quads = np.stack([idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]], axis=-1).reshape(-1, 4)
    # counter-clockwise in (r, z): flip the node order where the signed area is negative
    xy = np.concatenate([x.reshape(-1, 2), np.zeros((nz1 * nr1, 1))], axis=1)
    p = xy[quads - 1, :2]
    area = 0.5 * np.sum(p[:, :, 0] * np.roll(p[:, :, 1], -1, axis=1) - np.roll(p[:, :, 0], -1, axis=1) * p[:, :, 1],
                        axis=1)
    if np.any(area == 0.0):
        raise InputError("ChannelMesh", "geometry", "non-degenerate cells (a zero-area cell was generated)")
    quads[area < 0] = quads[area < 0][:, ::-1]
    sides = {  # (curve nodes in order) per tag
        "i0": idx[:, 0], "in": idx[:, -1], "j0": idx[0, :], "jn": idx[-1, :]}
    tags = dict(zip(("i0", "in", "j0", "jn"), _boundary_tags(mesh.kind)))
    initialized_here = not gmsh.isInitialized()
    if initialized_here:
        gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add(f"meridian_{mesh.kind}")
        s = gmsh.model.addDiscreteEntity(2)
        gmsh.model.mesh.addNodes(2, s, idx.ravel().tolist(), xy.ravel().tolist())
        gmsh.model.mesh.addElementsByType(s, 3, [], quads.ravel().tolist())
        for key, nodes in sides.items():
            c = gmsh.model.addDiscreteEntity(1)
            lines = np.stack([nodes[:-1], nodes[1:]], axis=1)
            gmsh.model.mesh.addElementsByType(c, 1, [], lines.ravel().tolist())
            gmsh.model.addPhysicalGroup(1, [c], tags[key], name=TAG_NAMES[tags[key]])
        gmsh.model.addPhysicalGroup(2, [s], SOLID_TAG, name="solid")
        save_model_atomically(path)
    finally:
        if initialized_here:
            gmsh.finalize()
    return path


def meridian_mesh(comm, mesh: StructuredMesh, directory: str | Path | None = None):
    """Write the mesh to .msh (rank 0 of ``comm``) and read it into DOLFINx on ``comm``.

    Returns ``dolfinx.io.gmsh.MeshData`` (mesh, cell_tags, facet_tags: the boundary tags above)."""
    n_r, n_z = mesh.shape
    return write_and_read_msh(comm, f"{mesh.kind}_{n_r}x{n_z}.msh", lambda path: write_meridian_msh(path, mesh),
                              gdim=2, directory=directory, prefix="xcav_meridian_")
