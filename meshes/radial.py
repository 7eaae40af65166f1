"""1D radial mesh of a depth slice, graded toward the cavity wall (gmsh -> .msh -> DOLFINx).

Geometry: the reference interval R_b <= R <= R_out (R_b = cavity wall = beam radius at the
slice depth, R_out = outer radius). Element-size law (a parameter, ``grading``):

    h(R) = min(h_wall * q**k, h_max)          (geometric progression from the wall, k = element index)

i.e. the k-th element from the wall has length h_wall q^k until it reaches h_max, after which the
mesh is uniform. ``q = 1`` gives a uniform mesh. The node positions are computed here and handed
to gmsh as points joined by lines (one element per line, so the law is exact), tagged with
physical groups ``wall`` (point, tag 1), ``outer`` (point, tag 2) and ``solid`` (curve, tag 3).
The .msh file is written atomically and read back with ``dolfinx.io.gmsh.read_from_msh``.
"""
from __future__ import annotations

import os
from pathlib import Path
import tempfile

import numpy as np

WALL_TAG, OUTER_TAG, SOLID_TAG = 1, 2, 3


def graded_nodes(r_wall: float, r_out: float, h_wall: float, q: float = 1.05,
                 h_max: float | None = None) -> np.ndarray:
    """Node coordinates of the size law above; the last element is stretched to end on r_out."""
    if not (r_wall > 0 and r_out > r_wall):
        raise ValueError(f"need 0 < r_wall < r_out, got r_wall={r_wall!r}, r_out={r_out!r}")
    if not (0 < h_wall < r_out - r_wall):
        raise ValueError(f"need 0 < h_wall < r_out - r_wall, got h_wall={h_wall!r}")
    if not (q >= 1.0):
        raise ValueError(f"grading ratio q must be >= 1, got {q!r}")
    h_max = (r_out - r_wall) if h_max is None else max(h_max, h_wall)
    L = r_out - r_wall
    # lengths until the interval is filled; vectorised over a generous bound on the count
    if q == 1.0:
        n = int(np.ceil(L / h_wall))
        sizes = np.full(n, h_wall)
    else:
        k_cap = np.log(h_max / h_wall) / np.log(q)          # index where h reaches h_max
        n_geo = int(np.floor(k_cap)) + 1
        geo = h_wall * q ** np.arange(n_geo)
        cum = np.cumsum(geo)
        if cum[-1] >= L:
            n = int(np.searchsorted(cum, L)) + 1
            sizes = geo[:n]
        else:
            n_uni = int(np.ceil((L - cum[-1]) / h_max))
            sizes = np.concatenate([geo, np.full(n_uni, h_max)])
    x = r_wall + np.concatenate([[0.0], np.cumsum(sizes)])
    # end exactly on r_out: merge a sliver last element into its neighbour, then rescale the tail
    if len(x) > 2 and (x[-1] - r_out) > 0.5 * sizes[-1]:
        x = x[:-1]
    x[-1] = r_out
    if len(x) > 2 and x[-1] <= x[-2]:
        x = np.delete(x, -2)
    return x


def write_radial_msh(path: str | Path, nodes: np.ndarray) -> Path:
    """Write the 1D mesh with the given node coordinates to a gmsh .msh file (atomic)."""
    import gmsh
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    initialized_here = not gmsh.isInitialized()
    if initialized_here:
        gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("radial_slice")
        geo = gmsh.model.geo
        pts = [geo.addPoint(float(x), 0.0, 0.0) for x in nodes]
        lines = [geo.addLine(pts[i], pts[i + 1]) for i in range(len(pts) - 1)]
        for ln in lines:
            geo.mesh.setTransfiniteCurve(ln, 2)     # exactly one element per line
        geo.synchronize()
        gmsh.model.addPhysicalGroup(0, [pts[0]], WALL_TAG, name="wall")
        gmsh.model.addPhysicalGroup(0, [pts[-1]], OUTER_TAG, name="outer")
        gmsh.model.addPhysicalGroup(1, lines, SOLID_TAG, name="solid")
        gmsh.model.mesh.generate(1)
        save_model_atomically(path)
    finally:
        if initialized_here:
            gmsh.finalize()
    return path


def radial_mesh(comm, r_wall: float, r_out: float, h_wall: float, q: float = 1.05,
                h_max: float | None = None, directory: str | Path | None = None):
    """Build the graded mesh with gmsh, write it to .msh and read it into DOLFINx on ``comm``.

    Returns ``dolfinx.io.gmsh.MeshData`` (mesh, cell_tags, facet_tags = wall/outer points).
    The .msh is written on rank 0 of ``comm`` into ``directory`` (a temporary one if None).
    """
    nodes = graded_nodes(r_wall, r_out, h_wall, q, h_max)
    return write_and_read_msh(comm, f"radial_{len(nodes) - 1}.msh", lambda path: write_radial_msh(path, nodes),
                              gdim=1, directory=directory, prefix="xcav_radial_")


def save_model_atomically(path: Path) -> None:
    """Write gmsh's current model to ``path`` (MSH 4.1) through a temporary file in the same
    folder (a reader never sees half a mesh), then drop the model."""
    import gmsh
    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    fd, tmp = tempfile.mkstemp(suffix=".msh", dir=path.parent)
    os.close(fd)
    gmsh.write(tmp)
    os.replace(tmp, path)
    gmsh.model.remove()


def write_and_read_msh(comm, name: str, write, gdim: int, directory: str | Path | None = None,
                       prefix: str = "xcav_mesh_"):
    """``write(path)`` the .msh file ``name`` on rank 0 of ``comm`` (into ``directory``, a temporary
    one if None, removed afterwards) and read it into DOLFINx on ``comm`` with
    ``dolfinx.io.gmsh.read_from_msh``; returns its ``MeshData``. Shared by every mesh of ``meshes/``."""
    from dolfinx.io import gmsh as dgmsh
    tmpdir = None
    if directory is None:
        tmpdir = tempfile.TemporaryDirectory(prefix=prefix)
        directory = tmpdir.name
    path = Path(directory) / name
    if comm.rank == 0:
        write(path)
    comm.Barrier()
    import gmsh
    own = not gmsh.isInitialized()
    if own:
        gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    try:
        data = dgmsh.read_from_msh(str(path), comm, rank=0, gdim=gdim)
    finally:
        if own and gmsh.isInitialized():
            gmsh.finalize()
        if tmpdir is not None:
            comm.Barrier()
            if comm.rank == 0:
                tmpdir.cleanup()
    return data


def interval_mesh(comm, nodes):
    """DOLFINx interval mesh with exactly the given node coordinates (no gmsh): for meshes that
    follow a moving Lagrangian column (e.g. the slow stage's thermal mesh, whose nodes are the
    current radii of the solid's nodes plus the hot core's cells). All cells live on rank 0 of
    ``comm`` (a 1D column is small)."""
    import basix.ufl
    import dolfinx.mesh as dmesh
    import ufl
    x = np.asarray(nodes, float)
    if x.ndim != 1 or len(x) < 2 or np.any(np.diff(x) <= 0):
        raise ValueError("interval_mesh: node coordinates must increase")
    if comm.rank == 0:
        pts = x.reshape(-1, 1)
        cells = np.column_stack([np.arange(len(x) - 1), np.arange(1, len(x))]).astype(np.int64)
    else:
        pts = np.zeros((0, 1))
        cells = np.zeros((0, 2), dtype=np.int64)
    el = ufl.Mesh(basix.ufl.element("Lagrange", "interval", 1, shape=(1,)))
    return dmesh.create_mesh(comm, cells, el, pts)
