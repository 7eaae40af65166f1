"""The ALE rezone and remap of the channel's wall layer (continuum.solid.channel_rezone): conservation of
mass, axial momentum, total energy (internal + kinetic, the kinetic loss booked as remap heat) and of
every remapped field to round-off; a uniform state is unchanged; a z-invariant strip stays
z-invariant and its remap is the depth slice's exact 1D overlap remap."""
from mpi4py import MPI  # noqa: F401  (before dolfinx)

import numpy as np
import pytest


def _setup(r_wall, r_out, z_max, h, q=1.1, roller_top=False):
    from continuum.materials import load_material
    from continuum.solid.channel import Element, MeridianOperators
    from continuum.solid.channel_rezone import WallRezone
    from continuum.solid.problem import solid_material
    from meshes.channel import channel_nodes, meridian_mesh
    mat = solid_material(load_material("LiF"), {})
    nodes = channel_nodes(r_wall, r_out, z_max, h, h, q, q, 1e-6, 1e-6)
    ops = MeridianOperators(meridian_mesh(MPI.COMM_SELF, nodes), mat.rho0)
    X = ops.X.copy()
    fix_z = np.isclose(X[:, 1], X[:, 1].max())
    if roller_top:
        fix_z |= np.isclose(X[:, 1], 0.0)
    fix_r = np.zeros(len(X), bool)
    rz = WallRezone(X, ops.cells, 3.0 * r_wall, fix_r, fix_z)
    return mat, ops, Element(ops), rz, X, fix_z


def _totals(ops, state, M, v, rho0):
    return {"mass": float(M.sum()), "pz": float(np.sum(M * v[:, 1])), "KE": 0.5 * float(np.sum(M[:, None] * v * v)),
            "IE": rho0 * float(np.dot(ops.W, state["e"])), "eps_p": float(np.dot(ops.W, state["eps_p"])),
            "damage": float(np.dot(ops.W, state["damage"])), "be": np.einsum("q,qij->ij", ops.W, state["be"])}


def _random_state(mat, el, n_q, seed, damage_and_be=False):
    """A material state with random energy and plastic strain (and damage, elastic strain) at the
    element's deformation, for the remap's conservation checks."""
    rng = np.random.default_rng(seed)
    state = mat.init_state(n_q)
    state["e"] = 1e6 * rng.random(n_q)
    state["eps_p"] = rng.random(n_q)
    if damage_and_be:
        state["damage"] = (rng.random(n_q) > 0.5).astype(float)
        state["be"] = state["be"] + 0.01 * rng.random((n_q, 3, 3))
    state["F"] = el.F.copy()
    return state


def test_remap_conserves_mass_momentum_energy_and_fields():
    """A sheared, hoop-expanded wall layer with a random state: after the rezone the nodes moved, the
    mesh is better, and mass, axial momentum, IE + KE (the kinetic energy lost is the remap heat),
    ∫ρ ε_p, ∫ρ damage, ∫ρ b_e are what they were to round-off."""
    mat, ops, el, rz, X, fix_z = _setup(1e-6, 8e-6, 4e-6, 0.33e-6)
    rho0 = mat.rho0
    r = np.sqrt(X[:, 0] ** 2 + 3e-12)                          # the wall at 2 µm (hoop stretch)
    z = X[:, 1] - 0.4e-6 * np.exp(-(X[:, 0] - 1e-6) / 0.3e-6) * np.sin(np.pi * X[:, 1] / 4e-6)   # flow along the wall
    u = np.stack([r - X[:, 0], z - X[:, 1]], axis=1)
    v = 100.0 * np.stack([np.sin(X[:, 0] * 1e6), np.cos(X[:, 1] * 1e6) + 0.3], axis=1)
    v[fix_z, 1] = 0.0
    assert el.kinematics(u) > 0
    n_q = len(ops.W)
    state = _random_state(mat, el, n_q, 3, damage_and_be=True)
    M = ops.M.copy()
    alive = np.ones(ops.n_cells, bool)
    before = _totals(ops, state, M, v, rho0)
    q0 = rz.quality(X + u, alive[rz.cell], np.ones(rz.node.shape, bool))
    dKE, qs = 0.0, []
    for _ in range(3):                                         # each rezone moves a node <= STEP of an edge
        res = rz.apply(ops, u, v, M, state, mat, alive, fix_z=fix_z)
        assert res is not None and len(res["moved"]) > 20
        u, v, M = res["u"], res["v"], res["M"]
        dKE += res["dKE"]
        qs.append(res["q_min_after"])
    after = _totals(ops, state, M, v, rho0)
    assert qs[0] > q0 + 0.1 and qs[-1] > q0 + 0.3              # the layer gets regular again
    assert abs(after["mass"] - before["mass"]) < 1e-13 * before["mass"]
    assert abs(after["pz"] - before["pz"]) < 1e-13 * before["mass"] * 100.0
    assert abs(after["IE"] + after["KE"] - before["IE"] - before["KE"]) < 1e-13 * before["IE"]
    assert abs(before["KE"] - after["KE"] - dKE) < 1e-13 * before["KE"]
    assert 0 < dKE < 0.02 * before["KE"]                       # a smooth velocity field loses little
    for k in ("eps_p", "damage"):
        assert abs(after[k] - before[k]) < 1e-12 * abs(before[k])
    assert np.allclose(after["be"], before["be"], rtol=1e-12, atol=0)
    # the new reference nodes on the free surface stayed on it (the reference domain is unchanged)
    top = rz.node[0]
    assert np.all(ops.X[top, 1] == X[top, 1])


def test_uniform_state_and_velocity_are_unchanged():
    """A uniform state with a uniform velocity, in a deformed layer: every field and the velocity
    are unchanged by the rezone (to round-off), no kinetic energy is lost."""
    mat, ops, el, rz, X, fix_z = _setup(1e-6, 8e-6, 4e-6, 0.33e-6)
    r = np.sqrt(X[:, 0] ** 2 + 3e-12)
    u = np.stack([r - X[:, 0], np.zeros(len(X))], axis=1)
    u[:, 1] = -0.3e-6 * np.exp(-(X[:, 0] - 1e-6) / 0.5e-6) * (X[:, 1] / 4e-6) * (1 - X[:, 1] / 4e-6) * 4
    v = np.tile([120.0, 0.0], (len(X), 1))
    assert el.kinematics(u) > 0
    n_q = len(ops.W)
    state = mat.init_state(n_q)
    state["e"][:] = 2.5e6
    state["e_v"][:] = 2.5e6
    state["eps_p"][:] = 0.3
    state["T"][:] = 1500.0
    state["F"] = el.F.copy()
    alive = np.ones(ops.n_cells, bool)
    res = rz.apply(ops, u, v, ops.M.copy(), state, mat, alive, fix_z=fix_z)
    assert res is not None and len(res["moved"]) > 20
    for k, val in (("e", 2.5e6), ("eps_p", 0.3), ("T", 1500.0)):
        assert np.allclose(state[k], val, rtol=1e-13, atol=0), k
    assert np.allclose(res["v"], v, rtol=0, atol=1e-10)
    assert abs(res["dKE"]) < 1e-13 * 0.5 * float(ops.M.sum()) * 120.0 ** 2


def test_z_invariant_strip_stays_z_invariant_and_is_the_slice_remap():
    """A strip (rollers top and bottom, straight wall) expanded radially: every row of nodes is
    regraded alike (the strip stays z-invariant) and the remapped cell fields are the depth slice's
    exact 1D overlap averages (continuum.solid.slice._remap_cell_fields) to round-off."""
    from continuum.solid.slice import _remap_cell_fields
    mat, ops, el, rz, X, fix_z = _setup(1e-6, 8e-6, 1.2e-6, 0.3e-6, roller_top=True)
    nr, nc = rz.cell.shape
    assert nr >= 3
    R0 = rz.Rg[0]
    r = np.sqrt(X[:, 0] ** 2 + 2.0e-12)
    u = np.stack([r - X[:, 0], np.zeros(len(X))], axis=1)
    v = np.stack([3e-12 / r * 1e3, np.zeros(len(X))], axis=1)
    assert el.kinematics(u) > 0
    n_q = len(ops.W)
    state = mat.init_state(n_q)
    col_val = np.random.default_rng(5).random(nc)
    e = np.repeat(col_val[rz.col] * 1e6, ops.n_pt)
    state["e"] = e.copy()
    state["e_v"] = e.copy()
    state["F"] = el.F.copy()
    alive = np.ones(ops.n_cells, bool)
    res = rz.apply(ops, u, v, ops.M.copy(), state, mat, alive, fix_z=fix_z)
    assert res is not None
    Rn = ops.X[rz.node, 0]                                 # (nr+1, nc+1) new reference radii
    assert np.max(np.abs(Rn - Rn[0])) < 1e-12 * R0[-1]      # every row regraded alike
    assert np.max(np.abs(ops.X[rz.node, 1] - rz.Zg)) < 1e-12 * rz.Zg[-1, 0]
    assert np.any(np.abs(Rn[0] - R0) > 1e-3 * (R0[1] - R0[0]))
    ec = np.asarray(state["e"]).reshape(-1, ops.n_pt).mean(axis=1)[rz.cell]   # (nr, nc)
    ref = _remap_cell_fields(R0, Rn[0], {"e": col_val * 1e6})["e"]
    assert np.max(np.abs(ec - ref[None, :])) < 1e-9 * np.max(ref)
    # the velocity: the 1D field at the new points (linear between the old nodes)
    vr = np.interp(Rn[0] + res["u"][rz.node[0], 0], r[rz.node[0]], v[rz.node[0], 0])
    assert np.allclose(res["v"][rz.node[1], 0], vr, rtol=1e-12, atol=0)


def test_rezone_settings_reject_bad_values():
    from continuum.solid.channel import ChannelSettings
    from xcav.errors import InputError
    with pytest.raises(InputError, match="rezone_layer"):
        ChannelSettings(rezone_layer=-1.0)
    with pytest.raises(InputError, match="rezone_quality"):
        ChannelSettings(rezone_quality=1.5)
    with pytest.raises(InputError, match="rezone_every"):
        ChannelSettings(rezone_every=0)
    with pytest.raises(InputError, match="rezone_until"):
        ChannelSettings(rezone_until=0.0)


def test_rezoned_channel_run_keeps_its_energy_balance(tmp_path):
    """The miniature ξ2 channel (3 µm deep) to 0.7 ns with erosion and the wall-layer rezone: the
    layer is rezoned (after the first wave crossed it, D/c_L ≈ 0.44 ns), the energy balance
    (piston work = KE + IE + outflow + ejecta, the remap's kinetic loss inside IE as heat) closes to
    1 %, the mechanical one (W_p = KE + W_int + W_out + ejecta KE + remap) too, and the remap
    term is a small positive part of the piston work; the wall nodes slid along the wall stay on
    the reference wall — every one of them (a sliding target located by search was once captured by
    a folded neighbour cell and left the wall by 60 nm: this run then stopped at 0.48 ns). The
    field frames carry their own reference nodes: the frame at 0.3 ns (before the first rezone) is
    on the initial mesh, the last on the rezoned one, and the ParaView series writes each on its
    own (it once wrote every frame on the final mesh)."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).parent))
    from test_channel_stage import _mini
    from continuum.materials import load_material
    from continuum.solid.channel import run_channel
    from coupling.stages.channel import _beam, channel_problem, channel_settings
    from coupling.stages.slice import _piston
    from coupling.fields import read_xdmf_series
    from coupling.stages.channel import _write_fields
    sc = _mini(tmp_path, t_end="0.7 ns", field_times=["0.3 ns", "0.7 ns"])
    mat = load_material("LiF")
    res = run_channel(channel_problem(sc, _beam(sc, mat), mat, _piston(sc, mat, None),
                                      output_times=tuple(sc.channel.field_times)), channel_settings(sc))
    rz = res.info["rezone"]
    E = res.energy
    assert rz["n_rezone"] >= 3
    assert E["balance_error"] < 0.01 and E["mechanical_error"] < 0.01
    assert 0 < E["remap"][-1] < 0.02 * E["piston_work"][-1]
    X0 = res.X_nodes
    first, last = res.fields[0], res.fields[-1]
    assert first["t"] < rz["events"][0][0] and np.max(np.abs(first["X"] - X0)) > 1e-9   # rezoned since
    np.testing.assert_array_equal(last["X"], X0)
    wall0 = np.isclose(first["X"][:, 0], 0.205e-6, rtol=0, atol=1e-12)                  # the initial wall
    wall = np.isclose(X0[:, 0], 0.205e-6, rtol=0, atol=1e-12)
    assert wall0.sum() > 10 and np.array_equal(wall, wall0)  # every wall node is still on the wall
    back = read_xdmf_series(_write_fields(tmp_path / "f.xdmf", res))
    np.testing.assert_allclose(back["steps"][0]["points"][:, :2], first["X"], rtol=0, atol=0)
    np.testing.assert_allclose(back["steps"][-1]["points"][:, :2], X0, rtol=0, atol=0)


def test_crater_boundary_runs_slide_on_their_polyline_and_conserve():
    """The crater's boundary (faces between live and eroded cells, a staircase) with
    ``slide_crater``: the nodes inside its straight runs are regraded along the run — every one stays
    on the old current boundary polyline and on its straight reference edge to round-off, the corners
    stay — and the remap conserves the live mass (the dynamics' masses are the live cells' lumped
    shares again after it, the eroded cells' shares kept out), the axial momentum and IE + KE."""
    from continuum.solid.channel_rezone import WallRezone
    mat, ops, el, _, X, fix_z = _setup(1e-6, 8e-6, 4e-6, 0.33e-6)
    rho0 = mat.rho0
    rz = WallRezone(X, ops.cells, 3.0 * 1e-6, np.zeros(len(X), bool), fix_z, slide_crater=True)
    nr, nc = rz.cell.shape
    Ag = np.ones((nr, nc), bool)
    Ag[:7, 0] = False                                          # the crater: column 0 eroded to row 6,
    Ag[:3, 1:4] = False                                        # columns 1-3 to row 2
    alive = np.ones(ops.n_cells, bool)
    alive[rz.cell[~Ag]] = False
    r = np.sqrt(X[:, 0] ** 2 + 3e-12)
    z = X[:, 1] - 0.4e-6 * np.exp(-(X[:, 0] - 1e-6) / 0.5e-6) * np.sin(np.pi * X[:, 1] / 4e-6) ** 2
    u = np.stack([r - X[:, 0], z - X[:, 1]], axis=1)
    v = 100.0 * np.stack([np.sin(X[:, 0] * 1e6), np.cos(X[:, 1] * 1e6) + 0.3], axis=1)
    v[fix_z, 1] = 0.0
    live_cells = np.flatnonzero(alive)

    def live_mass():
        return np.bincount(ops.cells[live_cells].ravel(), ops.mass_shares(rho0, live_cells).ravel(),
                           minlength=len(X))
    M = live_mass()
    np.testing.assert_allclose(M.sum(), rho0 * ops.W.reshape(ops.n_cells, -1)[alive].sum(), rtol=1e-12)
    n_q = len(ops.W)
    rng = np.random.default_rng(7)
    state = mat.init_state(n_q)
    state["e"] = 1e6 * rng.random(n_q)
    state["F"] = el.F.copy()
    lp = (live_cells[:, None] * ops.n_pt + np.arange(ops.n_pt)).ravel()

    def totals(M, v):
        return (float(M.sum()), float(np.sum(M * v[:, 1])), 0.5 * float(np.sum(M[:, None] * v * v))
                + rho0 * float(np.dot(ops.W[lp], np.asarray(state["e"])[lp])))
    before = totals(M, v)
    x_old = X + u
    X_old = X.copy()
    interior, slide, _, _ = rz.movable(Ag)
    runs = rz.crater_dir.copy()
    # vertical runs (4..6, 1) and (1..2, 4), the floor (3, 2..3)
    assert (runs == 1).sum() == 5 and (runs == 2).sum() == 2 and runs[3, 1] == runs[3, 4] == 0
    res = rz.apply(ops, u, v, M, state, mat, alive, fix_z=fix_z)
    assert res is not None
    gi, gj = np.nonzero(runs > 0)
    nid = rz.node[gi, gj]
    assert np.isin(nid, res["moved"]).sum() >= 3                # the runs were regraded
    x_new = ops.X + res["u"]
    moved_far = 0
    for i, j, n, d in zip(gi, gj, nid, runs[gi, gj]):
        a, b = (rz.node[i - 1, j], rz.node[i + 1, j]) if d == 1 else (rz.node[i, j - 1], rz.node[i, j + 1])
        # on the old current polyline: the segment (a, n) or (n, b)
        dist = min(_seg_dist(x_new[n], x_old[a], x_old[n]), _seg_dist(x_new[n], x_old[n], x_old[b]))
        assert dist < 1e-15, (i, j, dist)
        k = 0 if d == 1 else 1                                  # on its straight reference edge
        assert abs(ops.X[n, k] - X_old[n, k]) < 1e-15
        moved_far += np.linalg.norm(x_new[n] - x_old[n]) > 1e-9
    assert moved_far >= 3
    corners = rz.node[[3, 7, 3, 3], [1, 1, 4, 0]]
    np.testing.assert_array_equal(ops.X[corners], X_old[corners])
    after = totals(res["M"], res["v"])
    M_ref = live_mass()
    touched = M_ref > 0
    np.testing.assert_allclose(res["M"][touched], M_ref[touched], rtol=1e-12)
    assert abs(after[0] - before[0]) < 1e-13 * before[0]
    assert abs(after[1] - before[1]) < 1e-13 * before[0] * 100.0
    assert abs(after[2] - before[2]) < 1e-12 * before[2]
    assert res["dKE"] >= 0


def _seg_dist(p, a, b):
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * (b - a))))


def _density_inconsistency(rz, X_old, x_old, X_new, x_new, alive_g, cells):
    """Per new cell (grid indices ``cells``) whose current quadrilateral the old current cells cover:
    its density from the remap (ρ0 × reference moment / current moment) over the volume mean of the
    old cells' densities on its current quadrilateral (what a volume-consistent remap gives), − 1."""
    from continuum.solid.channel_rezone import WINDOW, overlaps, quad_moment
    ak, aj = cells
    gk, gj = np.nonzero(alive_g)
    rho_o = np.zeros(alive_g.size)
    rho_o[gk * rz.n_cols + gj] = quad_moment(X_old, rz.node, gk, gj) / quad_moment(x_old, rz.node, gk, gj)
    nmax = len(ak) * (2 * WINDOW + 1) ** 2
    o_n, o_o, o_m, ms = np.empty(nmax, np.int64), np.empty(nmax, np.int64), np.empty(nmax), np.empty(len(ak))
    cnt = overlaps(x_old, x_new, rz.node, alive_g.astype(np.uint8), ak, aj, o_n, o_o, o_m, ms)
    own = quad_moment(x_new, rz.node, ak, aj)
    cov = np.abs(ms - own) <= 1e-9 * own
    rho_exp = np.bincount(o_n[:cnt], o_m[:cnt] * rho_o[o_o[:cnt]], minlength=len(ak)) / ms
    rho_new = quad_moment(X_new, rz.node, ak, aj) / own
    return (rho_new / rho_exp - 1.0)[cov]


@pytest.mark.parametrize("consistent", [False, True])
def test_consistent_reference_keeps_the_density_of_a_layered_shear(consistent):
    """A wall layer whose rows are sheared alternately (the molten wall's zigzag: F jumps from row to
    row) and hoop-expanded. The reference remap with the new reference nodes at the preimages of the
    targets gives the new cells densities that differ from the volume mean of the old ones on their
    current quadrilaterals by percents (the new straight reference edges are not the preimages of the
    straight current edges across the jumps of F); with the mass-consistent reference nodes
    (``WallRezone.consistent``) they agree to 1e-9 — and mass, axial momentum, IE + KE, ∫ε_p stay
    conserved to round-off either way."""
    mat, ops, el, rz, X, fix_z = _setup(1e-6, 8e-6, 4e-6, 0.33e-6)
    rz.consistent = consistent
    rho0 = mat.rho0
    r = np.sqrt(X[:, 0] ** 2 + 3e-12)
    rowZ = rz.levels                                           # node-row depths: shear alternating row by row
    i_row = np.searchsorted(rowZ, X[:, 1] - 1e-12)
    amp = 0.12e-6 * np.exp(-(X[:, 0] - 1e-6) / 0.6e-6)
    u = np.stack([r - X[:, 0] + amp * (i_row % 2), np.zeros(len(X))], axis=1)
    v = 100.0 * np.stack([np.sin(X[:, 0] * 1e6), np.cos(X[:, 1] * 1e6) + 0.3], axis=1)
    v[fix_z, 1] = 0.0
    assert el.kinematics(u) > 0
    n_q = len(ops.W)
    state = _random_state(mat, el, n_q, 7)
    M = ops.M.copy()
    alive = np.ones(ops.n_cells, bool)
    before = _totals(ops, state, M, v, rho0)
    X_old, x_old = X.copy(), X + u
    res = rz.apply(ops, u, v, M, state, mat, alive, fix_z=fix_z)
    assert res is not None and len(res["moved"]) > 20
    cells = (rz.row[res["cells"]], rz.col[res["cells"]])
    err = _density_inconsistency(rz, X_old, x_old, ops.X, ops.X + res["u"], alive[rz.cell], cells)
    assert len(err) > 20
    if consistent:
        assert rz.consistency is not None and not rz.consistency.get("refused")
        assert np.max(np.abs(err)) < 1e-9
    else:
        assert np.max(np.abs(err)) > 5e-3                      # the remap's density error on a layered shear
    after = _totals(ops, state, res["M"], res["v"], rho0)
    assert abs(after["mass"] - before["mass"]) < 1e-13 * before["mass"]
    assert abs(after["pz"] - before["pz"]) < 1e-13 * before["mass"] * 100.0
    assert abs(after["IE"] + after["KE"] - before["IE"] - before["KE"]) < 1e-13 * before["IE"]
    assert abs(after["eps_p"] - before["eps_p"]) < 1e-12 * before["eps_p"]
