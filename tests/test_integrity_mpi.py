"""Under MPI a run's verdict is collective: a failure on one rank ends every rank within 10 s,
with the exit status of the failure and one line (issue 20). The test stages of
``tests/xcav_teststages.py`` fail on one rank while the other waits in a collective call, computes
without a checkpoint, or works through items; the real scene is a 1 J history (inverted element)."""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MPIRUN = Path(sys.executable).with_name("mpirun")
HELPER = ROOT / "tests" / "xcav_teststages.py"

pytestmark = pytest.mark.mpi


def _mpirun(args, tmp_path, timeout=120, **env):
    e = dict(os.environ, XCAV_CACHE_DIR=str(tmp_path / "cache"), **env)
    t0 = time.time()
    try:
        p = subprocess.run([str(MPIRUN), "-n", "2"] + args, cwd=ROOT, env=e, capture_output=True, text=True,
                           timeout=timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f"mpirun -n 2 did not end within {timeout} s (a rank waits for one that failed)")
    return p, time.time() - t0, time.time()


@pytest.mark.parametrize("mode, code, words", [
    ("fail_in_collective", 1, ["stage _test_stage failed on MPI rank 1", "inverted element"]),
    ("fail_while_computing", 1, ["stage _test_stage failed on MPI rank 1", "inverted element"]),
    ("fail_between_items", 1, ["stage _test_stage failed on MPI rank 1", "inverted element"]),
    ("input_on_one_rank", 2, ["scene error: slice.depths = '5 um': a depth the test refuses"]),
])
def test_a_failure_on_one_rank_ends_every_rank(tmp_path, mode, code, words):
    scene = tmp_path / "s.toml"
    scene.write_text('[run]\noutputs = ["_test"]\n')
    stamp = tmp_path / "failed_at"
    p, wall, t_end = _mpirun([sys.executable, str(HELPER), "run", str(scene), "-o", str(tmp_path / "o")], tmp_path,
                             XCAV_TEST_MODE=mode, XCAV_TEST_STAMP=str(stamp))
    assert p.returncode == code, p.stderr
    err = p.stderr.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in p.stderr, p.stderr
    for w in words:
        assert w in err[0], err[0]
    after = t_end - float(stamp.read_text())
    assert after < 10.0, f"the other rank ended {after:.1f} s after the failure"
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["status"] == "failed" and s["stages"]["_test_stage"]["status"] == "failed"
    if code == 1:
        rec = json.loads((tmp_path / "o" / "errors" / "_test_stage.json").read_text())
        assert "inverted element" in rec["error"]
    # no temporary stage folder left behind in the cache
    stages = tmp_path / "cache" / "stages"
    assert not [d for d in stages.iterdir() if d.name.startswith("._test_stage")]


@pytest.mark.slow
def test_history_with_a_1J_pulse_under_mpirun_fails_like_the_serial_run(tmp_path):
    """The reported hang: 1 J at 390 um inverts an element at once; rank 1 has no depth."""
    scene = tmp_path / "s.toml"
    scene.write_text('[run]\noutputs = ["history"]\n[beam]\npulse_energies = ["1 J"]\nattenuation_length = "475 um"\n'
                     '[resolution]\npreset = "fast"\n[slice]\nhistory_depths = ["390 um"]\nt_relax = "5 ns"\n')
    xcav = [sys.executable, "-c", "from coupling.cli import main; main()"]
    env = dict(os.environ, XCAV_CACHE_DIR=str(tmp_path / "cache1"))
    t0 = time.time()
    serial = subprocess.run(xcav + ["run", str(scene), "-o", str(tmp_path / "serial")], cwd=ROOT, env=env,
                            capture_output=True, text=True, timeout=600)
    t_serial = time.time() - t0
    assert serial.returncode == 1 and "inverted element" in serial.stderr
    p, wall, _ = _mpirun(xcav + ["run", str(scene), "-o", str(tmp_path / "mpi")], tmp_path, timeout=max(120, 4 * t_serial))
    assert p.returncode == 1, p.stderr
    err = p.stderr.strip().splitlines()
    assert len(err) == 1 and "inverted element" in err[0] and "Traceback" not in p.stderr
    assert wall < t_serial + 10.0, (wall, t_serial)
    assert json.loads((tmp_path / "mpi" / "summary.json").read_text())["status"] == "failed"


def test_crater_sweep_splits_over_ranks_and_gives_the_serial_table(tmp_path):
    """mpirun -n 2: each rank runs its share of the ξ sweep (not the whole sweep twice); the table
    and the figures are the serial run's."""
    xcav = Path(sys.executable).with_name("xcav")
    over = ["--set", "crater.n_r=40", "--set", "crater.n_z=60", "--set", 'crater.t_end="0.1 ns"',
            "--set", 'crater.xi=["14 kJ/cm^3","21 kJ/cm^3","28 kJ/cm^3"]']
    scene = str(ROOT / "scenes" / "fig6.toml")
    e = dict(os.environ, XCAV_CACHE_DIR=str(tmp_path / "c1"))
    s = subprocess.run([str(xcav), "run", scene, "-o", str(tmp_path / "serial")] + over, cwd=ROOT, env=e,
                       capture_output=True, text=True, timeout=300)
    assert s.returncode == 0, s.stderr
    p, _wall, _ = _mpirun([str(xcav), "run", scene, "-o", str(tmp_path / "mpi")] + over, tmp_path, timeout=300)
    assert p.returncode == 0, p.stderr
    # rank 0 reports its share: 2 of the 3 ξ (the whole sweep on each rank would say 3/3)
    assert "[2/2] xi" in p.stdout and "[3/3] xi" not in p.stdout, p.stdout
    a = (tmp_path / "serial" / "crater_sweep.csv").read_text()
    assert a == (tmp_path / "mpi" / "crater_sweep.csv").read_text() and len(a.splitlines()) == 4
    for f in ("fig6a.png", "fig6bc.png", "fig6de.png", "bn_fields.xdmf"):
        assert (tmp_path / "mpi" / f).exists(), f
