"""The (r, z) channel on 2 MPI ranks equals the serial run to round-off (issue 18: "the same
result on 1 and 2 ranks"), and an inverted element stops every rank with the one message.

Run under ``mpirun -n 2`` by the tests below (this file is also the helper script: ``python
tests/test_channel_mpi.py CASE`` on COMM_WORLD, compared on rank 0 with the same problem on
COMM_SELF). Measured: sphere (prescribed pressure, 272 cells, 94 steps) 6.8e-12 of the largest
wall displacement; channel with the per-depth gas piston 1.6e-16; with the gas column 0.0.
"""
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MPIRUN = Path(sys.executable).with_name("mpirun")

pytestmark = pytest.mark.mpi


def _problem(case):
    sys.path.insert(0, str(ROOT / "tests"))
    from continuum.materials import load_material
    from continuum.solid.channel import ChannelProblem, ChannelSettings, SphereProblem
    from continuum.solid.piston import PrescribedPressure, piston_params
    from continuum.solid.problem import solid_material
    if case == "sphere":
        mat = solid_material(load_material("LiF"), {"damage": False, "melting": False})
        pb = SphereProblem(material=mat, piston=PrescribedPressure(lambda t: 1e7 * (1 - math.exp(-t / 0.05e-9))),
                           a=1e-6, b=5e-6, outer_bc="dashpot", t_end=0.5e-9, artificial_viscosity=False)
        return pb, ChannelSettings(h_wall=0.1e-6, grading=1.1, h_max=0.5e-6, n_theta=16, n_history=50)
    if case == "inverted":
        mat = solid_material(load_material("LiF"), {"strength": False, "damage": False, "melting": False})
        pb = ChannelProblem(material=mat, piston=PrescribedPressure(lambda t: -5e13), r_wall=1e-6, r_out=4e-6,
                            z_max=2e-6, surface_bc="roller", t_end=5e-9, artificial_viscosity=False)
        return pb, ChannelSettings(n_wall=2, h_surf=0.25e-6, grading_z=1.0, h_max=0.5e-6)
    from lif_testdata import lif_model_data
    MAT = lif_model_data()
    rb, xi = 2.2259e-7, 3.3409e11          # ξ2 at 390 µm: the beam radius and ξ on the axis
    pb = ChannelProblem(material=solid_material(MAT), piston=piston_params(MAT), r_wall=lambda z: rb * (1 + z / 20e-6),
                        xi=xi, z_max=2e-6, r_out=5e-6, t_end=0.02e-9, gas_column=(case == "column"))
    return pb, ChannelSettings(n_wall=3, grading=1.2, h_max=1e-6, grading_z=1.2, h_zmax=1e-6, n_history=20)


def _main(case):
    from mpi4py import MPI
    import numpy as np
    from continuum.solid.channel import run_channel
    from xcav.errors import SolverError
    comm = MPI.COMM_WORLD
    pb, st = _problem(case)
    try:
        r2 = run_channel(pb, st, comm)
    except SolverError as e:
        print(json.dumps({"rank": comm.rank, "error": str(e)}), flush=True)
        return
    if comm.rank == 0:
        r1 = run_channel(pb, st, MPI.COMM_SELF)
        d = float(np.max(np.abs(r2.x_wall - r1.x_wall)) / np.max(np.abs(r1.x_wall - r1.X_wall[None])))
        print(json.dumps({"rank": 0, "diff": d, "steps": [r2.info["n_steps"], r1.info["n_steps"]],
                          "cells": [r2.info["n_cells"], r1.info["n_cells"]], "ranks": r2.info["ranks"],
                          "energy": [r2.energy["balance_error"], r1.energy["balance_error"]]}), flush=True)


def _mpirun(case, timeout=300):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    p = subprocess.run([str(MPIRUN), "-n", "2", sys.executable, str(Path(__file__).resolve()), case], cwd=ROOT,
                       env=env, capture_output=True, text=True, timeout=timeout)
    # the ranks' lines can arrive glued together through mpirun: decode the objects one by one
    out, dec, k = [], json.JSONDecoder(), 0
    text = p.stdout
    while True:
        k = text.find("{", k)
        if k < 0:
            break
        obj, k = dec.raw_decode(text, k)
        out.append(obj)
    return p, out


@pytest.mark.parametrize("case", ["sphere", "law", "column"])
def test_two_ranks_equal_one_rank(case):
    p, lines = _mpirun(case)
    assert p.returncode == 0, p.stderr[-2000:]
    (out,) = lines
    assert out["ranks"] == 2 and out["cells"][0] == out["cells"][1]
    assert out["steps"][0] == out["steps"][1]
    assert out["diff"] < 1e-10
    assert out["energy"][0] == pytest.approx(out["energy"][1], rel=1e-8, abs=1e-14)


def test_inverted_element_stops_both_ranks_with_one_message():
    p, lines = _mpirun("inverted")
    assert p.returncode == 0, p.stderr[-2000:]
    assert sorted(x["rank"] for x in lines) == [0, 1]
    msgs = {x["error"] for x in lines}
    assert len(msgs) == 1 and "inverted element at R=" in msgs.pop()


if __name__ == "__main__":
    _main(sys.argv[1])
