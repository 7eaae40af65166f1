"""The coupled run of ``scenes/paper.toml`` in miniature: beam -> hot-core MD -> hand-off -> the
MD-derived piston -> depth slices, history, channel end, crater -> scorecard.

The miniature is the paper scene itself with ``--set`` overrides (a tiny MD, two depths at the
fast preset, a coarse crater grid), so the test exercises the same stages, planner edges and
scorecard as ``make paper``. It asserts that the hand-off's numbers are the ones the piston and
the slow stage used, and that summary.json names the MD hand-off as their source; that the
scorecard lists every required quantity with the paper's numbers from paper_lif.toml; and (slow)
that a run killed with SIGKILL in the middle of a stage and run again gives the same scorecard,
taking the stages that had finished from the cache.
"""
import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from coupling.scorecard import REQUIRED

ROOT = Path(__file__).resolve().parent.parent
XCAV = Path(sys.executable).with_name("xcav")
PAPER = ROOT / "scenes" / "paper.toml"
MINI = [
    'run.outputs=["deposition","md_core","md_handoff","channel_end","radius_vs_depth","history",'
    '"crater_thresholds","scorecard"]',
    'md.r_system="2.4 nm"', 'md.r_hot="0.3 nm"', "md.cells_z=2", 'md.t_total="0.2 ps"', "md.cell_cells=2",
    'md.gamma_temperatures=["4000 K","10000 K"]', 'md.strength_temperatures=["1500 K","3000 K"]',
    'md.eos_densities=["0.4 g/cm^3","1.0 g/cm^3","2.6 g/cm^3"]', 'md.eos_temperatures=["2000 K","16000 K"]',
    'slice.depths=["100 um","390 um"]', 'resolution.preset="fast"',
    'crater.xi=["14 kJ/cm^3","28 kJ/cm^3"]', "crater.n_r=50", "crater.n_z=60", 'crater.t_end="0.1 ns"',
]
ENTRY_KEYS = {"id", "quantity", "unit", "paper", "ours", "reference", "compared_with", "tolerance", "pass",
              "figure", "note"}


def _args(out, extra=()):
    a = [str(XCAV), "run", str(PAPER), "-o", str(out)]
    for s in list(MINI) + list(extra):
        a += ["--set", s]
    return a


def _run(out, cache, extra=()):
    env = dict(os.environ, XCAV_CACHE_DIR=str(cache))
    p = subprocess.run(_args(out, extra), capture_output=True, text=True, env=env, timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def mini(tmp_path_factory):
    d = tmp_path_factory.mktemp("paper-mini")
    summary = _run(d / "out", d / "cache")
    return d / "out", summary


def test_miniature_chain(mini):
    """One test for the one miniature run (xdist would run a module fixture once per worker)."""
    _check_handoff_reaches_the_piston_and_the_slow_stage(*mini)
    _check_scorecard_has_every_required_entry_with_the_papers_numbers(*mini)


def _check_handoff_reaches_the_piston_and_the_slow_stage(out, s):
    hand = s["results"]["md_handoff"]
    rvd = s["results"]["radius_vs_depth"]
    src, val = rvd["parameter_sources"], rvd["parameters"]
    assert src["piston.gamma"].startswith("MD hand-off")
    assert src["piston.K_liquid"].startswith("MD hand-off")
    assert src["slow.tensile_strength"].startswith("MD hand-off")
    assert val["piston.gamma"] == pytest.approx(hand["gamma_eff"], rel=1e-12)
    assert val["piston.K_liquid"] == pytest.approx(hand["rho_hot_kg_m3"] * hand["c_hot_m_s"] ** 2, rel=1e-12)
    sig = sorted((p["T_K"], p["sigma_GPa"] * 1e9) for p in hand["melt_tensile_strength_GPa"])
    assert [x for p in val["slow.tensile_strength"] for x in p] == pytest.approx([x for p in sig for x in p], rel=1e-12)
    # a hot fluid's adiabatic exponent, not the paper's assumed 1.75 copied through
    assert 1.2 < val["piston.gamma"] < 3.5 and val["piston.gamma"] != 1.75
    # everything the continuum used has a source; nothing the MD does not give is attributed to it
    assert set(src) <= set(val)
    assert not src["piston.c_rarefaction"].startswith("MD")
    # the same numbers drove the history stage's piston (its r(t) exists and the cavity grew)
    assert s["results"]["history"]["parameters"] == val and s["results"]["history"]["parameter_sources"] == src
    h = s["results"]["history"]["depths"]["390"]
    assert h["r_max_um"] > 1.0


def _check_scorecard_has_every_required_entry_with_the_papers_numbers(out, s):
    card = json.loads((out / "scorecard.json").read_text())
    ids = [e["id"] for e in card["entries"]]
    assert tuple(ids) == REQUIRED
    paper = tomllib.loads((ROOT / "coupling" / "data" / "paper_lif.toml").read_text())
    by = {e["id"]: e for e in card["entries"]}
    for e in card["entries"]:
        assert set(e) == ENTRY_KEYS, e["id"]
        assert e["pass"] in (True, False, None)
        if e["ours"] is None:
            assert e["note"], f"{e['id']}: ours null without a reason"
    assert by["xi1_surface"]["paper"] == paper["beam"]["xi1_0_kJcm3"]
    assert by["xi2_surface"]["paper"] == paper["beam"]["xi2_0_kJcm3"]
    assert by["md_peak_pressure"]["paper"] == paper["md"]["p_peak_axis_GPa"]
    assert by["crater_threshold"]["paper"] == paper["fig6"]["xi_crater_kJcm3"]
    assert by["fig4d_xi2_radius"]["paper"] == paper["fig4d"]["radius_deep_um"]
    # the pulses are the paper's: Eqs. 1-4 give its surface energy densities
    assert by["xi2_surface"]["ours"] == pytest.approx(895.0, rel=0.03) and by["xi2_surface"]["pass"]
    assert by["potential_Tm"]["compared_with"] == "measurement" and by["potential_Tm"]["reference"] == 1121.0
    # the (r, z) quantity the chain cannot yet compute says so
    assert by["fig4d_near_surface_widening"]["ours"] is None and "(r, z)" in by["fig4d_near_surface_widening"]["note"]
    # the MD's numbers are the md_core stage's
    assert by["md_peak_pressure"]["ours"] == s["results"]["md_core"]["p_peak_axis_GPa"]
    rep = (out / "report.md").read_text()
    assert "| quantity | ours | paper |" in rep and "(fig4d.png)" in rep and "MD hand-off (gamma_eff)" in rep
    assert (out / "fig4d.png").exists() and (out / "fig5a.png").exists()


def test_a_users_own_pulse_gets_a_report_without_the_paper_column(tmp_path):
    env = dict(os.environ, XCAV_CACHE_DIR=str(tmp_path / "cache"))
    p = subprocess.run([str(XCAV), "run", str(ROOT / "scenes" / "default.toml"), "-o", str(tmp_path / "o"),
                        "--set", 'beam.pulse_energies=["50 uJ"]', "--set", 'run.outputs=["deposition","scorecard"]'],
                       capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    card = json.loads((tmp_path / "o" / "scorecard.json").read_text())
    assert tuple(e["id"] for e in card["entries"]) == REQUIRED
    # nothing to compare: the pulse is not the paper's, and the run has no MD or crater
    assert all(e["pass"] is None for e in card["entries"])
    by = {e["id"]: e for e in card["entries"]}
    assert by["xi2_surface"]["paper"] is None and by["fig4d_xi2_radius"]["paper"] is None
    assert by["potential_Tm"]["ours"] is None and by["crater_threshold"]["ours"] is None
    assert card["paper_pulses"] == {"E1": None, "E2": None}
    rep = (tmp_path / "o" / "report.md").read_text()
    assert "without the paper column" in rep


def _kill_during(out, cache, stage, extra=()):
    """Start the miniature, SIGKILL its process group once ``stage`` is running."""
    env = dict(os.environ, XCAV_CACHE_DIR=str(cache), PYTHONUNBUFFERED="1")
    p = subprocess.Popen(_args(out, extra), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                         start_new_session=True)
    seen = []
    t0 = time.time()
    for line in p.stdout:
        seen.append(line)
        if f"stage {stage}: running" in line:
            time.sleep(0.5)
            os.killpg(p.pid, signal.SIGKILL)
            break
        if time.time() - t0 > 600:
            break
    p.wait(timeout=60)
    assert p.returncode == -signal.SIGKILL, "".join(seen)[-2000:]
    return "".join(seen)


@pytest.mark.slow
def test_sigkill_at_any_stage_then_rerun_gives_the_same_scorecard(mini, tmp_path):
    ref_out, _ = mini
    out, cache = tmp_path / "o", tmp_path / "cache"
    _kill_during(out, cache, "md_handoff")
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "running"                      # never reported done
    assert not (out / "scorecard.json").exists()
    _kill_during(out, cache, "radius_vs_depth")
    assert not (out / "scorecard.json").exists()
    s = _run(out, cache)
    assert s["status"] == "ok"
    st = s["stages"]
    for done_before in ("deposition", "md_core", "md_handoff", "channel_end"):
        assert st[done_before]["cached"], done_before
    assert not st["scorecard"]["cached"]
    assert (out / "scorecard.json").read_bytes() == (ref_out / "scorecard.json").read_bytes()
