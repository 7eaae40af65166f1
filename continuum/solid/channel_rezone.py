r"""ALE rezone and conservative remap of the (r, z) channel's wall layer (``ChannelSettings.rezone_wall``).

The channel (``continuum.solid.channel``) is total-Lagrangian: its operators are integrals over the
*reference* mesh, mass = ρ0 × reference volume (measure 2π R dR dZ). Near the wall the Lagrangian cells
thin with the hoop stretch (∝ R/r) and shear where the molten wall flows up along it, until one
inverts. As in the depth slice (``continuum.solid.slice``: its rezone in the reference configuration,
exact overlap averages, the kinetic-energy change booked as heat and as the ``remap`` term of the
energy balance), the mesh is *rezoned in the reference configuration*: new reference nodes are chosen
so that their current images form a regular graded mesh again; the deformation is carried over by
re-evaluating the current map there, and every cell field is remapped by exact overlap integrals.

**Which nodes move.** The structured mesh (rows k of reference depth, columns j from the wall) has,
on each node row i, its crater boundary node j0(i) (the first node with a live cell around it: the
wall, or the crater's edge) and the layer's outer edge jL(i) (the first node farther than the layer
width ``D`` from it, in the initial mesh). The nodes j0 < j < jL whose four cells are live move; the
crater's (jagged) boundary, the layer edge, the outer and bottom corners and every node of an eroded
cell stay Lagrangian. Nodes of the free surface (row 0) and of the bottom roller (last row) slide
along their boundary: their reference depth stays Z_i, so the reference domain, and with it the
mass, is unchanged. The wall nodes below the crater (column 0, both wall cells live) slide along the
wall: their target is on the current wall polyline (arc length, the initial axial grading scaled to
the run's current length between its fixed ends), their reference point on the old reference wall
(a straight line for a constant r_w; for the beam radius r_b(z) the chord error is below 1e-9 of a
cell, which the coverage check below would see). With ``slide_crater`` (default off) the crater
boundary's nodes (on faces between a live and an eroded cell) inside a straight run of such faces
(two collinear boundary faces at the node, no other, the node on its run neighbours' reference chord)
slide along the run the same way (the initial Z or R grading scaled to the run's current length
between its fixed ends, the staircase's corners): moving along a straight reference edge, they
leave the live reference domain unchanged; the eroded cells' lumped shares, which change with such
a node, stay out of the dynamics' masses.

**Target mesh.** With d = x − X_init the displacement from the *initial* graded mesh, the target is
the discrete harmonic extension of d into the layer:

.. math:: \sum_{n\in\{E,W,N,S\}} a_n\,(d_n - d_{ij}) = 0,\qquad
          a_{E} = \frac{2}{h_E (h_E + h_W)},\ a_{W} = \frac{2}{h_W (h_E + h_W)}\ \text{(and N, S)},

with h the initial spacings (the Laplacian of the graded mesh: an affine deformation of the initial
mesh, a translation, the initial mesh itself are its exact solutions). On the free surface and the
bottom the 1D form holds along the current boundary polyline: the arc-length spacing of the initial
grading scaled to the current span (the slice's rule). For a z-invariant strip every row gets the
same 1D regrading, so it stays z-invariant. The wall's expansion is then spread over the layer
(the cells keep their initial grading, scaled), and the axial shear of the flowing wall over its
width instead of one cell.

**Carrying the state over.** Each target x* is located in the current mesh (the cell of the ±4
structured neighbourhood whose bilinear map x(s, t) = x*, Newton), which gives its reference point
X_new = X(s, t) (in the old reference cell) and velocity v(s, t) (the old FE field). The new reference
cells are straight-edged quadrilaterals in the old reference domain; a cell field y (per unit mass:
e, e_v, b_e, ε_p, damage, T, Y, σ, melt, ...) is remapped by the exact overlaps

.. math:: \bar y_n = \frac{\sum_o m_{no}\,\bar y_o}{\sum_o m_{no}},\qquad
          m_{no} = 2\pi\rho_0 \int_{Q_n\cap Q_o} R\,dA

(Sutherland–Hodgman clipping of the new quadrilateral against the two triangles of each old one,
∫R dA by Green's theorem — exact; ȳ_o the mass average of the old cell's Gauss points, 2×2 Gauss
integrates R det J of a bilinear cell exactly, so Σ_o m_no is the new cell's mass to round-off).
Only cells with a moved node change (a cell whose four nodes stay is its own overlap: unchanged).
So Σ m y is conserved to round-off for every field (internal energy, plastic work, damage ...), a
uniform state stays uniform. The density follows from the new geometry (ρ = ρ0 / J̄ of the new
cell: mass over current volume), F̄ from the new nodes; e is the remapped total energy, the stored
shear energy of the averaged b_e (≤ the average of the old ones) is recomputed and the EOS part
e_v = e − W_s/ρ0 takes the difference (as in the slice); pressure, temperature and phase follow from
the EOS at the new density (``MaterialModel.set_energy``). Damage and melt counts follow the
material's majority rule (≥ 0.5).

**Momentum and energy.** The axial momentum Σ M v_z (the conserved component in axisymmetry)
of the interpolated velocities is restored exactly by one uniform shift of v_z over the moved
nodes; the kinetic energy the remap loses is put into the internal energy of the remapped cells,
in proportion to their kinetic energy (the usual ALE correction; the slice's rule), and booked as
``energy["remap"]``: total energy is conserved by the remap to round-off.

A first-order (cell-average) remap: every rezone diffuses the remapped cells' fields over their
overlaps, and their intra-cell (Gauss-point) variation is replaced by the cell mean.

**The density the remap gives** (measured every rezone, ``WallRezone.consistency``; corrected with
``consistent``, ``ChannelSettings.rezone_consistent``, default off). The new reference quadrilateral
has straight edges between the preimages X_new of its corners; the preimage of the new *current*
quadrilateral's straight edges is not straight where F jumps between old cells, so a new cell's
remapped mass ρ0 ∫_{Q_n} R dA differs from the mass its current quadrilateral q_n overlaps,
Σ_o ρ_o ∫_{q_n ∩ q_o} r dA (ρ_o = ρ0 V_o / v_o, the old cell's mean density): its density
ρ0 V_n / v_n is off by a relative amount ∼ (the jump of F) × (the node's move). With ``consistent``
the new reference positions of the interior moved nodes are corrected (Gauss–Newton, least change,
steps halved to keep every reference cell positive and no worse than min(its corner sine, QMIN)) until
every covered new cell has the overlap density to 1e-10; the sliding boundary nodes keep their
preimages, so the reference domain, and the exact conservation of the remap below, are unchanged (the
fields are then remapped by the reference overlaps of the corrected cells). Cells on a sliding
boundary (the chord leaves the old polyline: not covered) keep the reference remap's density.

A sliding node's reference point and velocity are the old ones linear along the boundary edge its
target lies on (no search: a folded neighbour cell could capture a target on the boundary — it
once moved a wall node 60 nm off the reference wall).

**Gentle steps, local back-off.** Per rezone a node moves at most STEP = 0.3 of its shorter
neighbouring edge (along the row and along the column; sliding nodes in arc length), so every
remap is an overlap with the neighbouring cells only (the ±4 search window holds) and the remap's
diffusion stays small; the targets themselves come from the unlimited boundary targets (so a
z-invariant strip stays z-invariant). A node stays where its target is not found in the current
mesh, or where moving it would leave a remapped cell with a corner sine below min(its old one,
QMIN = 0.05) or non-positive at a Gauss point (current or reference); repeated until no cell
objects. The overlaps must cover every new cell's own mass to 1e-9 (else the rezone is refused).

**When.** Not before the first wave has crossed the layer (t ≥ D/c_L: before, the layer's
distortion is the shock's compression, which a rezone only smears; measured, a rezone at 0.01 ns
turned 13 % of the kinetic energy into heat). Then, every ``rezone_every`` steps, per live layer
cell with a movable node: the smallest corner sine of its current quadrilateral (shear) and its
size relative to its initial size (thinning). A rezone runs when a cell's corner sine is below
``rezone_quality`` and 0.1 below its value after the last rezone, or a cell has thinned below
``rezone_ratio`` (0.6, the slice's) of its size after the last rezone (per cell, so a cell the
rezone cannot mend asks again only when it got worse).

No material number is set here.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

WINDOW = 4           # the structured neighbourhood searched for a target's old cell (± cells)


# ------------------------------------------------------------------------------ compiled kernels
@njit(cache=True)
def _bilinear(x, y, s, t):
    """x(s, t) for the nodes of a grid cell in the order (k, j), (k, j+1), (k+1, j), (k+1, j+1)."""
    a = (1 - s) * (1 - t)
    b = s * (1 - t)
    c = (1 - s) * t
    d = s * t
    return a * x[0] + b * x[1] + c * x[2] + d * x[3], a * y[0] + b * y[1] + c * y[2] + d * y[3]


@njit(cache=True)
def locate(xo, Xo, vo, node, cell_alive, mi, mj, xt, Xn, vn, found_out):
    """For each moved node m (grid index (mi, mj)), find the live old cell of the ±WINDOW
    neighbourhood whose current bilinear map reaches the target xt[m] (Newton on x(s, t)); write its
    reference point Xn[m] and velocity vn[m]. Returns the number of targets not found."""
    nk, nj = cell_alive.shape
    fails = 0
    cx = np.empty(4)
    cy = np.empty(4)
    for m in range(mi.shape[0]):
        i, j = mi[m], mj[m]
        found = False
        best = 1e300
        for k in range(max(0, i - WINDOW), min(nk, i + WINDOW)):
            for jj in range(max(0, j - WINDOW), min(nj, j + WINDOW)):
                if not cell_alive[k, jj]:
                    continue
                ids = (node[k, jj], node[k, jj + 1], node[k + 1, jj], node[k + 1, jj + 1])
                for a in range(4):
                    cx[a] = xo[ids[a], 0]
                    cy[a] = xo[ids[a], 1]
                if (xt[m, 0] < cx.min() - 1e-12 * (abs(cx.max()) + 1e-30) or xt[m, 0] > cx.max() + 1e-12 * abs(cx.max())
                        or xt[m, 1] < cy.min() - 1e-9 * (cy.max() - cy.min()) - 1e-18
                        or xt[m, 1] > cy.max() + 1e-9 * (cy.max() - cy.min()) + 1e-18):
                    continue
                s, t = 0.5, 0.5
                ok = False
                for it in range(50):
                    px, py = _bilinear(cx, cy, s, t)
                    rx, ry = px - xt[m, 0], py - xt[m, 1]
                    dxs = (1 - t) * (cx[1] - cx[0]) + t * (cx[3] - cx[2])
                    dys = (1 - t) * (cy[1] - cy[0]) + t * (cy[3] - cy[2])
                    dxt = (1 - s) * (cx[2] - cx[0]) + s * (cx[3] - cx[1])
                    dyt = (1 - s) * (cy[2] - cy[0]) + s * (cy[3] - cy[1])
                    det = dxs * dyt - dxt * dys
                    if det == 0.0:
                        break
                    ds = (dyt * rx - dxt * ry) / det
                    dt_ = (-dys * rx + dxs * ry) / det
                    s -= ds
                    t -= dt_
                    # (s, t) to 1e-12: round-off of x ~ 1e-16 |x| over a cell of 1e-3 |x| is 1e-13
                    if abs(ds) < 1e-12 and abs(dt_) < 1e-12:
                        ok = True
                        break
                if not ok:
                    continue
                out = max(max(-s, s - 1.0), max(-t, t - 1.0))   # <= 0 inside
                if out < best:
                    best = out
                    cxr = np.empty(4)
                    cyr = np.empty(4)
                    for a in range(4):
                        cxr[a] = Xo[ids[a], 0]
                        cyr[a] = Xo[ids[a], 1]
                    Xn[m, 0], Xn[m, 1] = _bilinear(cxr, cyr, s, t)
                    for a in range(4):
                        cxr[a] = vo[ids[a], 0]
                        cyr[a] = vo[ids[a], 1]
                    vn[m, 0], vn[m, 1] = _bilinear(cxr, cyr, s, t)
                    if out <= 1e-9:
                        found = True
            if found:
                break
        if not found:
            fails += 1
        found_out[m] = 1 if found else 0
    return fails


@njit(cache=True)
def _clip(px, py, n, ax, ay, bx, by, qx, qy):
    """Sutherland–Hodgman: the polygon (px, py)[:n] clipped by the half-plane left of a -> b."""
    m = 0
    ex, ey = bx - ax, by - ay
    for a in range(n):
        b = (a + 1) % n
        da = ex * (py[a] - ay) - ey * (px[a] - ax)
        db = ex * (py[b] - ay) - ey * (px[b] - ax)
        if da >= 0:
            qx[m] = px[a]
            qy[m] = py[a]
            m += 1
        if (da >= 0) != (db >= 0):
            f = da / (da - db)
            qx[m] = px[a] + f * (px[b] - px[a])
            qy[m] = py[a] + f * (py[b] - py[a])
            m += 1
    return m


@njit(cache=True)
def _moment(px, py, n):
    """∫ R dA of a counter-clockwise polygon (Green's theorem)."""
    s = 0.0
    for a in range(n):
        b = (a + 1) % n
        s += (px[a] + px[b]) * (px[a] * py[b] - px[b] * py[a])
    return s / 6.0


@njit(cache=True)
def _quad(X, node, k, j, qx, qy):
    """The reference quadrilateral of grid cell (k, j), counter-clockwise in (R, Z)."""
    ids = (node[k, j], node[k, j + 1], node[k + 1, j + 1], node[k + 1, j])
    for a in range(4):
        qx[a] = X[ids[a], 0]
        qy[a] = X[ids[a], 1]


@njit(cache=True)
def overlaps(Xo, Xn, node, cell_alive, ak, aj, out_n, out_o, out_m, msum):
    """Exact overlap moments ∫_{Q_n ∩ Q_o} R dA of each affected new cell (ak, aj) with the live old
    cells of its ±WINDOW neighbourhood (old cells split into the two triangles of an interior
    diagonal). Writes (new, old grid-cell flat index, moment) triples; msum[a] = Σ_o moment and
    returns the count."""
    nk, nj = cell_alive.shape
    cnt = 0
    nx = np.empty(4)
    ny = np.empty(4)
    ox = np.empty(4)
    oy = np.empty(4)
    bufx = np.empty(16)
    bufy = np.empty(16)
    bx2 = np.empty(16)
    by2 = np.empty(16)
    for a in range(ak.shape[0]):
        k, j = ak[a], aj[a]
        _quad(Xn, node, k, j, nx, ny)
        nminx, nmaxx, nminy, nmaxy = nx.min(), nx.max(), ny.min(), ny.max()
        tot = 0.0
        for kk in range(max(0, k - WINDOW), min(nk, k + WINDOW + 1)):
            for jj in range(max(0, j - WINDOW), min(nj, j + WINDOW + 1)):
                if not cell_alive[kk, jj]:
                    continue
                _quad(Xo, node, kk, jj, ox, oy)
                if ox.max() <= nminx or ox.min() >= nmaxx or oy.max() <= nminy or oy.min() >= nmaxy:
                    continue
                # interior diagonal: 0-2 if both triangles are positive, else 1-3
                c1 = (ox[1] - ox[0]) * (oy[2] - oy[0]) - (oy[1] - oy[0]) * (ox[2] - ox[0])
                c2 = (ox[2] - ox[0]) * (oy[3] - oy[0]) - (oy[2] - oy[0]) * (ox[3] - ox[0])
                if c1 > 0 and c2 > 0:
                    tri = ((0, 1, 2), (0, 2, 3))
                else:
                    tri = ((1, 2, 3), (1, 3, 0))
                mom = 0.0
                for tr in tri:
                    for b in range(4):
                        bufx[b] = nx[b]
                        bufy[b] = ny[b]
                    n = 4
                    for e in range(3):
                        p0 = tr[e]
                        p1 = tr[(e + 1) % 3]
                        n = _clip(bufx, bufy, n, ox[p0], oy[p0], ox[p1], oy[p1], bx2, by2)
                        for b in range(n):
                            bufx[b] = bx2[b]
                            bufy[b] = by2[b]
                        if n < 3:
                            break
                    if n >= 3:
                        mom += _moment(bufx, bufy, n)
                if mom > 0.0:
                    out_n[cnt] = a
                    out_o[cnt] = kk * nj + jj
                    out_m[cnt] = mom
                    cnt += 1
                    tot += mom
        msum[a] = tot
    return cnt


@njit(cache=True)
def quad_quality(x, node, cell_alive, q):
    """Smallest corner sine of each live grid cell's current quadrilateral (1: rectangle,
    <= 0: a corner at 180° or more, an inverted or non-convex cell); dead cells 1."""
    nk, nj = cell_alive.shape
    px = np.empty(4)
    py = np.empty(4)
    for k in range(nk):
        for j in range(nj):
            if not cell_alive[k, j]:
                q[k, j] = 1.0
                continue
            _quad(x, node, k, j, px, py)
            m = 1e300
            for a in range(4):
                b = (a + 1) % 4
                c = (a + 3) % 4
                e1x, e1y = px[b] - px[a], py[b] - py[a]
                e2x, e2y = px[c] - px[a], py[c] - py[a]
                l1 = math.sqrt(e1x * e1x + e1y * e1y)
                l2 = math.sqrt(e2x * e2x + e2y * e2y)
                if l1 * l2 == 0.0:
                    m = -1.0
                    break
                m = min(m, (e1x * e2y - e1y * e2x) / (l1 * l2))
            q[k, j] = m


STEP = 0.3           # a node moves at most this fraction of its shortest current edge per rezone
QMIN = 0.05          # a remapped cell's smallest admissible corner sine (unless it was worse before)


def quad_moment(x, node, ak, aj):
    """∫ R dA of the straight-edged quadrilaterals of grid cells (ak, aj) at the nodes x (Green's theorem)."""
    P = np.stack([x[node[ak, aj]], x[node[ak, aj + 1]], x[node[ak + 1, aj + 1]], x[node[ak + 1, aj]]], axis=1)
    Pn = np.roll(P, -1, axis=1)
    return np.sum((P[..., 0] + Pn[..., 0]) * (P[..., 0] * Pn[..., 1] - Pn[..., 0] * P[..., 1]), axis=1) / 6.0


def gauss_det(x, node, ak, aj):
    """det ∂x/∂(s, t) of the bilinear cells (ak, aj) at their 2×2 Gauss points (n, 4)."""
    p00, p01 = x[node[ak, aj]], x[node[ak, aj + 1]]
    p10, p11 = x[node[ak + 1, aj]], x[node[ak + 1, aj + 1]]
    g = 0.5 - 0.5 / math.sqrt(3.0), 0.5 + 0.5 / math.sqrt(3.0)
    out = []
    for s in g:
        for t in g:
            xs = (1 - t) * (p01 - p00) + t * (p11 - p10)
            xt = (1 - s) * (p10 - p00) + s * (p11 - p01)
            out.append(xs[:, 0] * xt[:, 1] - xs[:, 1] * xt[:, 0])
    return np.stack(out, axis=1)


# ------------------------------------------------------------------------------ the structured grid
def structured_grid(X, cells, tol=1e-12):
    """(node (n_rows+1, n_cols+1), cell (n_rows, n_cols), row, col of each cell) of the structured
    channel mesh: node rows are the reference depth levels, columns ordered by radius."""
    zs = np.sort(X[:, 1])
    levels = zs[np.concatenate([[True], np.diff(zs) > tol])]
    ni = np.searchsorted(levels, X[:, 1] - tol)
    n_rows = len(levels) - 1
    order = np.lexsort((X[:, 0], ni))
    counts = np.bincount(ni, minlength=n_rows + 1)
    if np.any(counts != counts[0]):
        raise RuntimeError("channel: the mesh is not structured (rows of unequal length)")
    n_cols = int(counts[0]) - 1
    node = order.reshape(n_rows + 1, n_cols + 1)
    nj = np.empty(len(X), np.int64)
    nj[node.ravel()] = np.tile(np.arange(n_cols + 1), n_rows + 1)
    row = ni[cells].min(axis=1)
    col = nj[cells].min(axis=1)
    cell = np.empty((n_rows, n_cols), np.int64)
    cell[row, col] = np.arange(len(cells))
    return node, cell, row, col, levels


class WallRezone:
    """The rezone of the channel's wall layer (module docstring) on the structured mesh."""

    def __init__(self, X_init, cells, layer_width: float, fix_r, fix_z, slide_wall: bool = True,
                 slide_crater: bool = False):
        self.X_init = np.array(X_init, float)
        self.node, self.cell, self.row, self.col, self.levels = structured_grid(self.X_init, cells)
        self.n_rows, self.n_cols = self.cell.shape
        self.D = float(layer_width)
        self.fix_r, self.fix_z = np.asarray(fix_r, bool), np.asarray(fix_z, bool)
        Xg = self.X_init[self.node]                               # (nr+1, nc+1, 2)
        self.Rg = Xg[:, :, 0]
        self.Zg = Xg[:, :, 1]
        self.n_rezone = 0
        self.slide_wall = bool(slide_wall)
        self.slide_crater = bool(slide_crater)
        self.crater_dir = np.zeros((self.n_rows + 1, self.n_cols + 1), np.int8)   # 1 vertical, 2 horizontal run
        self.consistent = False          # the mass-consistent reference nodes (_consistent_reference)
        self.consistency = None
        self.q_last_c = None             # per grid cell, after the last rezone (the trigger's reference)
        self.thin_last_c = None

    # ---- which nodes move
    def movable(self, cell_alive, X=None):
        """(interior, slide) boolean grids of the nodes that move: interior layer nodes, and free
        surface / bottom / wall nodes that slide along their boundary; and (j0, jL) per node row."""
        nr, nc = self.n_rows, self.n_cols
        A = cell_alive
        # a node is live-interior when every cell around it is live
        pad = np.zeros((nr + 2, nc + 2), bool)
        pad[1:-1, 1:-1] = A
        allc = pad[:-1, :-1] & pad[:-1, 1:] & pad[1:, :-1] & pad[1:, 1:]          # (nr+1, nc+1)
        anyc = pad[:-1, :-1] | pad[:-1, 1:] | pad[1:, :-1] | pad[1:, 1:]
        # on the top and bottom rows the cells outside the domain do not count
        allc[0] = pad[1, :-1] & pad[1, 1:]
        allc[-1] = pad[-2, :-1] & pad[-2, 1:]
        # the crater boundary node of each row: the first column with a live cell around it
        j0 = np.argmax(anyc, axis=1)
        dist = self.Rg - self.Rg[np.arange(nr + 1), j0][:, None]
        jj = np.arange(nc + 1)[None, :]
        in_layer = (jj > j0[:, None]) & (dist < self.D) & (jj < nc)
        jL = np.argmax((jj > j0[:, None]) & ~in_layer, axis=1)
        ok = in_layer & allc          # a node on the crater's (jagged) boundary stays
        g_fix_r = self.fix_r[self.node]
        g_fix_z = self.fix_z[self.node]
        interior = ok.copy()
        interior[0] = interior[-1] = False
        interior &= ~(g_fix_r | g_fix_z)
        slide = np.zeros_like(ok)
        slide[0] = ok[0] & ~g_fix_r[0]
        slide[-1] = ok[-1] & ~g_fix_r[-1]
        # the wall (column 0) slides along itself where both wall cells around a node are live
        # (below the crater); its runs end at fixed nodes (the crater's edge, the bottom corner)
        if self.slide_wall:
            w = np.zeros(nr + 1, bool)
            w[1:nr] = A[:-1, 0] & A[1:, 0] & ~g_fix_r[1:nr, 0] & ~g_fix_z[1:nr, 0]
            slide[:, 0] |= w
        # the crater's boundary (faces between a live and an eroded cell): its nodes inside a straight
        # run of faces (two collinear boundary faces at the node, no other) slide along the run; the
        # staircase's corners and the run's ends stay (so the boundary, and the live reference domain,
        # is unchanged: the node moves along a straight reference edge)
        self.crater_dir[:] = 0
        if self.slide_crater and not A.all():
            Vb = np.zeros((nr, nc + 1), bool)                  # edge (k, j)-(k+1, j) between cells (k, j-1), (k, j)
            Vb[:, 1:nc] = A[:, :-1] != A[:, 1:]
            Hb = np.zeros((nr + 1, nc), bool)                  # edge (i, j)-(i, j+1) between cells (i-1, j), (i, j)
            Hb[1:nr] = A[:-1] != A[1:]
            up, dn = np.zeros((nr + 1, nc + 1), bool), np.zeros((nr + 1, nc + 1), bool)
            up[1:] = Vb
            dn[:-1] = Vb
            lf, rt = np.zeros((nr + 1, nc + 1), bool), np.zeros((nr + 1, nc + 1), bool)
            lf[:, 1:] = Hb
            rt[:, :-1] = Hb
            inner = np.zeros((nr + 1, nc + 1), bool)
            inner[1:nr, 1:nc] = True
            free = inner & anyc & ~(g_fix_r | g_fix_z) & (dist < self.D)
            vert = free & up & dn & ~lf & ~rt
            hor = free & lf & rt & ~up & ~dn
            # ... and straight in the current reference X (an earlier rezone may have moved a node that
            # was interior then): the node on the reference chord of its two neighbours along the run
            Xg = (self.X_init if X is None else np.asarray(X))[self.node]
            for m, (di, dj) in ((vert, (1, 0)), (hor, (0, 1))):
                i, j = np.nonzero(m)
                if len(i):
                    e1 = Xg[i, j] - Xg[i - di, j - dj]
                    e2 = Xg[i + di, j + dj] - Xg[i, j]
                    cr = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
                    m[i, j] = (cr <= 1e-12 * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)) \
                        & (np.einsum("ij,ij->i", e1, e2) > 0)
            self.crater_dir[vert] = 1
            self.crater_dir[hor] = 2
            slide |= vert | hor
        return interior, slide, j0, jL

    # ---- target positions
    def _slide_targets(self, x, i, j0, jL, cols):
        """1D regrading of boundary row i between its fixed ends j0 and jL (arc length along the
        current polyline, the initial grading scaled to the current span)."""
        nodes = self.node[i, j0:jL + 1]
        p = x[nodes]
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        R = self.Rg[i, j0:jL + 1]
        st = (R - R[0]) / (R[-1] - R[0]) * s[-1]
        idx = cols - j0
        # at most STEP of the shorter neighbouring segment per rezone (a gentle remap)
        seg = np.diff(s)
        lim = STEP * np.minimum(seg[idx - 1], seg[idx])
        sn = s[idx] + np.clip(st[idx] - s[idx], -lim, lim)
        xt = np.column_stack([np.interp(st[idx], s, p[:, 0]), np.interp(st[idx], s, p[:, 1])])
        xl = np.column_stack([np.interp(sn, s, p[:, 0]), np.interp(sn, s, p[:, 1])])
        self._on_segment(nodes[idx], nodes, s, sn)
        return xt, xl

    def _arc_targets(self, x, nodes, ref):
        """Targets of a boundary run's inner nodes (``nodes``: the run with its two fixed ends): by arc
        length along the run's current polyline x[nodes], the reference coordinate ``ref`` along it
        (its initial grading) scaled to the run's length; and the same moved at most STEP of the
        neighbouring segments (recorded by ``_on_segment``). Returns (targets, limited), each (n, 2)."""
        p = x[nodes]
        sl = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        st = (ref - ref[0]) / (ref[-1] - ref[0]) * sl[-1]
        seg = np.diff(sl)
        lim = STEP * np.minimum(seg[:-1], seg[1:])
        sn = sl[1:-1] + np.clip(st[1:-1] - sl[1:-1], -lim, lim)
        self._on_segment(nodes[1:-1], nodes, sl, sn)
        return (np.column_stack([np.interp(st[1:-1], sl, p[:, 0]), np.interp(st[1:-1], sl, p[:, 1])]),
                np.column_stack([np.interp(sn, sl, p[:, 0]), np.interp(sn, sl, p[:, 1])]))

    def _on_segment(self, moving, nodes, s, sn):
        """Record where each step-limited sliding target sits on the current boundary polyline
        (nodes, arc lengths s): the segment (a, b) and the fraction f, so that its reference point
        and velocity are the old ones linear along that edge (no search: a folded neighbour cannot
        capture it)."""
        k = np.clip(np.searchsorted(s, sn, side="right") - 1, 0, len(s) - 2)
        f = np.clip((sn - s[k]) / np.maximum(s[k + 1] - s[k], 1e-300), 0.0, 1.0)
        self._seg_n.append(np.asarray(moving))
        self._seg_a.append(nodes[k])
        self._seg_b.append(nodes[k + 1])
        self._seg_f.append(f)

    def targets(self, x, interior, slide, j0, jL):
        """Target current positions of the moving nodes: the 1D regrading of the sliding boundary
        rows, then the harmonic extension of d = x − X_init into the interior layer nodes."""
        import scipy.sparse as sp
        import scipy.sparse.linalg as spla
        nr, nc = self.n_rows, self.n_cols
        xg = x[self.node].copy()                                   # (nr+1, nc+1, 2), updated with targets
        self._seg_n, self._seg_a, self._seg_b, self._seg_f = [], [], [], []
        xlim = {}                                                  # the sliding nodes' step-limited targets
        for i in (0, nr):
            cols = np.flatnonzero(slide[i, 1:]) + 1
            if len(cols):
                xg[i, cols], xlim[(i, "row")] = self._slide_targets(x, i, int(j0[i]), int(jL[i]), cols)
                xlim[(i, "row")] = (np.full(len(cols), i), cols, xlim[(i, "row")])
        # the wall: each run of sliding wall nodes between its fixed ends, by arc length along the
        # current wall, the initial axial grading scaled to the run's current length
        w = slide[:, 0].copy()
        w[0] = w[-1] = False
        i = 1
        while i < nr:                       # runs (a few per rezone, not per cell)
            if not w[i]:
                i += 1
                continue
            ib = i
            while ib + 1 < nr and w[ib + 1]:
                ib += 1
            ends = np.arange(i - 1, ib + 2)
            xg[ends[1:-1], 0], lim_xy = self._arc_targets(x, self.node[ends, 0], self.Zg[ends, 0])
            xlim[(i, "wall")] = (ends[1:-1], np.zeros(len(lim_xy), np.int64), lim_xy)
            i = ib + 1
        # the crater's boundary runs (``movable``): between their fixed ends, by arc length along the
        # current run, the initial grading (Z along a vertical run, R along a horizontal) scaled to it
        for code, axis in ((1, 0), (2, 1)):
            g = self.crater_dir == code
            lines = range(nc + 1) if axis == 0 else range(nr + 1)
            for ln in lines:
                m = g[:, ln] if axis == 0 else g[ln, :]
                if not m.any():
                    continue
                idx = np.flatnonzero(m)
                br = np.flatnonzero(np.diff(idx) > 1)
                for a, b in zip(np.concatenate([[0], br + 1]), np.concatenate([br, [len(idx) - 1]])):
                    ends = np.arange(idx[a] - 1, idx[b] + 2)
                    if axis == 0:
                        gi, gj = ends, np.full(len(ends), ln)
                        ref = self.Zg[ends, ln]
                    else:
                        gi, gj = np.full(len(ends), ln), ends
                        ref = self.Rg[ln, ends]
                    xg[gi[1:-1], gj[1:-1]], lim_xy = self._arc_targets(x, self.node[gi, gj], ref)
                    xlim[(int(gi[1]), int(gj[1]), "crater")] = (gi[1:-1], gj[1:-1], lim_xy)
        d = xg - self.X_init[self.node]
        mi, mj = np.nonzero(interior)
        n = len(mi)
        if n:
            idx = -np.ones((nr + 1, nc + 1), np.int64)
            idx[mi, mj] = np.arange(n)
            Rg, Zg = self.Rg, self.Zg
            hE = Rg[mi, mj + 1] - Rg[mi, mj]
            hW = Rg[mi, mj] - Rg[mi, mj - 1]
            hS = Zg[mi + 1, mj] - Zg[mi, mj]
            hN = Zg[mi, mj] - Zg[mi - 1, mj]
            nb = ((mi, mj + 1, 2.0 / (hE * (hE + hW))), (mi, mj - 1, 2.0 / (hW * (hE + hW))),
                  (mi + 1, mj, 2.0 / (hS * (hS + hN))), (mi - 1, mj, 2.0 / (hN * (hS + hN))))
            diag = sum(w for _, _, w in nb)
            rows, cols_, vals = [np.arange(n)], [np.arange(n)], [diag]
            rhs = np.zeros((n, 2))
            for ii, jj, w in nb:
                k = idx[ii, jj]
                unk = k >= 0
                rows.append(np.arange(n)[unk]); cols_.append(k[unk]); vals.append(-w[unk])
                rhs[~unk] += w[~unk, None] * d[ii[~unk], jj[~unk]]
            Amat = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols_))), shape=(n, n))
            lu = spla.splu(Amat.tocsc())
            d[mi, mj, 0] = lu.solve(rhs[:, 0])
            d[mi, mj, 1] = lu.solve(rhs[:, 1])
        xt = self.X_init[self.node] + d
        # interior nodes: per rezone at most STEP of the shorter neighbouring edge along the row
        # (the component along the row) and along the column (the component along it)
        if n:
            x0 = x[self.node]
            dx = xt[mi, mj] - x0[mi, mj]
            out = np.zeros_like(dx)
            for a, b in (((mi, mj + 1), (mi, mj - 1)), ((mi + 1, mj), (mi - 1, mj))):
                ea, eb = x0[a] - x0[mi, mj], x0[mi, mj] - x0[b]
                la, lb = np.linalg.norm(ea, axis=1), np.linalg.norm(eb, axis=1)
                t_ = (ea + eb) / np.maximum(np.linalg.norm(ea + eb, axis=1), 1e-300)[:, None]
                c = np.einsum("ij,ij->i", dx, t_)
                lim = STEP * np.minimum(la, lb)
                out += np.clip(c, -lim, lim)[:, None] * t_
                dx = dx - c[:, None] * t_
            xt[mi, mj] = x0[mi, mj] + out
        for ii, jj, xl in xlim.values():
            xt[ii, jj] = xl
        moved = interior | slide
        return xt, moved

    # ---- the mass-consistent reference nodes
    def _consistent_reference(self, X, xo, Xn, xn, A8, A, ak, aj, ids_int, correct=True, tol=1e-10, iters=8):
        """The new reference positions of the interior moved nodes ``ids_int`` corrected so that every
        new cell (ak, aj) whose current quadrilateral the old current cells cover holds the mass its
        current quadrilateral overlaps: ρ0 ∫_{Q_n} R dA = Σ_o ρ_o ∫_{q_n ∩ q_o} r dA, with ρ_o = ρ0 V_o / v_o
        the old cell's mean density (module docstring). Gauss–Newton, least change of the nodes
        (δ = −Jᵀ (J Jᵀ)⁻¹ r), each step halved until every affected reference cell stays positive at its
        Gauss points and no worse than min(its corner sine, QMIN); refused unless solved to 1e-7. Returns
        (Xn corrected, or None: not asked (``correct`` False), not possible or not solved; and a dict
        with the density inconsistency max |ρ_n / ρ_exp − 1| of the covered cells before and after)."""
        import scipy.sparse as sp
        import scipy.sparse.linalg as spla
        nc = self.n_cols
        node = self.node
        gk, gj = np.nonzero(A)
        rat = np.zeros(A.size)                      # ρ_o / ρ0 = V_o / v_o (reference over current moment)
        vc = quad_moment(xo, node, gk, gj)
        rat[gk * nc + gj] = quad_moment(X, node, gk, gj) / np.where(vc > 0, vc, np.inf)   # (an inverted old cell: 0)
        nmax = len(ak) * (2 * WINDOW + 1) ** 2
        o_n, o_o, o_m, msum = np.empty(nmax, np.int64), np.empty(nmax, np.int64), np.empty(nmax), np.empty(len(ak))
        cnt = overlaps(xo, xn, node, A8, ak, aj, o_n, o_o, o_m, msum)
        own_c = quad_moment(xn, node, ak, aj)
        covered = (np.abs(msum - own_c) <= 1e-9 * np.abs(own_c)) & (own_c > 0)
        Vt = np.bincount(o_n[:cnt], o_m[:cnt] * rat[o_o[:cnt]], minlength=len(ak))
        covered &= Vt > 0
        V0 = quad_moment(Xn, node, ak, aj)
        col = -np.ones(len(X), np.int64)
        col[ids_int] = np.arange(len(ids_int))
        corner = np.stack([node[ak, aj], node[ak, aj + 1], node[ak + 1, aj + 1], node[ak + 1, aj]], axis=1)
        eq = covered & (col[corner] >= 0).any(axis=1)
        dev = V0[covered] / Vt[covered] - 1.0
        err0 = float(np.max(np.abs(dev))) if covered.any() else 0.0
        info = {"before": err0, "rms_before": float(np.sqrt(np.mean(dev ** 2))) if covered.any() else 0.0,
                "after": err0, "equations": int(eq.sum()), "unknowns": 2 * len(ids_int)}
        if not correct or not eq.any() or not len(ids_int):
            return None, info
        ce, ke, je, Vte = corner[eq], ak[eq], aj[eq], Vt[eq]
        Xc = Xn.copy()
        ne = len(ke)

        def resid(Xa):
            return quad_moment(Xa, node, ke, je) - Vte

        r = resid(Xc)
        qref0 = np.empty(A.shape)
        quad_quality(Xn, node, A8, qref0)              # the new reference cells' corner sines before
        qref = np.empty(A.shape)
        for _ in range(iters):
            rmax = float(np.max(np.abs(r) / Vte))
            if rmax <= tol:
                break
            P = Xc[ce]                                              # (ne, 4, 2)
            x, y = P[..., 0], P[..., 1]
            xn1, yn1 = np.roll(x, -1, axis=1), np.roll(y, -1, axis=1)   # k+1
            xp, yp = np.roll(x, 1, axis=1), np.roll(y, 1, axis=1)       # k-1
            ck = x * yn1 - xn1 * y
            cp = xp * y - x * yp
            dx = (ck + (x + xn1) * yn1 + cp - (xp + x) * yp) / 6.0
            dy = (-(x + xn1) * xn1 + (xp + x) * xp) / 6.0
            cc = col[ce]
            m = cc >= 0
            rows = np.repeat(np.arange(ne)[:, None], 4, axis=1)[m]
            Jm = sp.csr_matrix((np.concatenate([dx[m], dy[m]]),
                                (np.concatenate([rows, rows]), np.concatenate([2 * cc[m], 2 * cc[m] + 1]))),
                               shape=(ne, 2 * len(ids_int)))
            JJ = (Jm @ Jm.T).tocsc()
            eps = 1e-12 * float(JJ.diagonal().max())
            lam = spla.spsolve(JJ + eps * sp.identity(ne, format="csc"), r)
            d = -(Jm.T @ lam)
            # damped: the largest step of 1, 1/2, 1/4 ... that keeps every affected reference cell positive
            # at its Gauss points and lowers the worst residual
            alpha, done = 1.0, False
            for _ls in range(6):
                Xt = Xc.copy()
                Xt[ids_int, 0] += alpha * d[0::2]
                Xt[ids_int, 1] += alpha * d[1::2]
                rt = resid(Xt)
                quad_quality(Xt, node, A8, qref)
                if (np.all(gauss_det(Xt, node, ak, aj) > 0) and float(np.max(np.abs(rt) / Vte)) < rmax
                        and np.all(qref[ak, aj] >= np.minimum(qref0[ak, aj], QMIN) - 1e-12)):
                    Xc, r, done = Xt, rt, True
                    break
                alpha *= 0.5
            if not done:
                break
        V1 = quad_moment(Xc, node, ak, aj)
        info["after"] = float(np.max(np.abs(V1[covered] / Vt[covered] - 1.0)))
        if not float(np.max(np.abs(r) / Vte)) <= 1e3 * tol:       # not solved: the reference stays
            info["refused"] = True
            info["after"] = err0
            return None, info
        return Xc, info

    # ---- quality
    def quality(self, x, cell_alive, nodes):
        """The smallest corner sine of the live cells that have one of ``nodes`` (a node grid mask)."""
        q = np.empty(cell_alive.shape)
        quad_quality(x, self.node, cell_alive.astype(np.uint8), q)
        has = (nodes[:-1, :-1] | nodes[:-1, 1:] | nodes[1:, :-1] | nodes[1:, 1:]) & cell_alive
        return float(q[has].min()) if has.any() else 1.0

    # ---- the rezone itself
    def apply(self, ops, u, v, M, state, mat, alive_b, point_fields=None, cell_fields=None,
              fix_z=None):
        """Rezone the layer and remap (module docstring). ``ops``: the ``MeridianOperators`` (moved and
        re-assembled here); u, v (n_node, 2) the displacement and velocity; M the dynamics' nodal
        masses (the eroded cells' shares removed); ``state`` the material state (remapped in place);
        ``point_fields`` more per-point fields (remapped like the state, e.g. the energy's zero),
        ``cell_fields`` per-cell ones (e.g. the viscous pressure); ``alive_b`` the live cells.
        Returns None when no node moves or no admissible target was found, else a dict with
        u, v, M (new arrays), the remapped fields, ``dKE`` (the kinetic energy turned into heat),
        ``cells`` (the remapped cells), ``moved`` (the moved nodes)."""
        rho0 = mat.rho0
        X = ops.X
        n_c, n_pt = ops.n_cells, ops.n_pt
        A = alive_b[self.cell]
        xo = X + u
        interior, slide, j0, jL = self.movable(A, X)
        xt_full, moved = self.targets(xo, interior, slide, j0, jL)
        mi, mj = np.nonzero(moved)
        if len(mi) == 0:
            return None
        ids = self.node[mi, mj]
        on_boundary_row = slide[mi, mj] & ((mi == 0) | (mi == self.n_rows))   # the surface and bottom rows (Z = Z_i)
        A8 = A.astype(np.uint8)
        q_old = np.empty(A.shape)
        quad_quality(xo, self.node, A8, q_old)
        xt = xt_full[mi, mj].copy()
        Xn_m = np.empty((len(ids), 2))
        vn_m = np.empty((len(ids), 2))
        found = np.zeros(len(ids), np.uint8)
        in_slide = np.zeros(len(ids), bool)
        if self._seg_a:
            # sliding nodes: on their boundary edge, the old reference point and velocity linear along it
            sl_ids, sa, sb, sf = (np.concatenate(a) for a in (self._seg_n, self._seg_a, self._seg_b, self._seg_f))
            pos = -np.ones(len(X), np.int64)
            pos[ids] = np.arange(len(ids))
            k = pos[sl_ids]
            Xn_m[k] = X[sa] + sf[:, None] * (X[sb] - X[sa])
            vn_m[k] = v[sa] + sf[:, None] * (v[sb] - v[sa])
            xt[k] = xo[sa] + sf[:, None] * (xo[sb] - xo[sa])
            found[k] = 1
            in_slide[k] = True
        sub = np.flatnonzero(~in_slide)
        if len(sub):
            Xs, vs, fs = np.empty((len(sub), 2)), np.empty((len(sub), 2)), np.zeros(len(sub), np.uint8)
            locate(xo, X, v, self.node, A8, mi[sub], mj[sub], xt[sub], Xs, vs, fs)
            Xn_m[sub], vn_m[sub], found[sub] = Xs, vs, fs
        Xn_m[on_boundary_row, 1] = X[ids[on_boundary_row], 1]          # slide: stays on Z = Z_i
        # local back-off: a node stays where its target was not found, or where it would leave a
        # remapped cell worse than it was and below QMIN (corner sine, current), or not positive at
        # a Gauss point (current or reference); repeated until no cell objects
        keep = found.astype(bool)
        self.why = [f"{int((~keep).sum())} targets not found"] if not keep.all() else []
        for _ in range(20):
            mv = np.zeros((self.n_rows + 1, self.n_cols + 1), bool)
            mv[mi[keep], mj[keep]] = True
            aff = (mv[:-1, :-1] | mv[:-1, 1:] | mv[1:, :-1] | mv[1:, 1:]) & A
            if not aff.any():
                break
            Xn = X.copy()
            Xn[ids[keep]] = Xn_m[keep]
            xn = xo.copy()
            xn[ids[keep]] = xt[keep]
            ak, aj = np.nonzero(aff)
            q_new = np.empty(A.shape)
            quad_quality(xn, self.node, A8, q_new)
            gd = np.minimum(gauss_det(xn, self.node, ak, aj).min(axis=1), gauss_det(Xn, self.node, ak, aj).min(axis=1))
            bad = (q_new[ak, aj] < np.minimum(q_old[ak, aj], QMIN) - 1e-12) | ~(gd > 0)
            if not bad.any():
                break
            badg = np.zeros(A.shape, bool)
            badg[ak[bad], aj[bad]] = True
            bn = np.zeros(mv.shape, bool)
            bn[:-1, :-1] |= badg
            bn[:-1, 1:] |= badg
            bn[1:, :-1] |= badg
            bn[1:, 1:] |= badg
            keep &= ~bn[mi, mj]
        else:
            keep[:] = False
        self.why.append(f"{int(keep.sum())} of {len(keep)} nodes move")
        if not keep.any() or not aff.any():
            return None
        mi, mj, ids, Xn_m, vn_m = mi[keep], mj[keep], ids[keep], Xn_m[keep], vn_m[keep]
        # the density inconsistency of the reference remap, measured; with ``consistent`` corrected
        Xc, self.consistency = self._consistent_reference(X, xo, Xn, xn, A8, A, ak, aj, ids[~in_slide[keep]],
                                                          correct=self.consistent)
        if Xc is not None:
            Xn = Xc
        ac = self.cell[ak, aj]
        nmax = len(ak) * (2 * WINDOW + 1) ** 2
        o_n = np.empty(nmax, np.int64)
        o_o = np.empty(nmax, np.int64)
        o_m = np.empty(nmax)
        msum = np.empty(len(ak))
        cnt = overlaps(X, Xn, self.node, A8, ak, aj, o_n, o_o, o_m, msum)
        # the new cells' own moments: the overlaps must cover them (else a target moved too far)
        P = np.stack([Xn[self.node[ak, aj]], Xn[self.node[ak, aj + 1]], Xn[self.node[ak + 1, aj + 1]],
                      Xn[self.node[ak + 1, aj]]], axis=1)                      # (n_aff, 4, 2) ccw
        Pn = np.roll(P, -1, axis=1)
        own = np.sum((P[..., 0] + Pn[..., 0]) * (P[..., 0] * Pn[..., 1] - Pn[..., 0] * P[..., 1]), axis=1) / 6.0
        cover = float(np.max(np.abs(msum - own) / own))
        if cover > 1e-9:
            self.why.append(f"the overlaps cover a new cell to {cover:.3g} only")
            return None
        o_n, o_o, o_m = o_n[:cnt], o_o[:cnt], o_m[:cnt]
        import scipy.sparse as sp
        cell_flat = self.cell.ravel()
        Wm = sp.csr_matrix((o_m / msum[o_n], (o_n, cell_flat[o_o])), shape=(len(ak), n_c))
        # ---- per-point fields: the old cells' mass averages, remapped, on the new cells' points
        W_old = ops.W.reshape(n_c, n_pt)
        V_old = W_old.sum(axis=1)
        pts = (ac[:, None] * n_pt + np.arange(n_pt)[None, :]).ravel()

        def remap_points(a):
            a = np.asarray(a)
            flat = a.reshape(a.shape[0], -1).astype(float)
            cav = np.einsum("ck,ckm->cm", W_old, flat.reshape(n_c, n_pt, -1)) / V_old[:, None]
            new = Wm @ cav                                          # (n_aff, m)
            out = flat.copy()
            out[pts] = np.repeat(new, n_pt, axis=0)
            out = out.reshape(a.shape)
            if a.dtype == bool:
                return out >= 0.5
            if np.issubdtype(a.dtype, np.integer):
                return np.rint(out).astype(a.dtype)
            return out

        n_q = n_c * n_pt
        skip = ("F", "J", "rho", "W_s")
        for k in list(state.keys()):
            a = state[k]
            if k in skip or not isinstance(a, np.ndarray) or a.ndim == 0 or a.shape[0] != n_q:
                continue
            state[k] = remap_points(a)
        pf = {k: remap_points(a) for k, a in (point_fields or {}).items()}
        cf = {}
        for k, a in (cell_fields or {}).items():
            a = np.asarray(a, float)
            b = a.copy()
            b[ac] = Wm @ a
            cf[k] = b
        # ---- velocity: the old FE field at the new material points, axial momentum restored
        ke_c = 0.5 * rho0 * V_old[ac] * np.mean(np.sum(v[ops.cells[ac]] ** 2, axis=2), axis=1)
        KE0 = 0.5 * float(np.sum(M[:, None] * v * v))
        P0 = float(np.sum(M * v[:, 1]))
        M_asm0 = ops.M.copy()
        # eroded cells with a moved node (the crater's boundary runs): their lumped shares change
        # with the move but stay out of M
        touched = np.zeros(len(X), bool)
        touched[ids] = True
        dead_t = np.flatnonzero(~np.asarray(alive_b, bool) & touched[ops.cells].any(axis=1))
        D0 = ops.mass_shares(rho0, dead_t) if len(dead_t) else None
        ops.move_reference(Xn)
        M_new = M + (ops.M - M_asm0)              # the eroded cells' shares stay removed
        if D0 is not None:
            D1 = ops.mass_shares(rho0, dead_t)
            M_new -= np.bincount(ops.cells[dead_t].ravel(), (D1 - D0).ravel(), minlength=len(M))
        u_new = u.copy()
        u_new[ids] = xn[ids] - Xn[ids]
        v_new = v.copy()
        v_new[ids] = vn_m
        fz = np.zeros(len(M), bool) if fix_z is None else np.asarray(fix_z, bool)
        free = ids[~fz[ids]]
        if len(free):
            v_new[free, 1] += (P0 - float(np.sum(M_new * v_new[:, 1]))) / float(np.sum(M_new[free]))
        KE1 = 0.5 * float(np.sum(M_new[:, None] * v_new * v_new))
        dKE = KE0 - KE1
        # the kinetic energy the remap lost: heat in the remapped cells, in proportion to their KE
        tot = float(ke_c.sum())
        W_new = ops.W.reshape(n_c, n_pt)
        if tot > 0 and dKE != 0.0:
            de = dKE * ke_c / tot / (rho0 * W_new[ac].sum(axis=1))
            for k in ("e", "e_v"):
                if k in state:
                    e = np.asarray(state[k], float).reshape(n_c, n_pt).copy()
                    e[ac] += de[:, None]
                    state[k] = e.ravel()
        self.n_rezone += 1
        return {"u": u_new, "v": v_new, "M": M_new, "point_fields": pf, "cell_fields": cf, "dKE": dKE,
                "cells": ac, "points": pts, "moved": ids,
                "q_min_after": float(q_new[aff].min()), "KE0": KE0}


def material_consistency(state, mat, F, pts):
    """After a remap: the kinematic state of the remapped points from the new F̄ (F, J, ρ = ρ0/J), the
    stored shear energy of the averaged b_e and the EOS part e_v = e − W_s/ρ0 (the total e is the
    conservatively remapped one), then pressure, temperature and phase from the EOS at the new
    density (``MaterialModel.set_energy``)."""
    Fp = np.asarray(F, float)[pts]
    Fs = np.array(state["F"], float)
    Fs[pts] = Fp
    state["F"] = Fs
    J = np.linalg.det(Fp)
    for k, val in (("J", J), ("rho", mat.rho0 / J)):
        a = np.array(state[k], float)
        a[pts] = val
        state[k] = a
    if "be" in state and hasattr(mat, "stored_shear_energy"):
        Ws = mat.stored_shear_energy(np.asarray(state["be"], float)[pts])
        a = np.array(state["W_s"], float)
        a[pts] = Ws
        state["W_s"] = a
        ev = np.array(state["e_v"], float)
        ev[pts] = np.asarray(state["e"], float)[pts] - Ws / mat.rho0
        state["e_v"] = ev
    if hasattr(mat, "set_energy"):
        sub = {k: (np.asarray(a)[pts].copy() if isinstance(a, np.ndarray) and a.ndim >= 1
                   and a.shape[0] == len(state["e"]) else a) for k, a in state.items()}
        mat.set_energy(sub, sub["e_v"])
        for k, a in sub.items():
            if isinstance(a, np.ndarray) and a.ndim >= 1 and a.shape[0] == len(pts):
                full = np.array(state[k]) if k in state else None
                if full is not None and full.shape[0] == len(state["e"]):
                    full[pts] = a
                    state[k] = full
