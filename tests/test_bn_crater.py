"""The Fig. 6 crater problem: tension from the superposed surface (RWS) and radial (RWC)
rarefactions on the coarse 125 × 75 grid (dz = 0.4 µm, dr = 40 nm), the two loss-of-continuity
laws (stress, Tuler–Butcher cumulative damage), why the damage law is the one that converges
(on-axis focusing), the stage outputs, scene validation; slow: validation on the fig6-square scene."""
import csv
import json
import math

import numpy as np
import pytest

from continuum.bn.crater import CraterSetup, run_crater
from xcav.errors import InputError

COARSE = dict(nr=125, nz=75, snapshot_times=(), order=1)   # the measurements below are first order
STRESS = dict(failure="stress")


def test_heated_column_goes_into_tension_first_near_the_surface():
    # no failure allowed (σ = inf): ~3 s CPU
    r = run_crater(CraterSetup(xi=14e9, spall_strength=math.inf, t_end=0.1e-9, **STRESS, **COARSE))
    d = r["diag"]
    assert not np.isfinite(r["tfail"]).any()
    assert np.all(np.isfinite(r["p_axis"]))
    # isochoric heating gives p0 = Γ0 ξ = 23.5 GPa; the rarefactions put the column into tension
    # of GPa order (paper Fig. 6B-D: about −6 GPa at 14 kJ/cm3) and never below the SG limit −π
    assert d["min_pressure_GPa"] < -1.0
    assert d["min_pressure_GPa"] >= -31.06 - 1e-6
    # RWS + RWC: on the axis the tension appears first just below the surface (depth < 1 µm)
    # and only later at depth, where the radial rarefaction acts alone
    depth = -r["zc"]
    below = r["p_axis"][:, depth > 0] < -1e9
    j_first = np.argmax(below.any(axis=1))
    first_depths = depth[depth > 0][below[j_first]]
    assert first_depths.min() < 1.0e-6


def test_failure_starts_under_the_surface_and_is_monotone_in_xi():
    # ~6 s CPU. A verification of the failure mechanics, not the validation: σ = 6 GPa lies
    # between the largest tension this coarse grid reaches without failure at ξ = 10.5 (5.42 GPa)
    # and at 14 kJ/cm3 (6.56 GPa) (σ = inf runs, measured; on 500 × 300 they are 11.0 / 13.2 GPa).
    # Flagged failures, not the structural crater (a surface void opens in mixed cells without one).
    runs = {xi: run_crater(CraterSetup(xi=xi * 1e9, spall_strength=6e9, t_end=0.2e-9, **STRESS, **COARSE))["diag"]
            for xi in (10.5, 14.0)}
    assert math.isnan(runs[10.5]["spall_depth_um"]) and runs[10.5]["n_failed_cells"] == 0
    d = runs[14.0]
    assert d["n_failed_cells"] > 0 and d["crater"]
    # first failure in the top two cell rows (dz = 0.4 µm; the paper's 0.15 µm needs 500 x 300)
    assert 0 < d["spall_depth_um"] < 0.8
    # when RWS and RWC have crossed (paper Fig. 6B,C: the discontinuity is there at 0.04–0.08 ns)
    assert 0.02 < d["t_first_spall_ns"] < 0.1


def test_damage_law_with_vanishing_integral_is_the_stress_law():
    # Tuler–Butcher with K -> 0 fails a cell as soon as its tension exceeds σ0: the same first
    # failure (depth, time within one step) as the stress law at σ = σ0 (~6 s CPU)
    kw = dict(xi=14e9, t_end=0.07e-9, **COARSE)
    a = run_crater(CraterSetup(spall_strength=5e9, **STRESS, **kw))
    b = run_crater(CraterSetup(failure="tuler-butcher", damage=(5e9, 1.0, 1e-12), **kw))
    da, db = a["diag"], b["diag"]
    assert math.isfinite(da["t_first_spall_ns"]) and math.isfinite(db["t_first_spall_ns"])
    dz_um = 30.0 / 75
    assert abs(db["spall_depth_um"] - da["spall_depth_um"]) <= dz_um + 1e-9
    dt = 0.07e-9 / db["nsteps"]
    assert abs(db["t_first_spall_ns"] - da["t_first_spall_ns"]) <= 1.5 * dt * 1e9
    # a larger damage integral delays / prevents failure; a failed cell carries no tension
    c = run_crater(CraterSetup(failure="tuler-butcher", damage=(5e9, 1.0, 0.05), **kw))["diag"]
    assert not (c["t_first_spall_ns"] <= db["t_first_spall_ns"])   # NaN (no failure) or later


def _column(xi, nr, t_end=0.3e-9, nz=4):
    """The heated column far below the surface: (r, z) solver, z-periodic, 5 µm radius.
    Returns the peak tension on the axis (Pa) and the Tuler–Butcher damage there (σ0 = 1 GPa,
    λ = 1, never failing)."""
    from continuum.bn.crater import CumulativeDamage, filler_e_max, initial_state, material_numbers
    from continuum.bn.eos import gas_eos, lif_eos
    from continuum.bn.solver import BNConfig, BNSolver
    m = material_numbers()
    es, eg = lif_eos(m), gas_eos(m)
    s = CraterSetup(xi=xi, nr=nr, nz=nz, z_extent=4e-6, gas_layer=1e-6, snapshot_times=())
    W0, z_lo, _ = initial_state(s, es, eg, m)
    W0 = np.repeat(W0[:, :1, :], nz, axis=1)
    bc = {"r_lo": "axis", "r_hi": "outflow", "z_lo": "periodic", "z_hi": "periodic"}
    cfg = BNConfig(nr=nr, nz=nz, r_lo=0.0, r_hi=s.r_max, z_lo=z_lo, z_hi=z_lo + s.z_extent, eos_s=es, eos_g=eg,
                   bc=bc, rk=3, order=1, gas_e_max=filler_e_max(m), alpha_min=s.alpha_eps)
    sol = BNSolver(cfg, W0)
    law = CumulativeDamage(sol, 1e9, 1.0, math.inf)
    state = {"t": 0.0, "pmin": 0.0}

    def cb(sv):
        law.after_step(sv, sv.t - state["t"])
        state["t"] = sv.t
        W, _ = sv.prim()
        state["pmin"] = min(state["pmin"], float(W[4][:, 0].min()))

    sol.run(t_end, callback=cb)
    return -state["pmin"], float(law.D[:, 0].mean())


def test_axis_tension_diverges_under_refinement_but_the_damage_integral_converges():
    # cylindrical focusing of the radial rarefaction on the axis: −p ∝ (t − t0)^(−1/2), so the
    # peak tension grows ~ √2 per halving of Δr (measured 6.3 / 8.4 / 11.0 GPa at 40 / 20 / 10 nm,
    # ξ = 14) while ∫ (−p − σ0) dt converges. ~10 s CPU.
    res = [_column(14e9, nr) for nr in (62, 125, 250)]   # Δr = 80, 40, 20 nm
    peak = [r[0] for r in res]
    dmg = [r[1] for r in res]
    assert peak[1] / peak[0] > 1.25 and peak[2] / peak[1] > 1.25
    assert dmg[0] > 0
    d1, d2 = dmg[1] - dmg[0], dmg[2] - dmg[1]
    assert abs(d2) < 0.8 * abs(d1)                 # the increments shrink
    assert abs(d2) / dmg[2] < 0.15                 # last halving moves it < 15 %


def test_bad_gas_layer_is_an_input_error():
    with pytest.raises(InputError):
        run_crater(CraterSetup(xi=14e9, nr=20, nz=30, z_extent=3e-6, gas_layer=0.15e-6, t_end=1e-12,
                               snapshot_times=()))


def _xcav(args, tmp_path):
    import os
    import subprocess
    import sys
    from pathlib import Path
    root = Path(__file__).resolve().parent.parent
    env = dict(os.environ, XCAV_CACHE_DIR=str(tmp_path / "cache"), NUMBA_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-c", "from coupling.cli import main; main()"] + args, cwd=root, env=env,
                          capture_output=True, text=True, timeout=900)


_HEAD = """
[run]
outputs = ["crater_thresholds"]
[material]
name = "LiF"
[crater]
xi = ["14 kJ/cm^3", "28 kJ/cm^3"]
"""
SCENE = _HEAD + """n_r = {nr}
n_z = 75
"""


def test_crater_stage_outputs_on_the_coarse_grid(tmp_path):
    # the stage end to end on 125 x 75 with two xi (~20 s CPU): files, columns, XDMF frames and
    # the order of the thresholds (a continuous cavity never below the crater threshold)
    s = tmp_path / "s.toml"
    s.write_text(SCENE.format(nr=125))
    r = _xcav(["run", str(s), "-o", str(tmp_path / "out")], tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    out = tmp_path / "out"
    with open(out / "crater_sweep.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["xi_kJcm3", "crater", "cavity", "crater_depth_um", "crater_radius_um", "spall_depth_um",
                       "min_pressure_GPa"]
    assert [float(x[0]) for x in rows[1:]] == [14.0, 28.0]
    summary = json.loads((out / "crater.json").read_text())
    xc, xv = summary["xi_crater_kJcm3"], summary["xi_cavity_kJcm3"]
    assert xv is None or (xc is not None and xv >= xc)
    # the column goes into tension of GPa order, more at the higher ξ, above the SG limit −π
    pmin = [float(x[6]) for x in rows[1:]]
    assert all(-31.06 <= p < -3.0 for p in pmin)
    assert pmin[1] < pmin[0]
    # the damage law and its parameters are the ones of lif.toml
    from continuum.bn.crater import damage_parameters, material_numbers
    assert summary["failure"] == "tuler-butcher"
    assert summary["damage_sigma0_Pa_lambda_K"] == pytest.approx(list(damage_parameters(material_numbers())))
    for f in ("fig6a.png", "fig6bc.png", "fig6de.png"):
        assert (out / f).stat().st_size > 10_000
    import meshio
    with meshio.xdmf.TimeSeriesReader(str(out / "bn_fields.xdmf")) as rd:
        rd.read_points_cells()
        assert rd.num_steps == 3              # 0.04, 0.08, 0.5 ns
        _, _, cd = rd.read_data(2)
        assert "alpha_s" in cd and "failed" in cd


STUDY_SCENE = _HEAD + """n_r = 20
n_z = 40
r_max = "1 um"
z_extent = "2 um"
gas_layer = "0.5 um"
t_end = "0.04 ns"
snapshot_times = []
accuracy_grids = {grids}
"""


def test_crater_accuracy_study_table_plot_and_resume(tmp_path):
    # `xcav study accuracy SCENE --model crater` on two tiny grids (a few s): the table's columns,
    # errors against the finest grid (zero there), the plot; a second call reuses each grid's sweep
    s = tmp_path / "s.toml"
    s.write_text(STUDY_SCENE.format(grids="[[10, 20], [20, 40]]"))
    out = tmp_path / "acc"
    r = _xcav(["study", "accuracy", str(s), "--model", "crater", "-o", str(out)], tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    with open(out / "bn_accuracy.csv") as fh:
        rows = list(csv.DictReader(fh))
    from coupling.studies.crater_accuracy import COLUMNS
    assert list(rows[0].keys()) == COLUMNS
    assert [(int(float(x["nr"])), int(float(x["nz"]))) for x in rows] == [(10, 20), (20, 40)]
    assert [float(x["dr_nm"]) for x in rows] == pytest.approx([100.0, 50.0])
    assert all(float(x["wall_s"]) > 0 for x in rows)
    fin = rows[-1]
    for k in ("err_xi_crater", "err_xi_cavity", "err_crater_depth_um"):
        v = float(fin[k])
        assert v == 0.0 or v != v                     # zero against itself (nan: no threshold swept)
    assert (out / "bn_accuracy.png").stat().st_size > 5_000
    caches = sorted(out.glob("crater_sweep_*.json"))
    assert len(caches) == 2
    stamp = [c.stat().st_mtime_ns for c in caches]
    r2 = _xcav(["study", "accuracy", str(s), "--model", "crater", "-o", str(out)], tmp_path)
    assert r2.returncode == 0, r2.stderr[-3000:]
    assert [c.stat().st_mtime_ns for c in caches] == stamp   # resumed, not rerun


def test_crater_accuracy_grid_off_the_surface_is_a_one_line_error(tmp_path):
    # 2 um over 30 z-cells: the 0.5 um gas layer would be 7.5 cells
    s = tmp_path / "s.toml"
    s.write_text(STUDY_SCENE.format(grids="[[10, 30], [20, 40]]"))
    r = _xcav(["study", "accuracy", str(s), "--model", "crater", "-o", str(tmp_path / "acc")], tmp_path)
    assert r.returncode == 2
    assert "crater.accuracy_grids" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "acc" / "bn_accuracy.csv").exists()


def test_bad_crater_grid_is_a_one_line_error(tmp_path):
    s = tmp_path / "s.toml"
    s.write_text(SCENE.format(nr=3))
    r = _xcav(["run", str(s), "-o", str(tmp_path / "out")], tmp_path)
    assert r.returncode == 2
    assert "n_r" in r.stderr + r.stdout
    assert "Traceback" not in r.stderr


@pytest.fixture(scope="module")
def scene_sweep():
    """The fig6-square scene's sweep (Tuler–Butcher damage, crater / cavity from the structure) to
    0.35 ns (every failure that decides crater / cavity happens before that), two worker
    processes."""
    from coupling.scene import load_scene
    from coupling.stages.crater import base_setup, crater_domain
    from continuum.bn.crater import sweep, thresholds
    from pathlib import Path
    sc = load_scene(Path(__file__).resolve().parent.parent / "scenes" / "fig6-square.toml")
    base = base_setup(sc.crater, crater_domain(sc))
    base.t_end = 0.35e-9
    base.snapshot_times = ()
    rows, _ = sweep(list(sc.crater.xi), base, workers=2)
    return rows, thresholds(rows), base


@pytest.mark.slow  # validation on the fig6-square scene (10 nm: the standard preset; K calibrated on 5 nm)
def test_validation_crater_threshold(scene_sweep):
    rows, (xc, xv), base = scene_sweep
    swept = sorted(r["xi_kJcm3"] for r in rows)
    # a threshold is only known when a lower swept xi shows no crater (measured 2026-12-25, non-local
    # law, K = 0.41: none at 10.5 and 14, crater from 17.5 with the first spall 0.155 um; the
    # continuous threshold is 14.6 here, 14.0 on 5 nm cells; with the earlier 1e-3 tension split
    # the diffused surface contact opened a void at every xi and this failed)
    assert xc is not None and xc > swept[0] + 1e-9, f"crater at every swept xi (from {swept[0]:g} kJ/cm3)"
    assert abs(xc - 14.0) <= 3.5 + 1e-9                       # paper: crater at 14 kJ/cm3


@pytest.mark.slow  # validation on the fig6-square scene (shares the sweep above)
def test_validation_first_spall_depth_and_resolved_crater(scene_sweep):
    rows, _, base = scene_sweep
    # prediction: at the crater threshold the first failure is 0.15 µm under the surface
    # (paper Fig. 6B-E), ± 0.1 µm (issue 5); measured 0.155 µm at 17.5 (10 nm cells)
    xc = min(r["xi_kJcm3"] for r in rows if r["crater"])
    r = next(r for r in rows if abs(r["xi_kJcm3"] - xc) < 1e-9)
    assert abs(r["spall_depth_um"] - 0.15) <= 0.1
    # the crater is resolved: wider than one cell
    assert r["crater_radius_um"] > 1.5 * base.r_max / base.nr * 1e6


@pytest.mark.slow  # validation on the fig6-square scene (shares the sweep above)
def test_validation_cavity_threshold(scene_sweep):
    rows, (xc, xv), _ = scene_sweep
    # prediction (K was calibrated on the crater only): the deep column's axis fails where its
    # non-local damage (10 nm, no failure, median of the deep axis: 0.406 / 0.449 Pa s at 24.5 / 28)
    # passes K = 0.41; measured 2026-12-25: cavity from 28, none at 24.5
    assert xv is not None and abs(xv - 28.0) <= 3.5 + 1e-9   # paper: continuous cavity at 28 kJ/cm3
    assert xv > xc
    below = [r for r in rows if r["xi_kJcm3"] < xv - 1e-9]
    assert below and not any(r["cavity"] for r in below)     # a bracketed threshold, not the first swept xi


def test_damage_accrual_numba_equals_numpy_reference():
    # the per-step damage law (continuum.bn.crater._accrue) against its numpy reference on a
    # state under tension with cells about to fail, some failed before, some near-void
    from continuum.bn.crater import _accrue, _accrue_reference

    rng = np.random.default_rng(5)
    nz, nr = 30, 40
    W = np.zeros((9, nz, nr))
    W[0] = rng.choice([1 - 1e-6, 0.7, 0.4], size=(nz, nr))
    W[4] = rng.uniform(-4e9, 2e5, size=(nz, nr))
    tf0 = np.where(rng.random((nz, nr)) < 0.2, 1e-10, np.inf)
    D0 = rng.uniform(0.0, 0.35, size=(nz, nr))
    pn = W[4] + rng.uniform(-1e9, 1e9, size=(nz, nr))   # the (non-local) pressure that drives the damage
    out = []
    for f in (_accrue, _accrue_reference):
        tf, D, force = tf0.copy(), D0.copy(), np.empty((nz, nr), dtype=bool)
        n = f(W, pn, tf, D, 2e-12, 3e-10, 1e9, 1.0, 0.3486, 0.5, force)
        out.append((n, tf, D, force))
    (na, ta, Da, fa), (nb, tb, Db, fb) = out
    assert na == nb and na[0] > 0 and na[1] > 0
    assert np.array_equal(ta, tb) and np.array_equal(Da, Db) and np.array_equal(fa, fb)
    # only unfailed LiF cells (alpha_s > 0.5) whose driving pressure is more than sigma0 of tension
    # accrue damage, by dt (−p̃ − σ0); a failing cell is relaxed (force) if its own p_s < 0
    grew = Da > D0
    assert np.all(grew == ((W[0] > 0.5) & ~np.isfinite(tf0) & (pn < -1e9)))
    assert np.allclose((Da - D0)[grew], 2e-12 * (-pn[grew] - 1e9), rtol=1e-9, atol=0)
    assert not np.any(fa & (W[4] >= 0.0))


def test_spall_depth_subcell_vertex_of_the_damage():
    # the sub-cell first-spall plane: the vertex of the parabola through the damage of the first
    # failed cell and its z-neighbours; a smooth peak off the cell centre by 0.3 cells is found to
    # 0.02 cells, where the cell centre is 0.3 cells off
    from continuum.bn.crater import parabola_vertex, spall_depth_subcell
    dz = 10e-9
    zc = -(np.arange(40)[::-1] + 0.5) * dz          # 40 LiF cells under the surface, top one at −dz/2
    z0 = zc[25] + 0.3 * dz
    D = 0.41 * np.exp(-((zc - z0) / (3 * dz)) ** 2)[:, None] * np.ones((1, 3))
    d = spall_depth_subcell(D, 25, 0, zc, dz)
    assert abs(d - (-z0)) < 0.02 * dz
    # not a maximum (monotone) -> the cell centre; the top LiF cell (gas above) -> the cell centre
    assert parabola_vertex(1.0, 2.0, 3.0) == 0.0
    assert spall_depth_subcell(D, 39, 0, zc, dz) == -zc[39]
    assert abs(parabola_vertex(0.0, 1.0, 0.0)) < 1e-15 and parabola_vertex(0.0, 1.0, 1.0) == 0.5


def test_first_spall_on_a_100_nm_z_grid_is_deeper_than_the_paper_plane_whatever_the_extraction():
    # the paper's dz = 100 nm (dr = 10 nm, on the 2 x 4 um domain: the same axis damage to 4 digits as
    # the paper's 5 x 30 um, docs/BN_CALIBRATION.md), xi = 17.5, the calibrated law: the first cell
    # to fail is the one centred 0.35 um deep (0.0982 ns, on the axis) and the damage's sub-cell
    # vertex is 0.314 um: both outside 0.15 ± 0.1 um. With dz = 10 nm the same run fails first at
    # 0.155 um (0.0535 ns): the z-grid, not the extraction, puts the plane deep. ~8 s
    from pathlib import Path
    from coupling.scene import load_scene
    from coupling.stages.crater import base_setup, crater_domain
    sc = load_scene(Path(__file__).resolve().parent.parent / "scenes" / "fig6-square.toml")
    b = base_setup(sc.crater, crater_domain(sc))
    s = CraterSetup(**{**b.__dict__, "xi": 17.5e9, "nr": 200, "nz": 40, "t_end": 0.11e-9, "snapshot_times": ()})
    d = run_crater(s)["diag"]
    assert abs(d["spall_depth_um"] - 0.35) < 1e-9
    assert abs(d["t_first_spall_ns"] - 0.0982) < 0.002
    assert 0.30 < d["spall_depth_subcell_um"] < 0.33


def test_resolution_preset_selects_the_crater_grid(tmp_path):
    # [resolution] preset -> CRATER_PRESETS square cells where [crater] n_r x n_z are at their
    # defaults (not given): on the presets' measured domain (2 x 4 um, 0.5 um gas) when the domain
    # is at its defaults too, else on the scene's; another grid wins (scenes/fig6.toml: the paper's
    # 500 x 300)
    from pathlib import Path
    from coupling.errors import SceneError
    from coupling.scene import load_scene
    from coupling.stages.crater import crater_domain, validate
    root = Path(__file__).resolve().parent.parent
    s = tmp_path / "s.toml"
    s.write_text(_HEAD)
    got = {p: crater_domain(load_scene(s, [f'resolution.preset="{p}"'])) for p in ("fast", "standard", "converged")}
    assert [(g["nr"], g["nz"]) for g in got.values()] == [(100, 200), (200, 400), (400, 800)]
    assert got["fast"]["source"] == "preset fast"
    assert (got["fast"]["r_max"], got["fast"]["z_extent"], got["fast"]["gas_layer"]) == (2e-6, 4e-6, 0.5e-6)
    assert (crater_domain(load_scene(s))["nr"], crater_domain(load_scene(s))["nz"]) == (200, 400)   # default: standard
    own = crater_domain(load_scene(s, ['resolution.preset="fast"', 'crater.r_max="1 um"', 'crater.z_extent="6 um"',
                                       'crater.gas_layer="1 um"']))
    assert (own["nr"], own["nz"]) == (50, 300) and (own["r_max"], own["z_extent"]) == pytest.approx((1e-6, 6e-6))
    given = crater_domain(load_scene(s, ['resolution.preset="fast"', "crater.n_r=200", "crater.n_z=60"]))
    assert (given["nr"], given["nz"], given["source"]) == (200, 60, "scene")
    assert given["z_extent"] == pytest.approx(30e-6)          # the paper's domain with a given grid
    # written out, the standard preset's numbers are the scene's grid on the paper's domain (not the preset)
    spelled = crater_domain(load_scene(s, ['resolution.preset="fast"', "crater.n_r=200", "crater.n_z=400"]))
    assert (spelled["nr"], spelled["nz"], spelled["source"], spelled["r_max"]) == (200, 400, "scene", pytest.approx(5e-6))
    with pytest.raises(SceneError) as e:                          # one of the two: the one-line error names the other
        crater_domain(load_scene(s, ["crater.n_z=60"]))
    assert e.value.key == "crater.n_r" and "crater.n_z" in e.value.allowed
    paper = crater_domain(load_scene(root / "scenes" / "fig6.toml", ['resolution.preset="converged"']))
    assert (paper["nr"], paper["nz"], paper["source"]) == (500, 300, "scene")
    # a preset grid that puts the surface off a cell face is the scene's one-line error, naming the preset
    bad = load_scene(s, ['resolution.preset="fast"', 'crater.gas_layer="0.51 um"'])
    with pytest.raises(SceneError) as e:
        validate(bad, {"crater_thresholds"})
    assert e.value.key == "crater.gas_layer" and "preset fast" in e.value.allowed
    # the grid is a function of the resolved scene: `xcav validate --toml` writes a scene that runs
    # the same grid, and two scenes with one stage cache key (made of resolved values) run one grid
    from typer.testing import CliRunner
    from coupling.cli import app
    for over in ([], ['resolution.preset="converged"'], ["crater.n_r=500", "crater.n_z=300"]):
        args = ["validate", str(s), "--toml"] + [a for o in over for a in ("--set", o)]
        r = CliRunner().invoke(app, args)
        assert r.exit_code == 0, r.output[-500:]
        again = tmp_path / "again.toml"
        again.write_text(r.output)
        d1, d2 = crater_domain(load_scene(again)), crater_domain(load_scene(s, over))
        assert (d1["nr"], d1["nz"], d1["source"]) == (d2["nr"], d2["nz"], d2["source"])
        assert [d1[k] for k in ("r_max", "z_extent", "gas_layer")] == pytest.approx([d2[k] for k in ("r_max", "z_extent", "gas_layer")])
    # the stage runs the preset's grid and says so
    s2 = tmp_path / "s2.toml"
    s2.write_text(_HEAD.replace('["14 kJ/cm^3", "28 kJ/cm^3"]', '["14 kJ/cm^3"]')
                  + 'r_max = "0.4 um"\nz_extent = "0.8 um"\ngas_layer = "0.2 um"\nt_end = "0.01 ns"\n'
                  + 'snapshot_times = []\nbeam_radius = "100 nm"\nxdmf_frames = 1\n[resolution]\npreset = "fast"\n')
    r = _xcav(["run", str(s2), "-o", str(tmp_path / "out")], tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    summ = json.loads((tmp_path / "out" / "crater.json").read_text())
    assert summ["grid"] == [20, 40] and summ["grid_from"] == "preset fast"
    assert summ["cell_nm"] == pytest.approx([20.0, 20.0])
