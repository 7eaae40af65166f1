"""The crater's erosion in the (r, z) channel (continuum.solid.channel.Crater) and the ``channel``
stage (coupling/stages/channel.py) on a miniature of scenes/channel.toml."""
from mpi4py import MPI  # noqa: F401  (before dolfinx)

import csv
import json

import numpy as np
import pytest

from xcav.errors import SolverError


def _mini(tmp_path, **channel):
    from coupling.scene import resolve
    sec = {"depth": "3 um", "outer_radius": "6 um", "t_end": "0.3 ns", "preset": "fast",
           "field_times": ["0.1 ns", "0.3 ns"], "n_history": 60}
    sec.update(channel)
    return resolve({"run": {"outputs": ["channel"]},
                    "beam": {"pulse_energies": ["81 uJ"], "spot_fwhm": "0.41 um", "photon_energy": "9 keV",
                             "m2": 3.0, "attenuation_length": "475 um"},
                    "material": {"name": "LiF"}, "channel": sec,
                    # the miniature's numbers were measured on the top-hat piston contract; on the hot
                    # channel (the default) its rezone starts only at 1.2 ns (docs/CHANNEL.md)
                    "effects": {"deposition_profile": False}})


def test_crater_lumped_mass_shares_sum_to_the_assembled_mass():
    """The cell shares ∫ ρ0 φ_a 2πR dA the erosion removes sum, node by node, to the
    lumped mass DOLFINx assembles; the structured (row, column) indexing covers every cell once."""
    from meshes.channel import channel_nodes, meridian_mesh
    from continuum.solid.channel import Crater, MeridianOperators
    nodes = channel_nodes(lambda z: 0.2e-6 + 0.02 * z, 4e-6, 2e-6, 0.07e-6, 0.07e-6, 1.2, 1.2, 1e-6, 1e-6)
    ops = MeridianOperators(meridian_mesh(MPI.COMM_SELF, nodes), 2638.0)
    cr = Crater(ops, 2638.0)
    M = np.bincount(ops.cells.ravel(), weights=cr.m_cn.ravel(), minlength=len(ops.X))
    assert np.allclose(M, ops.M, rtol=1e-12)
    assert sorted(cr.cell.ravel().tolist()) == list(range(ops.n_cells))
    # the loaded faces of the intact mesh are the wall, row by row
    assert len(cr.seg) == cr.n_rows and np.all(cr.pidx == np.arange(cr.n_rows))
    # faces holding a cell to live cells (an interior cell: 4; a wall cell under an eroded one: 2 —
    # numpy booleans once added as a logical or and made every cell a one-face fin)
    assert cr.attached(cr.cell[3, 2]) == 4 and cr.attached(cr.cell[3, 0]) == 3
    cr.alive_grid[2, 0] = False
    assert cr.attached(cr.cell[3, 0]) == 2 and cr.attached(cr.cell[2, 1]) == 3
    cr.alive_grid[3, 1] = False
    assert cr.attached(cr.cell[3, 0]) == 1
    cr.faces()
    # the exposed faces: row 3's wall face (col 0), the top face of (3, 0) under (2, 0) with row 2's
    # pressure, the faces around the eroded (3, 1)
    assert np.sum(cr.pidx == 2) >= 3 and np.sum(cr.pidx == 3) >= 3


def test_ejecta_in_flight_are_the_failed_leaving_cells_connected_to_the_vacuum():
    """Crater.in_flight / end_state: a failed layer flying up faster than the detachment speed is
    taken out as a whole (a chain from the surface), a failed layer moving slower, an intact layer
    flying up and a failed pocket under intact matter are not; the remaining boundary is the inner
    face of each row's first remaining cell."""
    from meshes.channel import channel_nodes, meridian_mesh
    from continuum.solid.channel import Crater, MeridianOperators
    nodes = channel_nodes(lambda z: 0.2e-6 + 0.02 * z, 4e-6, 2e-6, 0.07e-6, 0.07e-6, 1.2, 1.2, 1e-6, 1e-6)
    ops = MeridianOperators(meridian_mesh(MPI.COMM_SELF, nodes), 2638.0)
    cr = Crater(ops, 2638.0, cone_deg=60.0, v_detach=64.0)
    n_c = ops.n_cells
    v = np.zeros((len(ops.X), 2))
    failed = np.zeros(n_c, bool)
    # rows 0-2, columns 0-3: failed, flying up at 200 m/s (and 50 m/s outward: within the cone)
    blob = cr.cell[0:3, 0:4].ravel()
    failed[blob] = True
    v[np.unique(ops.cells[blob])] = (50.0, -200.0)
    # a failed pocket (rows 6-7, columns 0-1) moving up as fast, but under intact rows 3-5
    pocket = cr.cell[6:8, 0:2].ravel()
    failed[pocket] = True
    v[np.unique(ops.cells[pocket])] = (0.0, -200.0)
    fly = cr.in_flight(v, failed)
    assert fly[0:3, 0:4].all()
    # column 4 of rows 0-2 shares nodes with the blob (mean speed > 64 m/s) but is intact: stays
    assert not fly[:, 4:].any() and not fly[3:].any()
    # the same layer slower than the detachment speed stays
    assert not cr.in_flight(0.3 * v, failed).any()
    # the same layer intact stays
    assert not cr.in_flight(v, np.zeros(n_c, bool)).any()
    x = ops.X.copy()
    end = cr.end_state(x, v, failed)
    assert end["in_flight_cells"] == 12
    assert end["in_flight_mass_kg"] == pytest.approx(cr.m_cn[blob].sum(), rel=1e-12)
    b = end["boundary"]
    # rows 0-2: the inner face of column 4; below: the wall (column 0)
    assert np.allclose(b[0:3, 0], ops.X[cr.node[0:3, 4]]) and np.allclose(b[3:, 0], ops.X[cr.node[3:-1, 0]])
    assert cr.alive_grid.all()                       # the crater itself is not changed


def test_a_wall_cell_that_is_not_ejecta_still_stops_with_a_physical_message():
    """Erosion on, but an intact (no damage, no melting) crystal under an extreme pressure: its
    inverting cells are not failed, so none is ejecta and the run stops with the inverted-element
    SolverError, not a NaN."""
    from continuum.materials import load_material
    from continuum.solid.channel import ChannelProblem, ChannelSettings, run_channel
    from continuum.solid.piston import piston_params
    from continuum.solid.problem import solid_material
    lif = load_material("LiF")
    mat = solid_material(lif, {"strength": False, "damage": False, "melting": False})
    pb = ChannelProblem(material=mat, piston=piston_params(lif), r_wall=0.2e-6, xi=3000e9, z_max=1e-6,
                        r_out=3e-6, gas_column=True, erosion=True, t_end=2e-9)
    with pytest.raises(SolverError, match=r"inverted element at R=.* um, Z=.* um, t=.* ns .*not crater ejecta "
                                          r"\(failed False"):
        run_channel(pb, ChannelSettings(n_wall=2, grading=1.3, h_max=1e-6, grading_z=1.3, h_zmax=0.5e-6))


@pytest.fixture(scope="module")
def mini_run(tmp_path_factory, monkeypatch_module):
    from coupling.planner import run_plan
    tmp = tmp_path_factory.mktemp("channel")
    monkeypatch_module.setenv("XCAV_CACHE_DIR", str(tmp / "cache"))
    summary = run_plan(_mini(tmp), tmp / "o", log=lambda *a: None)
    return tmp / "o", summary


@pytest.fixture(scope="module")
def monkeypatch_module():
    mp = pytest.MonkeyPatch()
    yield mp
    mp.undo()


def test_channel_stage_miniature_writes_its_outputs(mini_run):
    """ξ2, 3 µm of channel to 0.3 ns: the profile CSV with its three columns, channel.json with
    the cells, steps, energy terms, vented and ejected mass; the crater has opened (cells eroded,
    each connected to the surface through eroded cells), the energy balance (piston work = KE +
    IE + outflow + ejecta) closes to 1 %, the wall has moved out; the figure and a ParaView series."""
    from coupling.fields import read_xdmf_series
    out, _s = mini_run
    with open(out / "channel_profile.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["depth_um", "r_final_um", "r_max_um"]
    data = np.array(rows[1:], float)
    # at 0.3 ns the wall has expanded everywhere to > 3 beam radii (measured 0.78 µm and more; the
    # slice at 390 µm: 0.85 µm at 0.35 ns) and is widest at the crater's lifted edge (measured 1.34 µm
    # 0.72 µm above the surface against 0.80 µm at the bottom, 3 µm)
    deep, wide = data[np.argmax(data[:, 0])], data[np.argmax(data[:, 1])]
    assert len(data) > 10 and data[:, 1].min() > 3 * 0.205
    assert wide[0] < 1.0 and deep[1] < 0.75 * wide[1]
    rec = json.loads((out / "channel.json").read_text())
    for k in ("cells", "ranks", "steps", "wall_time_s", "energy_J", "energy_balance_error", "vented_mass_kg",
              "ejecta_mass_kg", "crater_depth_um", "r_final_0_1um_um"):
        assert k in rec, k
    assert rec["cells_eroded"] > 0 and rec["ejecta_mass_kg"] > 0 and rec["vented_mass_kg"] > 0
    assert rec["energy_balance_error"] < 0.01
    assert rec["energy_J"]["ejecta_kinetic"] > 0
    assert min(rec["r_final_0_1um_um"]) > 0.205          # the wall has moved out from the beam radius
    assert (out / "fig_channel.png").stat().st_size > 10_000
    back = read_xdmf_series(out / "channel_fields.xdmf")
    assert len(back["steps"]) == 2 and {"pressure_Pa", "damage", "melt", "eroded"} <= set(back["steps"][-1]["cell"])
    er = back["steps"][-1]["cell"]["eroded"]
    assert er.sum() == rec["cells_eroded"]


def test_eroded_cells_form_a_crater_open_to_the_surface(tmp_path):
    """Every eroded cell is connected to the free surface through eroded cells (face neighbours):
    the erosion never opens a void inside the body."""
    from continuum.solid.channel import run_channel
    from coupling.stages.channel import channel_problem, channel_settings, _beam
    from coupling.stages.slice import _piston
    from continuum.materials import load_material
    sc = _mini(tmp_path, t_end="0.2 ns")
    mat = load_material("LiF")
    beam = _beam(sc, mat)
    res = run_channel(channel_problem(sc, beam, mat, _piston(sc, mat, None), output_times=(0.2e-9,)),
                      channel_settings(sc))
    er = res.fields[-1]["eroded"] > 0
    assert er.sum() >= 3
    # rebuild the (row, col) grid from the reference cell centres
    c = res.X_nodes[res.cells].mean(axis=1)
    rows = np.unique(np.round(c[:, 1] * 1e12), return_inverse=True)[1]
    cols = np.zeros(len(c), int)
    for k in np.unique(rows):
        m = np.flatnonzero(rows == k)
        cols[m[np.argsort(c[m, 0])]] = np.arange(len(m))
    grid = np.zeros((rows.max() + 1, cols.max() + 1), bool)
    grid[rows[er], cols[er]] = True
    seen = np.zeros_like(grid)
    todo = [(0, j) for j in range(grid.shape[1]) if grid[0, j]]
    for kj in todo:
        seen[kj] = True
    while todo:
        k, j = todo.pop()
        for nk, nj in ((k - 1, j), (k + 1, j), (k, j - 1), (k, j + 1)):
            if 0 <= nk < grid.shape[0] and 0 <= nj < grid.shape[1] and grid[nk, nj] and not seen[nk, nj]:
                seen[nk, nj] = True
                todo.append((nk, nj))
    assert np.array_equal(seen, grid)


def test_accuracy_study_writes_csv_png_and_reuses_finished_levels(tmp_path):
    """`xcav study accuracy --model channel` on a miniature: one row per level with its cost and
    near-surface radius, errors against the finest (0 there), the PNG; a second call reuses the
    finished levels (same key) and gives the same table. Physics: halving the wall elements moves
    r(1 µm) at 0.1 ns by < 3 % (measured 1.1 %: 0.5633 vs 0.5571 µm) and lowers the energy-balance
    error (measured 0.90 % -> 0.33 %)."""
    from coupling.planner import get_study
    sc = _mini(tmp_path, t_end="0.1 ns", depth="2 um", outer_radius="4 um", field_times=[], accuracy_levels=[2.0, 4.0])
    study = get_study("accuracy", "channel")
    out = study(sc, tmp_path / "acc", None)
    with open(tmp_path / "acc" / "channel_accuracy.csv") as f:
        rows = list(csv.DictReader(f))
    assert [float(r["n_wall"]) for r in rows] == [2.0, 4.0]
    assert float(rows[-1]["err_r1um_um"]) == 0.0 and int(rows[1]["cells"]) > int(rows[0]["cells"])
    r1 = [float(r["r_final_1um_um"]) for r in rows]
    assert abs(r1[0] - r1[1]) < 0.03 * r1[1] and float(rows[0]["err_r1um_um"]) == pytest.approx(abs(r1[0] - r1[1]))
    e = [float(r["energy_error"]) for r in rows]
    assert e[1] < e[0] < 0.015
    assert (tmp_path / "acc" / "channel_accuracy.png").stat().st_size > 5000
    again = study(sc, tmp_path / "acc", None)
    for a, b in zip(again["table"], out["table"]):       # the same runs (their wall times too): reused
        assert a["steps"] == b["steps"] and a["wall_s"] == pytest.approx(b["wall_s"], rel=1e-9)
        assert a["r_final_1um_um"] == pytest.approx(b["r_final_1um_um"], rel=1e-9)


def test_observed_order_of_a_known_sequence():
    """e(h) = 1 + c h^p sampled on levels in a constant ratio and in unequal ratios gives p back
    (Roache's generalised Richardson relation); oscillating differences, equal values and too few
    levels give None; differences that grow under refinement give a negative order. The default
    levels are in a constant ratio (√2)."""
    import math
    from coupling.studies.channel_accuracy import DEFAULT_LEVELS, observed_order
    for h in ([0.4, 0.2, 0.1], [0.4, 0.2, 0.15], [1.0, 0.75, 0.3]):
        for p in (0.5, 1.0, 2.0, 3.3):
            assert observed_order(h, [1 + 0.7 * x ** p for x in h]) == pytest.approx(p, abs=1e-9)
    assert observed_order([0.4, 0.2, 0.1], [1.0, 1.1, 1.05]) is None        # oscillatory
    assert observed_order([0.4, 0.2, 0.1], [1.0, 1.0, 1.05]) is None
    assert observed_order([0.4, 0.2], [1.0, 1.1]) is None
    assert observed_order([0.4, 0.2, 0.1], [1.0, 1.01, 1.05]) == pytest.approx(-2.0, abs=1e-9)
    h = [1.0 / n for n in DEFAULT_LEVELS]
    assert all(h[i] / h[i + 1] == pytest.approx(math.sqrt(2.0), rel=1e-12) for i in range(len(h) - 1))


@pytest.mark.slow
def test_scene_channel_xi2_near_surface_profile(tmp_path, monkeypatch):
    """scenes/channel.toml (ξ2, 60 µm, to 3.5 ns, preset fast, the wall-layer rezone; ~2.5 min on one
    loaded core): it runs to its end (without the rezone a molten wall cell at 2.6 µm inverts at
    1.28 ns) with the energy balance (piston work = KE + IE + outflow + ejecta, the remap's kinetic
    loss as heat) within 1 % (measured 0.50 %, 169 rezones, remap 0.38 % of the piston work); a
    crater opens (measured 5.4 µm deep, 172 cells, 2.5e-14 kg of ejecta) but stays near the
    surface; the wall radius decreases from the surface to 21 µm (measured 2.65 µm at 1 µm, 2.07 at
    10 µm, 1.95 at 21 µm). The paper's final 1.4 -> 1.0 µm is NOT reached (the run ends during the
    expansion; to 30 ns it stops at 4.55 ns below the crater's floor, at 10.03 ns with the optional
    shear viscosity) — the issue's band is not
    asserted."""
    from coupling.planner import run_plan
    from coupling.scene import load_scene
    from pathlib import Path
    monkeypatch.setenv("XCAV_CACHE_DIR", str(tmp_path / "cache"))
    sc = load_scene(Path(__file__).resolve().parents[1] / "scenes" / "channel.toml")
    run_plan(sc, tmp_path / "o", log=lambda *a: None)
    rec = json.loads((tmp_path / "o" / "channel.json").read_text())
    assert rec["t_end_ns"] == pytest.approx(3.5)
    assert rec["energy_balance_error"] < 0.01
    assert 1.0 < rec["crater_depth_um"] < 10.0
    assert rec["decreasing_0_21um"]
    assert rec["r_final_1um_um"] > 1.2 * rec["r_final_21um_um"] > 1.2 * 1.5
    assert rec["rezones"] > 10 and 0 < rec["remap_energy_J"] < 0.02 * rec["energy_J"]["piston_work"]
