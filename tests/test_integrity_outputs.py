"""Outputs a user can trust and read (issue 20): permissions from the umask, no float noise,
ParaView files as XDMF + HDF5 with units, paper data only for the paper's beam, validity
statements, progress off a terminal, fig4c.png its own figure, the key reference."""
import json
import os
import re
import stat
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from typer.testing import CliRunner

from coupling.cli import app

ROOT = Path(__file__).resolve().parent.parent
from test_planner import SCENE          # the paper's two pulses, a small deposition grid  # noqa: E402


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o027, 0o640)])
def test_outputs_and_cache_follow_the_umask(tmp_path, umask, mode):
    s = tmp_path / "s.toml"
    s.write_text(SCENE)
    xcav = Path(sys.executable).with_name("xcav")
    env = dict(os.environ, XCAV_CACHE_DIR=str(tmp_path / "cache"))
    p = subprocess.run([str(xcav), "run", str(s), "-o", str(tmp_path / "o")], env=env, capture_output=True,
                       text=True, preexec_fn=lambda: os.umask(umask), timeout=300)
    assert p.returncode == 0, p.stderr
    files = [f for f in list((tmp_path / "o").iterdir()) + list((tmp_path / "cache" / "stages").rglob("*"))
             if f.is_file() and not f.name.startswith(".")]
    assert {f.name for f in files} >= {"summary.json", "deposition.csv", "deposition.png", "result.json"}
    bad = {str(f): oct(stat.S_IMODE(f.stat().st_mode)) for f in files if stat.S_IMODE(f.stat().st_mode) != mode}
    assert bad == {}
    entry = next(d for d in (tmp_path / "cache" / "stages").iterdir() if d.name.startswith("deposition-"))
    assert stat.S_IMODE(entry.stat().st_mode) == 0o777 & ~umask


def test_json_has_no_unit_conversion_noise(tmp_path, monkeypatch):
    monkeypatch.setenv("XCAV_CACHE_DIR", str(tmp_path / "cache"))
    s = tmp_path / "s.toml"
    s.write_text(SCENE)
    assert CliRunner().invoke(app, ["run", str(s), "-o", str(tmp_path / "o")]).exit_code == 0
    text = (tmp_path / "o" / "summary.json").read_text()
    assert '"pulse_energy_uJ": 26.9,' in text
    noisy = re.findall(r"\d\.\d*(?:0000000|9999999)\d+", text)
    assert noisy == []
    from coupling.io import dumps_json
    assert json.loads(dumps_json({"x": 2.69e-5 * 1e6, "y": [0.1 + 0.2], "z": np.float64(1 / 3)})) == \
        {"x": 26.9, "y": [0.3], "z": 0.333333333333333}


def test_xdmf_hdf5_series_round_trip_with_units(tmp_path):
    from coupling.fields import read_xdmf_series, write_xdmf_series
    pts = np.linspace(0, 1e-6, 5)[:, None]
    cells = np.column_stack([np.arange(4), np.arange(1, 5)])
    steps = [(t, {"v_m_s": np.full(5, t)}, {"pressure_Pa": np.arange(4) * t}) for t in (1e-9, 2e-9)]
    path = write_xdmf_series(tmp_path / "f.xdmf", pts, cells, "line", steps, {"v_m_s": "m/s", "pressure_Pa": "Pa"})
    assert (tmp_path / "f.h5").is_file()
    xml = path.read_text()
    assert 'Format="HDF">f.h5:/' in xml and "geometry: m; time: s" in xml and "pressure_Pa [Pa]" in xml
    back = read_xdmf_series(path)
    assert [s["t"] for s in back["steps"]] == [1e-9, 2e-9]
    assert back["units"] == {"v_m_s": "m/s", "pressure_Pa": "Pa"}
    np.testing.assert_array_equal(back["steps"][1]["cell"]["pressure_Pa"], np.arange(4) * 2e-9)
    np.testing.assert_array_equal(back["points"][:, 0], pts[:, 0])
    import meshio          # the reader many FEniCSx scripts use reads it too
    with meshio.xdmf.TimeSeriesReader(str(path)) as rd:
        rd.read_points_cells()
        _t, pd, cd = rd.read_data(1)
        assert "v_m_s" in pd and "pressure_Pa" in cd
    # a step whose nodes moved (an ALE rezone) carries its own geometry; the others keep the mesh's
    moved = pts * 1.5
    path2 = write_xdmf_series(tmp_path / "m.xdmf", pts, cells, "line", [steps[0], steps[1] + (moved,)],
                              {"v_m_s": "m/s", "pressure_Pa": "Pa"})
    back2 = read_xdmf_series(path2)
    np.testing.assert_array_equal(back2["steps"][0]["points"][:, 0], pts[:, 0])
    np.testing.assert_array_equal(back2["steps"][1]["points"][:, 0], moved[:, 0])
    with meshio.xdmf.TimeSeriesReader(str(path2)) as rd:
        rd.read_points_cells()
        assert rd.read_data(1)[1]["v_m_s"].shape == (5,)
    with pytest.raises(ValueError, match="has no unit"):
        write_xdmf_series(tmp_path / "g.xdmf", pts, cells, "line", steps, {"v_m_s": "m/s"})
    assert not (tmp_path / "g.xdmf").exists() and not (tmp_path / "g.h5").exists()
    assert not list(tmp_path.glob(".*.part"))


def test_slice_fields_are_si_with_units_in_the_names(tmp_path):
    from coupling.fields import read_xdmf_series
    from coupling.stages.slice import _write_fields
    n = 6
    R = np.linspace(2e-7, 4e-5, n)
    f = {"t": 1e-9, "r_node": R * 1.1, "R_node": R, "v_node": np.ones(n), "sigma_rr": np.ones(n - 1) * 1e9,
         "pressure": np.ones(n - 1), "rho": np.ones(n - 1) * 2638.0, "damage": np.zeros(n - 1), "T": np.ones(n - 1) * 300}
    _write_fields(tmp_path / "fields_z390um.xdmf", [f, {**f, "t": 5e-9}])
    back = read_xdmf_series(tmp_path / "fields_z390um.xdmf")
    assert back["units"]["pressure_Pa"] == "Pa" and back["units"]["r_m"] == "m" and back["units"]["damage"] == "1"
    assert set(back["steps"][0]["point"]) == {"r_m", "R_m", "v_m_s"}
    assert {"sigma_rr_Pa", "rho_kg_m3", "T_K", "damage"} <= set(back["steps"][0]["cell"])
    np.testing.assert_allclose(back["points"][:, 0], R)                   # metres, not µm
    assert [s["t"] for s in back["steps"]] == [1e-9, 5e-9]               # seconds, not ns


def test_crater_field_file_is_hdf5_and_keeps_xdmf_frames(tmp_path):
    from mpi4py import MPI
    from coupling.context import StageContext
    from coupling.fields import read_xdmf_series
    from coupling.scene import resolve
    from coupling.stages.crater import _xdmf
    rf, zf = np.linspace(0, 1e-6, 5), np.linspace(-1e-6, 0.5e-6, 4)
    snap = {k: np.ones((3, 4)) for k in ("alpha_s", "p", "rho", "ur", "uz", "failed")}
    run = {"rf": rf, "zf": zf, "snaps": {t: snap for t in (0.04e-9, 0.08e-9, 0.2e-9, 0.3e-9, 0.5e-9)}}
    ctx = StageContext(resolve({}), MPI.COMM_SELF, tmp_path, {}, {}, "k", False)
    _xdmf(ctx, run, 3, 14e9)
    back = read_xdmf_series(tmp_path / "bn_fields.xdmf")
    assert [s["t"] for s in back["steps"]] == [0.04e-9, 0.2e-9, 0.5e-9]
    assert back["units"] == {"alpha_s": "1", "p_Pa": "Pa", "rho_kg_m3": "kg/m^3", "u_r_m_s": "m/s",
                             "u_z_m_s": "m/s", "failed": "1"}
    assert (tmp_path / "bn_fields.h5").is_file() and (tmp_path / "bn_fields.xdmf").stat().st_size < 20_000


def _beams(**over):
    from continuum.materials import load_material
    from coupling.beam import Beam
    from coupling.scene import resolve
    sc = resolve({"beam": {"attenuation_length": "475 um", **over}})
    return [Beam.from_scene(sc.beam, load_material("LiF"), i) for i in range(len(sc.beam.pulse_energies))]


def test_paper_match_is_the_papers_beam_only():
    from coupling.paper import paper_match
    assert paper_match(_beams(), "LiF") == {"E1": 0, "E2": 1}
    assert paper_match(_beams(pulse_energies=["81 uJ"]), "LiF") == {"E1": None, "E2": 0}
    assert paper_match(_beams(attenuation_length="auto"), "LiF") == {"E1": 0, "E2": 1}   # xraydb: 477 um
    for over in ({"photon_energy": "12 keV"}, {"m2": 2.0}, {"spot_fwhm": "1 um"}, {"attenuation_length": "300 um"},
                 {"pulse_energies": ["50 uJ"]}):
        assert paper_match(_beams(**over), "LiF") == {"E1": None, "E2": None}, over
    assert paper_match(_beams(), "Al") == {"E1": None, "E2": None}


def _labels(fig) -> str:
    return " ".join([lbl for ax in fig.axes for lbl in ax.get_legend_handles_labels()[1]]
                    + [t.get_text() for ax in fig.axes for t in ax.texts])


def test_figures_overlay_paper_data_only_for_the_papers_beam():
    import matplotlib.pyplot as plt
    from coupling.stages.deposition import _figure
    z, r = np.linspace(0, 1.2e-3, 11), np.linspace(0, 1.2e-5, 11)
    paper = _figure(_beams(), z, r, [0.0], "LiF")
    other = _figure(_beams(photon_energy="12 keV"), z, r, [0.0], "LiF")
    assert "paper: ξ1 where the channel ends" in _labels(paper) and "paper: ξ1(0), ξ2(0)" in _labels(paper)
    assert "paper:" not in _labels(other) and "not the paper's" in _labels(other)
    from coupling.stages.slice import _fig4d
    rows = [{"xi0_kJcm3": 895.0, "depth_um": z, "r_final_um": 1.0, "r_max_um": 2.0, "r_b_um": 0.2, "r_liquid_um": None}
            for z in (100.0, 390.0)]
    assert "paper (ξ2)" in _labels(_fig4d(rows, {"E1": None, "E2": 895.0}))
    lab = _labels(_fig4d(rows, {"E1": None, "E2": None}))
    assert "paper (" not in lab and "not the paper's" in lab
    plt.close("all")


def _fake_history():
    t = np.linspace(0, 40e-9, 200)
    return SimpleNamespace(t=t, r_cavity=2e-7 + 1e-6 * np.sin(t / 4e-8 * 3), r_wall=2e-7 + 1e-6 * np.sin(t / 4e-8 * 3),
                           v_wall=np.cos(t / 1e-8), p_wall=1e10 * np.exp(-t / 3e-9), r_max=1.2e-6,
                           energy={k: np.linspace(0, 1, 200) for k in
                                   ("piston_work", "kinetic", "internal", "boundary_outflow", "remap")}
                           | {"balance_error": 1e-3})


def test_fig4c_composite_has_the_pressure_and_energy_panels(tmp_path):
    import matplotlib.pyplot as plt
    from coupling.io import atomic_save_figure
    from coupling.stages.slice import _fig4c, _fig4c_panels
    beam = _beams(pulse_energies=["81 uJ"])[0]
    r = _fake_history()
    single, composite = _fig4c(r, 390e-6, beam, True), _fig4c_panels(r, 390e-6, beam, True)
    ylabels = [ax.get_ylabel() for ax in composite.axes]
    assert "cavity pressure p (GPa)" in ylabels and "energy per length (J/m)" in ylabels
    assert "energy per length (J/m)" not in [ax.get_ylabel() for ax in single.axes]
    a, b = atomic_save_figure(single, tmp_path / "a.png"), atomic_save_figure(composite, tmp_path / "b.png")
    assert a.read_bytes() != b.read_bytes()
    assert "paper:" not in _labels(_fig4c(r, 390e-6, beam, False))
    plt.close("all")


def test_validity_statements_reach_the_summary_and_the_figure(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt
    from coupling.planner import run_plan
    from coupling.registry import _PRODUCER, _STAGES, stage
    from coupling.scene import resolve
    from coupling.validity import stamp
    monkeypatch.setenv("XCAV_CACHE_DIR", str(tmp_path / "cache"))
    said = ["final radius from a model that locks at r_max (test)"]

    @stage(produces=("_valid",), name="_valid_stage")
    def _valid(ctx):
        return {"r": 1.0, "validity": said}
    try:
        sc = resolve({})
        sc.run.outputs = ["_valid"]
        s = run_plan(sc, tmp_path / "o", log=lambda *a: None)
        assert s["validity"] == {"_valid_stage": said}
        assert json.loads((tmp_path / "o" / "summary.json").read_text())["validity"] == {"_valid_stage": said}
    finally:
        _STAGES.pop("_valid_stage", None)
        _PRODUCER.pop("_valid", None)
    fig, _ax = plt.subplots()
    stamp(fig, said)
    assert any(said[0] in t.get_text() for t in fig.texts)
    plt.close(fig)


def test_progress_lines_with_an_eta_when_not_on_a_terminal(tmp_path, capsys, monkeypatch):
    from mpi4py import MPI
    from coupling import context
    from coupling.context import StageContext
    from coupling.scene import resolve
    ctx = StageContext(resolve({}), MPI.COMM_SELF, tmp_path, {}, {}, "k", True)
    clock = [100.0]
    monkeypatch.setattr(context.time, "monotonic", lambda: clock[0])
    ctx._t0 = 100.0
    for i in range(1, 11):
        clock[0] = 100.0 + 10.0 * i          # 10 s per item
        ctx.progress(i, 10, f"slice z = {i}00 um")
    lines = capsys.readouterr().out.rstrip("\n").split("\n")
    # rate-limited to one line per LINE_EVERY_S (15 s): items 1, 3, 5, 7, 9 and the end
    assert len(lines) == 6, lines
    assert lines[0] == "  [1/10] slice z = 100 um (10s elapsed, ETA 1m30s)"
    assert lines[-1] == "  [10/10] slice z = 1000 um (done in 1m40s)"
    assert all("\r" not in line for line in lines)


def test_keys_lists_every_schema_key_with_unit_default_and_allowed():
    from coupling.keyref import key_rows
    from coupling.scene import scene_model
    r = CliRunner().invoke(app, ["keys"])
    assert r.exit_code == 0
    lines = r.output.splitlines()
    assert lines[0].split() == ["KEY", "UNIT", "DEFAULT", "ALLOWED"]

    def leaves(model, prefix=""):
        for name, f in model.model_fields.items():
            a = f.annotation
            if isinstance(a, type) and hasattr(a, "model_fields"):
                yield from leaves(a, f"{prefix}{name}.")
            else:
                yield prefix + name
    keys = list(leaves(scene_model()))
    printed = [line.split()[0] for line in lines[1:]]
    assert sorted(printed) == sorted(keys) and len(printed) == len(set(printed))
    rows = {row.key: row for row in key_rows()}
    assert all(row.allowed for row in rows.values())
    assert rows["beam.spot_fwhm"].unit == "length (m)" and rows["beam.spot_fwhm"].default == '"0.41 um"'
    assert rows["crater.n_r"].allowed[0] == "integer 8 … 20000" and "preset" in rows["crater.n_r"].allowed[-1]
    assert rows["slice.piston.gamma"].unit == "number" and "> 1" in rows["slice.piston.gamma"].allowed[0]
    one = CliRunner().invoke(app, ["keys", "slice.piston"])
    assert one.exit_code == 0 and all(line.startswith("slice.piston.") for line in one.output.splitlines()[1:])
    bad = CliRunner().invoke(app, ["keys", "beem"])
    assert bad.exit_code == 2 and "keys SECTION = 'beem'" in bad.output


def test_validate_prints_the_resolved_scene_as_toml(tmp_path):
    import tomllib
    from coupling.scene import load_scene, scene_to_dict
    s = tmp_path / "s.toml"
    s.write_text(SCENE)
    r = CliRunner().invoke(app, ["validate", str(s), "--toml", "--set", "beam.m2=2.5"])
    assert r.exit_code == 0
    data = tomllib.loads(r.output)
    assert data["beam"]["m2"] == 2.5 and data["beam"]["spot_fwhm"] == "4.1e-07 m" and "slice" in data
    (tmp_path / "r.toml").write_text(r.output)
    assert scene_to_dict(load_scene(tmp_path / "r.toml")) == scene_to_dict(load_scene(s, ["beam.m2=2.5"]))
