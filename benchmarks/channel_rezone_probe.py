"""Probe of the channel scene's wall-layer rezone (docs/CHANNEL.md, "The repeated rezone near the crater's
floor"): runs ``scenes/channel.toml`` through the stage's ``run_scene`` and writes one line per rezone —
the nodes moved and the largest move, the largest velocity change at a moved node, the kinetic energy
turned into heat, the pressure and J̄ change of the remapped cells against the overlap means of the old
cells (the remap's density inconsistency), the wall-node zigzag (largest second difference of the node
radii down columns 0–2 under the crater) and the cells whose corner sine fired the trigger; with
``--dump-after T`` the rows under the crater's floor (positions, velocities, J̄, p) are saved each rezone.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 NUMBA_NUM_THREADS=1 .venv/bin/python \
        benchmarks/channel_rezone_probe.py OUT.log --t-end-ns 5 [--set channel.shear_viscosity=tensor] \
        [--over rezone_every=20 --over rezone_consistent=True]

A diagnostic (it wraps ``WallRezone.apply`` and ``material_consistency``); no physics here.
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np
from mpi4py import MPI  # noqa: F401  (before dolfinx)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("log")
    ap.add_argument("--t-end-ns", type=float, default=5.0)
    ap.add_argument("--set", action="append", default=[], help="scene override, e.g. channel.shear_viscosity=tensor")
    ap.add_argument("--over", action="append", default=[], help="ChannelSettings field=python literal")
    ap.add_argument("--dump-after", type=float, default=None, help="ns: save the rows under the floor each rezone")
    a = ap.parse_args(argv)
    import ast
    import scipy.sparse as sp
    from continuum.solid import channel_rezone as crz
    from coupling.scene import load_scene
    from coupling.stages.channel import profile_numbers, run_scene
    over = {k: ast.literal_eval(v) for k, v in (s.split("=", 1) for s in a.over)}
    log = open(a.log, "w")
    ctx = {"t": 0.0, "dumps": []}
    orig_apply, orig_mc = crz.WallRezone.apply, crz.material_consistency

    def cellp(state, n_c):
        s = np.asarray(state["sigma"], float).reshape(n_c, -1, 3, 3)
        return -np.trace(s, axis1=2, axis2=3).mean(axis=1) / 3.0

    def apply(self, ops, u, v, M, state, mat, alive_b, point_fields=None, cell_fields=None, fix_z=None):
        n_c = ops.n_cells
        A = np.asarray(alive_b)[self.cell]
        if self.q_last_c is not None:
            q = np.empty(A.shape)
            crz.quad_quality(ops.X + u, self.node, A.astype(np.uint8), q)
            fk, fj = np.nonzero((q < 0.5) & (q < self.q_last_c - 0.1) & (self.q_last_c < 1.0))
            log.write(f"TRIG t={ctx['t']*1e9:.4f} q-cells={len(fk)} "
                      + " ".join(f"({k},{j}):{q[k, j]:.2f}/{self.q_last_c[k, j]:.2f}" for k, j in list(zip(fk, fj))[:6]) + "\n")
        ctx.update(p0=cellp(state, n_c), J0=np.asarray(state["J"], float).reshape(n_c, -1).mean(axis=1),
                   x0=(ops.X + u).copy(), v0=v.copy(), X0=ops.X.copy(), rz=self, A=A, ops=ops)
        res = orig_apply(self, ops, u, v, M, state, mat, alive_b, point_fields, cell_fields, fix_z)
        ctx["res"] = res
        if res is None:
            log.write(f"REFUSED t={ctx['t']*1e9:.4f} {'; '.join(self.why)}\n")
        return res

    def mc(state, mat, F, pts):
        orig_mc(state, mat, F, pts)
        res, ops, self, A = ctx["res"], ctx["ops"], ctx["rz"], ctx["A"]
        n_c = ops.n_cells
        ac, ids = res["cells"], res["moved"]
        p1 = cellp(state, n_c)
        J1 = np.asarray(state["J"], float).reshape(n_c, -1).mean(axis=1)
        kk, jj = self.row[ac], self.col[ac]
        nmax = len(ac) * (2 * crz.WINDOW + 1) ** 2
        o_n, o_o, o_m, ms = np.empty(nmax, np.int64), np.empty(nmax, np.int64), np.empty(nmax), np.empty(len(ac))
        cnt = crz.overlaps(ctx["X0"], ops.X, self.node, A.astype(np.uint8), kk, jj, o_n, o_o, o_m, ms)
        Wm = sp.csr_matrix((o_m[:cnt] / ms[o_n[:cnt]], (o_n[:cnt], self.cell.ravel()[o_o[:cnt]])), shape=(len(ac), n_c))
        dJ = J1[ac] / (Wm @ ctx["J0"]) - 1.0
        dp = p1[ac] - Wm @ ctx["p0"]
        xn = ops.X + res["u"]
        mv = np.linalg.norm(xn[ids] - ctx["x0"][ids], axis=1)
        dv = np.linalg.norm(res["v"][ids] - ctx["v0"][ids], axis=1)
        R, Z = ops.cell_R, ops.cell_Z
        kj, kp = int(np.argmax(np.abs(dJ))), int(np.argmax(np.abs(dp)))
        xg = xn[self.node]
        zz = []
        for j in (0, 1, 2):
            r = xg[:, j, 0]
            d2 = np.abs(r[2:] - 2 * r[1:-1] + r[:-2])
            jl, jr = max(j - 1, 0), min(j, A.shape[1] - 1)
            d2 = np.where(A[:-1, jl] & A[1:, jl] & A[:-1, jr] & A[1:, jr], d2, 0.0)
            i = int(np.argmax(d2))
            zz.append(f"{d2[i]*1e9:.1f}nm@row{i + 1}")
        dead0 = np.flatnonzero(~A[:, 0])
        floor = int(dead0.max()) + 1 if len(dead0) else 0
        log.write(f"RZ t={ctx['t']*1e9:.4f} n={len(ids)} move_max={mv.max()*1e9:.2f}nm dv_max={dv.max():.1f}m/s "
                  f"dKE/KE={res['dKE']/res['KE0']:.2e} dJ_max={dJ[kj]:.3e}@R{R[ac[kj]]*1e6:.2f},Z{Z[ac[kj]]*1e6:.2f} "
                  f"dJ_rms={np.sqrt(np.mean(dJ**2)):.2e} dp_max={dp[kp]/1e9:.3f}GPa@R{R[ac[kp]]*1e6:.2f},Z{Z[ac[kp]]*1e6:.2f} "
                  f"dp_rms={np.sqrt(np.mean(dp**2))/1e9:.3f}GPa floor_row={floor} zigzag={'/'.join(zz)} "
                  f"q_after={res['q_min_after']:.3f} consistency={self.consistency}\n")
        log.flush()
        if a.dump_after is not None and ctx["t"] > a.dump_after * 1e-9:
            rows = np.arange(max(floor - 2, 0), min(floor + 8, self.n_rows))
            nd, cl = self.node[rows][:, :5], self.cell[rows[:-1]][:, :4]
            ctx["dumps"].append(dict(t=ctx["t"], floor=floor, x0=ctx["x0"][nd], xn=xn[nd], v0=ctx["v0"][nd],
                                     vn=res["v"][nd], X0=ctx["X0"][nd], Xn=ops.X[nd], J0=ctx["J0"][cl], J1=J1[cl],
                                     p0=ctx["p0"][cl], p1=p1[cl]))
            np.save(a.log + ".dumps.npy", ctx["dumps"], allow_pickle=True)

    def prog(t, t_end, text):
        ctx["t"] = t
        log.write(f"T {t*1e9:.4f} {text}\n")

    crz.WallRezone.apply, crz.material_consistency = apply, mc
    sc = load_scene("scenes/channel.toml", [f"channel.t_end={a.t_end_ns} ns", "channel.field_times=[]", *a.set])
    t0 = time.time()
    try:
        res, _ = run_scene(sc, settings_over=over, progress=prog)
        out = {"t_end_ns": float(res.t[-1] * 1e9), "balance": res.energy["balance_error"],
               "mechanical": res.energy.get("mechanical_error"), "n_rezone": (res.info.get("rezone") or {}).get("n_rezone"),
               "wall_s": time.time() - t0, "profile": profile_numbers(res),
               "crater_depth_m": (res.info.get("erosion") or {}).get("crater_depth_m")}
    except Exception as e:                                     # the run's stop (inverted element) is the result
        out = {"error": str(e), "wall_s": time.time() - t0}
    log.write("END " + json.dumps(out) + "\n")
    log.close()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
