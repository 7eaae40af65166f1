"""Input checked before work starts (issue 20): every value a stage will check is checked by
``xcav validate`` (and by ``run`` before the first stage), strictly and safely, in one line naming
the key, the value as given and what is allowed."""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from coupling.cli import app

ROOT = Path(__file__).resolve().parent.parent
BASE = """
[run]
outputs = ["{out}"]
[beam]
pulse_energies = ["26.9 uJ", "81 uJ"]
attenuation_length = "475 um"
[resolution]
preset = "fast"
"""


def _one_line(result, code=2):
    out = result.output.strip()
    assert result.exit_code == code, out
    assert "Traceback" not in out and len(out.splitlines()) == 1, out
    return out


def _validate(tmp_path, body, *sets):
    p = tmp_path / "s.toml"
    p.write_text(body)
    args = ["validate", str(p)]
    for s in sets:
        args += ["--set", s]
    return CliRunner().invoke(app, args)


# (outputs, scene text to add, expected words): accepted by validate before issue 20, failing only
# after earlier stages ran (or never)
LATE = {
    "piston_gamma": ("history", "[slice.piston]\ngamma = 0.9\n", ["slice.piston.gamma = 0.9", "> 1"]),
    "piston_tau_zero": ("radius_vs_depth", "[slice.piston]\ntau = '0 ns'\n", ["slice.piston.tau = '0 ns'", "positive"]),
    "history_pulse": ("history", "[slice]\nhistory_pulse = 2\n", ["slice.history_pulse = 2", "0..1"]),
    "outer_radius_vs_beam": ("radius_vs_depth", "[slice]\ndepths = ['100 um', '1100 um']\nouter_radius = '0.4 um'\n",
                             ["slice.outer_radius = '0.4 um'", "1.5 x the cavity radius"]),
    "md_piston_without_handoff": ("radius_vs_depth", "[effects]\nmd_piston = true\n", ["effects.md_piston", "md_handoff"]),
    "negative_field_time": ("history", "[slice]\nfield_times = ['-1 ns', '5 ns']\n", ["slice.field_times", "≥ 0"]),
    "negative_snapshot_time": ("crater_thresholds", "[crater]\nsnapshot_times = ['-0.04 ns']\n",
                               ["crater.snapshot_times[0] = '-0.04 ns'", "> 0"]),
    "snapshot_after_t_end": ("crater_thresholds", "[crater]\nsnapshot_times = ['2 ns']\n",
                             ["crater.snapshot_times = ['2 ns']", "≤ crater.t_end"]),
    "gas_layer_off_a_face": ("crater_thresholds", "[crater]\nn_r = 500\nn_z = 21\n", ["crater.gas_layer", "whole number of z-cells"]),
    "negative_T0": ("md_core", "[md]\nT0 = '-5 K'\n", ["md.T0 = '-5 K'", "> 0"]),
    "negative_heating_time": ("md_core", "[md]\nheating_time = '-30 fs'\n", ["md.heating_time = '-30 fs'", "> 0"]),
    "peak_below_T0": ("md_core", "[md]\npeak_temperature = '200 K'\n", ["md.peak_temperature = '200 K'", "exceed T0"]),
    "md_params_missing": ("md_core", "[md]\nparams_file = '/nonexistent/p.json'\n",
                          ["md.params_file = '/nonexistent/p.json'", "no such file"]),
    "md_params_a_folder": ("md_core", "[md]\nparams_file = '/tmp'\n", ["md.params_file = '/tmp'", "is a folder"]),
    "potential_params_a_folder": ("potential", "[potential]\nparams_file = '/tmp'\n",
                                  ["potential.params_file = '/tmp'", "is a folder"]),
}


@pytest.mark.parametrize("name", sorted(LATE))
def test_validate_checks_what_the_stages_check(tmp_path, name):
    outputs, extra, words = LATE[name]
    r = _validate(tmp_path, BASE.format(out=outputs) + extra)
    line = _one_line(r)
    for w in words:
        assert w in line, (w, line)


def test_md_params_file_not_json_and_not_a_potential(tmp_path):
    bad = tmp_path / "p.json"
    bad.write_text("{not json")
    line = _one_line(_validate(tmp_path, BASE.format(out="md_core") + f"[md]\nparams_file = '{bad}'\n"))
    assert "md.params_file" in line and "not a fitted Eq. 5 parameter JSON file" in line
    bad.write_text(json.dumps([1, 2, 3]))
    line = _one_line(_validate(tmp_path, BASE.format(out="md_handoff") + f"[md]\nparams_file = '{bad}'\n"))
    assert "md.params_file" in line


def test_run_refuses_before_the_first_stage(tmp_path):
    """The piston error used to come after the deposition stage had run and been cached."""
    p = tmp_path / "s.toml"
    p.write_text(BASE.format(out="history").replace('["history"]', '["deposition", "history"]')
                 + "[slice.piston]\ngamma = 0.9\n")
    r = CliRunner().invoke(app, ["run", str(p), "-o", str(tmp_path / "o")], env={"XCAV_CACHE_DIR": str(tmp_path / "c")})
    assert "slice.piston.gamma" in _one_line(r)
    assert not (tmp_path / "o").exists() and not (tmp_path / "c" / "stages").exists()


@pytest.mark.parametrize("override, words", [
    ("beam.m2=true", ["beam.m2 = true", "a number, not true/false"]),
    ("effects.strength='yes'", ["effects.strength = 'yes'", "true or false"]),
    ("effects.damage=1", ["effects.damage = 1", "true or false"]),
    ("deposition.n_z=601.0", ["deposition.n_z = 601.0", "an integer"]),
    ("slice.piston.gamma=true", ["slice.piston.gamma = true", "a number"]),
    ("beam.m2=nan", ["beam.m2 = nan", "finite"]),
    ("run.title=3", ["run.title = 3", "a string"]),
])
def test_no_silent_coercion(tmp_path, override, words):
    line = _one_line(_validate(tmp_path, BASE.format(out="deposition"), override))
    for w in words:
        assert w in line, (w, line)


def test_unit_expressions_are_never_evaluated(tmp_path):
    """'9**9**9 uJ' made pint evaluate a 370-million-digit integer: the CPU spun forever."""
    p = tmp_path / "s.toml"
    p.write_text(BASE.format(out="deposition"))
    xcav = Path(sys.executable).with_name("xcav")
    for value in ("9**9**9 uJ", "2**64**8 J", "(1e9)**99 uJ", "81 uJ**99", "1e999 uJ", "81 uJ; import os"):
        t0 = time.time()
        try:
            r = subprocess.run([str(xcav), "validate", str(p), "--set", f"beam.pulse_energies={value}"],
                               capture_output=True, text=True, timeout=20, env=dict(os.environ))
        except subprocess.TimeoutExpired:
            pytest.fail(f"{value!r}: still parsing after 20 s")
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, (value, r.stderr)
        assert "beam.pulse_energies" in r.stderr and time.time() - t0 < 15


def test_deeply_nested_arrays_are_refused_without_recursion_error(tmp_path):
    deep = "[" * 3000 + "]" * 3000
    line = _one_line(_validate(tmp_path, BASE.format(out="deposition"), f"deposition.n_z={deep}"))
    assert "nested deeper than" in line and "RecursionError" not in line
    p = tmp_path / "deep.toml"
    p.write_text(f"[deposition]\nprofile_depths = {deep}\n")
    line = _one_line(CliRunner().invoke(app, ["validate", str(p)]))
    assert "nested deeper than" in line


@pytest.mark.parametrize("body, override, words, banned", [
    (BASE.format(out="deposition"), "beam=3", ["beam = 3", "must be a table [beam]"], ["BeamSection", "dictionary"]),
    (BASE.format(out="deposition"), "run=[1, 2]", ["run = [1, 2]", "a table"], ["RunSection"]),
    (BASE.format(out="deposition") + "[beem]\nm2 = 3\nspot = '1 um'\n", None, ["beem = {…}", "unknown key"], ["'m2'"]),
    (BASE.format(out="deposition") + "[md]\nr_hot = '3 nm'\n", None, ["md.r_hot = '3 nm'", "r_system / 2"],
     ["r_system': ", "{'"]),
])
def test_messages_name_the_key_not_classes_or_tables(tmp_path, body, override, words, banned):
    line = _one_line(_validate(tmp_path, body, *([override] if override else [])))
    for w in words:
        assert w in line, (w, line)
    for b in banned:
        assert b not in line, (b, line)


def test_scene_path_kinds_are_told_apart(tmp_path):
    d = tmp_path / "adir.toml"
    d.mkdir()
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    utf16 = tmp_path / "u16.toml"
    utf16.write_bytes('[run]\noutputs = ["deposition"]\n'.encode("utf-16"))
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    cases = {tmp_path / "none.toml": "no such file", d: "is a folder", Path("/dev/null"): "is a character device",
             empty: "is empty", utf16: "not UTF-8", fifo: "is a named pipe"}
    for path, words in cases.items():
        line = _one_line(CliRunner().invoke(app, ["validate", str(path)]))
        assert words in line and str(path) in line, line


def test_beam_duration_is_bounded_and_xdmf_frames_is_used():
    """beam.duration is recorded (the deposition is instantaneous): a pulse too long for that
    reading is refused, not ignored; crater.xdmf_frames picks the snapshots of the field file."""
    from coupling.errors import SceneError
    from coupling.scene import resolve
    with pytest.raises(SceneError, match="beam.duration = '5 ps'"):
        resolve({"beam": {"duration": "5 ps"}})
    assert resolve({"beam": {"duration": "100 fs"}}).beam.duration == pytest.approx(1e-13)
    from coupling.stages.crater import xdmf_times
    ts = [0.04e-9, 0.08e-9, 0.1e-9, 0.2e-9, 0.3e-9, 0.5e-9]
    assert xdmf_times(ts, 6) == ts
    assert xdmf_times(ts, 3) == [0.04e-9, 0.1e-9, 0.5e-9]
    assert xdmf_times(ts, 1) == [0.5e-9]
    with pytest.raises(SceneError, match="crater.xdmf_frames"):
        resolve({"crater": {"xdmf_frames": 0}})
