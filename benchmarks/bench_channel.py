"""Benchmark: cost of the (r, z) channel solver per cell·step, against the depth slice's.

    .venv/bin/python benchmarks/bench_channel.py [--n-wall 8] [--t-end-ns 3] [--rows 1]
    .venv/bin/mpirun -n 2 .venv/bin/python benchmarks/bench_channel.py --channel-only --rows 16 --t-end-ns 1

Two problems with the same physics (ξ2 at 390 µm: the LiF model, the gas piston, shock
viscosity, no rezoning), the slice's radial mesh in both:

* the depth slice (``continuum.solid.slice``, its compiled fused loop);
* the channel's z-invariant strip of ``--rows`` cells in z (``continuum.solid.channel``), which
  gives the slice's r(t) (``tests/test_channel_verification.py``), so both do the same work per
  radial cell.

Prints the steps, cells, wall time, µs per cell·step (channel: per 2×2-Gauss cell) and the
channel's timer split (kinematics, constitutive update, forces incl. the piston, other =
Python bookkeeping, histories, step size). The clock starts after a warm-up run of each
(numba cache, DOLFINx forms). ``--channel-only`` times the channel alone on COMM_WORLD (run it
under ``mpirun -n 1`` and ``-n 2`` for the 2-rank speed-up).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from mpi4py import MPI  # noqa: F401  (before dolfinx)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n-wall", type=float, default=8.0)
    ap.add_argument("--t-end-ns", type=float, default=3.0)
    ap.add_argument("--rows", type=int, default=1, help="cells of the strip in z")
    ap.add_argument("--channel-only", action="store_true", help="time the channel alone on COMM_WORLD")
    a = ap.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from lif_testdata import lif_model_data
    from coupling.beam import Beam
    from continuum.solid.channel import ChannelProblem, ChannelSettings, run_channel
    from continuum.solid.piston import piston_params
    from continuum.solid.problem import SliceProblem, SolverSettings, solid_material
    from continuum.solid.slice import run_slice
    mat = lif_model_data()
    beam = Beam(pulse_energy=81e-6, fwhm=0.41e-6, photon_energy_eV=9000.0, m2=3.0, formula="LiF",
                density=2638.0, attenuation_length=475e-6)
    z = 390e-6
    rb, xi = float(beam.r_beam(z)), float(beam.xi_axis(z))
    pp = piston_params(mat)
    kw = dict(n_wall=a.n_wall, grading=1.06, h_max=1e-6, rezone=False, n_history=400)
    hz = rb / a.n_wall

    def slice_run(t_end):
        return run_slice(SliceProblem(material=solid_material(mat), piston=pp, r_wall0=rb, xi=xi, depth=z,
                                      r_out=40e-6, t_end=t_end), SolverSettings(**kw))

    def channel_run(t_end, comm=MPI.COMM_SELF):
        rows = a.rows
        return run_channel(ChannelProblem(material=solid_material(mat), piston=pp, r_wall=rb, xi=xi, depth0=z,
                                          z_max=rows * hz, r_out=40e-6, surface_bc="roller", t_end=t_end),
                           ChannelSettings(**kw, h_surf=hz * (0.999 if rows == 1 else 1.0), grading_z=1.0), comm)

    if a.channel_only:
        comm = MPI.COMM_WORLD
        channel_run(2e-11, comm)
        comm.Barrier()
        t0 = time.perf_counter()
        c = channel_run(a.t_end_ns * 1e-9, comm)
        comm.Barrier()
        wc = time.perf_counter() - t0
        if comm.rank == 0:
            nc, cc = c.info["n_steps"], c.info["n_cells"]
            setup = c.info["timers_s"]["setup"]          # mesh, distribution, forms: before the time loop
            print(f"channel on {comm.size} rank(s): {nc} steps x {cc} cells, {wc:.2f} s "
                  f"(set-up {setup:.2f} s, time loop {wc - setup:.2f} s), {1e6 * wc / (nc * cc):.3f} us per cell-step "
                  f"({1e6 * (wc - setup) / (nc * cc):.3f} in the loop); r_max {c.r_max[0] * 1e6:.4f} um")
        return

    slice_run(2e-11)
    channel_run(2e-11)
    t_end = a.t_end_ns * 1e-9
    t0 = time.perf_counter()
    s = slice_run(t_end)
    ws = time.perf_counter() - t0
    t0 = time.perf_counter()
    c = channel_run(t_end)
    wc = time.perf_counter() - t0
    ns, es = s.info["n_steps"], s.info["n_elements"]
    nc, cc = c.info["n_steps"], c.info["n_cells"]
    print(f"slice   : {ns} steps x {es} cells, {ws:.2f} s, {1e6 * ws / (ns * es):.3f} us per cell-step")
    print(f"channel : {nc} steps x {cc} cells ({c.info['n_points']} points), {wc:.2f} s, "
          f"{1e6 * wc / (nc * cc):.3f} us per cell-step ({wc / ws:.1f}x the slice's wall time)")
    tm = c.info["timers_s"]
    tot = sum(v for k, v in tm.items() if k != "setup")
    print("channel split: " + ", ".join(f"{k} {v:.2f} s ({100 * v / tot:.0f} %)" for k, v in tm.items()
                                          if k != "setup") + f"; setup {tm['setup']:.2f} s")
    print(f"r_max slice {s.r_max * 1e6:.4f} um, channel {c.r_max[0] * 1e6:.4f} um")


if __name__ == "__main__":
    main()
