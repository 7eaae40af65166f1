r"""Accuracy-vs-cost study of the depth-slice model and the resolution presets derived from it.

``accuracy_study(scene, out_dir, comm=None)`` runs the depth slice of
:mod:`continuum.solid.slice` for one depth and one pulse of the scene at a ladder of resolution /
time-step settings (``continuum.solid.problem.SolverSettings``), and writes

* ``accuracy_cost.csv`` — one row per setting: the resolution knobs (elements per initial
  cavity radius at the wall ``n_wall``, geometric grading, largest element ``h_max``, Courant
  number ``cfl``), the cost (elements, steps, wall time, and CPU time of the process, which is
  the fairer cost on a shared machine) and ``r_max``, ``r_final`` with their
  relative errors against the reference value;
* ``accuracy_cost.png`` — log-log error vs wall time, with the 2 % and 0.5 % lines;
* ``presets.json`` — the proposed presets ``fast``/``standard``/``converged``.

Method. The ladder refines every length of the mesh by a factor 2 per level (n_wall × 2,
h_max / 2, (grading − 1) / 2, so the element count doubles) at fixed Courant number, so the
CFL step also halves: one "resolution" number h ∝ 1/n_wall controls both space and time error.
With the three finest levels r(h), r(h/2), r(h/4) the observed order is

    p = log2( |r(h) − r(h/2)| / |r(h/2) − r(h/4)| )

and, when 1 ≤ p ≤ 4 (asymptotic range of a first/second-order scheme), the Richardson extrapolation
r_∞ = r(h/4) + (r(h/4) − r(h/2)) / (2^p − 1) is the reference; otherwise the finest run is the
reference (and is then excluded from the preset choice, its error being zero by construction).
Extra settings: a smaller Courant number at one level (separates the time-step error) and the
presets currently defined by the slice stage (``coupling.stages.slice.PRESETS``), whose errors
are thus measured directly.

Cost = CPU time of the run when recorded (the machine is shared, so wall time measures the
load of others as much as the run), else wall time; both are in the CSV.
Presets: ``fast`` = cheapest setting with r_final error ≤ 10 %, ``standard`` = cheapest with
≤ 2 %, ``converged`` = cheapest with ≤ 0.5 % (errors against the reference, r_final only as the
issue specifies; the r_max error is reported next to it). A preset that no run meets is
reported as ``null`` with the reason — never filled in by hand.

The runs of the ladder are distributed over the ranks of ``comm`` (round robin); wall times are
per run. Nothing here is tuned to the paper: the study only measures numerical error.
"""
from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from coupling.registry import register_study
from coupling.studies.convergence import observed_order

# level 0 of the ladder and its refinement rule (every length / 2 per level)
BASE = {"n_wall": 2.0, "grading": 1.24, "h_max": 4.0e-6, "cfl": 0.5}
LEVELS = (0, 1, 2, 3, 4, 5)
HALF_LEVELS = (1.5, 2.5, 3.5)
THRESHOLDS = {"fast": 0.10, "standard": 0.02, "converged": 0.005}
CSV_HEADER = ["label", "level", "n_wall", "grading", "h_max_um", "cfl", "n_elements", "n_steps",
              "wall_s", "cpu_s", "r_max_um", "r_final_um", "err_r_max", "err_r_final", "reference"]


def ladder(levels=LEVELS, base=BASE, extra_cfl: float | None = 0.25,
           half_levels=HALF_LEVELS) -> list[dict]:
    """Settings of the refinement ladder (+ one smaller-CFL run at the second-finest level, + the
    half levels).

    The default ladder L0..L5 (n_wall 2..64) plus L4 at CFL 0.25 and L1.5..L3.5 (n_wall 5.7..22.6);
    L2 (n_wall 8, grading 1.06, h_max 1 um, CFL 0.5) is the slice model's default resolution.
    """
    def rung(k, level):
        f = 2.0 ** k
        return {"label": f"L{k:g}", "level": level, "n_wall": base["n_wall"] * f,
                "grading": 1.0 + (base["grading"] - 1.0) / f, "h_max": base["h_max"] / f,
                "cfl": base["cfl"]}

    out = [rung(k, k) for k in levels]
    if extra_cfl is not None and len(levels) >= 2:
        s = dict(out[-2])
        s.update(label=f"L{s['level']}-cfl{extra_cfl:g}", cfl=extra_cfl)
        out.append(s)
    # half levels between the ladder's rungs: more cost points for the preset choice; level None
    # keeps them out of the observed-order fit, which needs the factor-2 sequence
    out += [rung(k, None) for k in half_levels]
    return out


def stage_presets() -> dict:
    """The resolution presets currently defined by the slice stage."""
    from coupling.stages.slice import PRESETS
    return {k: dict(v) for k, v in PRESETS.items()}


def preset_settings(h_max: float | None = None) -> list[dict]:
    """The stage's presets as extra study settings, so that their error is measured directly."""
    from continuum.solid.problem import SolverSettings
    h_def = {f.name: f.default for f in dataclasses.fields(SolverSettings)}
    out = []
    for name, p in stage_presets().items():
        s = {"label": f"preset-{name}", "level": None, "n_wall": float(p.get("n_wall", h_def["n_wall"])),
             "grading": float(p.get("grading", h_def["grading"])),
             "h_max": float(p.get("h_max", h_max if h_max is not None else h_def["h_max"])),
             "cfl": float(p.get("cfl", h_def["cfl"]))}
        out.append(s)
    return out


def base_problem(scene, depth: float | None = None, pulse_index: int | None = None):
    """The slice problem of one depth (default: the scene's first slice depth) and pulse (default:
    the most energetic), built with the slice stage's own scene -> problem mapping."""
    from continuum.materials import load_material
    from coupling.stages import slice as st
    if pulse_index is None:
        pulse_index = int(np.argmax(scene.beam.pulse_energies))
    if depth is None:
        depth = float(scene.slice.depths[0])
    mat = load_material(scene.material.name)
    beam = st._beams(scene, mat)[pulse_index]
    slow, _ = st.slow_stage(scene, mat, None)
    return st._problem(scene, beam, depth, mat, st._piston(scene, mat, None), slow=slow)


def _run_one(problem, s: dict, comm) -> dict:
    from continuum.solid.problem import SolverSettings
    from continuum.solid.slice import run_slice
    settings = SolverSettings(n_wall=s["n_wall"], grading=s["grading"], h_max=s["h_max"], cfl=s["cfl"])
    t0, c0 = time.perf_counter(), time.process_time()
    res = run_slice(problem, settings, comm)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    info = getattr(res, "info", {}) or {}
    print(f"[accuracy] {s['label']}: n_wall={s['n_wall']:g} cfl={s['cfl']:g} r_max={res.r_max * 1e6:.5f} um "
          f"r_final={res.r_final * 1e6:.5f} um steps={info.get('n_steps')} wall={wall:.1f} s cpu={cpu:.1f} s",
          flush=True)
    return dict(s, n_elements=int(info.get("n_elements", -1)), n_steps=int(info.get("n_steps", -1)),
                wall_s=wall, cpu_s=cpu, r_max=float(res.r_max), r_final=float(res.r_final),
                stopped=info.get("stopped"))


def extrapolate(r2: float, r3: float, p: float, ratio: float = 2.0) -> float:
    """Richardson extrapolation of the two finest values at observed order p."""
    return r3 + (r3 - r2) / (ratio ** p - 1.0)


def richardson(values: list[float], ratio: float = 2.0):
    """(reference, observed order p or None, kind) from three values at h, h/ratio, h/ratio²."""
    r1, r2, r3 = values
    d12, d23 = r1 - r2, r2 - r3
    if d23 == 0.0:
        return r3, None, "finest"
    p = observed_order([ratio * ratio, ratio, 1.0], values)
    if p is not None:
        if 1.0 - 1e-9 <= p <= 4.0:
            return extrapolate(r2, r3, p, ratio), p, "richardson"
        return r3, p, "finest"
    return r3, None, "finest"


def _cost(r: dict) -> float:
    """CPU seconds of the run when recorded (fair on a shared machine), else wall seconds."""
    c = r.get("cpu_s")
    return c if c is not None and math.isfinite(c) else r["wall_s"]


def analyse(rows: list[dict]) -> dict:
    """Errors against the reference and the preset choice (pure function of the run table)."""
    lad = sorted((r for r in rows if r.get("level") is not None and r["label"] == f"L{r['level']}"),
                 key=lambda r: r["level"])
    out = {"reference": {}, "order": {}}
    for q in ("r_max", "r_final"):
        ref, p, kind = richardson([r[q] for r in lad[-3:]]) if len(lad) >= 3 else (lad[-1][q], None, "finest")
        out["reference"][q] = {"value_um": ref * 1e6, "kind": kind}
        if kind == "finest" and p is not None and p > 0.0:
            # monotone but below first order: the finest run is the reference the presets use, and
            # the extrapolation at the observed order says how much that understates the error
            r2, r3 = lad[-2][q], lad[-1][q]
            ext = extrapolate(r2, r3, p)
            out["reference"][q].update(extrapolated_at_observed_order_um=ext * 1e6,
                                       finest_error_vs_extrapolated=abs(r3 - ext) / abs(ext))
        out["order"][q] = p
        for r in rows:
            r[f"err_{q}"] = abs(r[q] - ref) / abs(ref)
    finest = lad[-1]["label"]
    presets = {}
    for name, tol in THRESHOLDS.items():
        cands = [r for r in rows if r["err_r_final"] <= tol
                 and not (out["reference"]["r_final"]["kind"] == "finest" and r["label"] == finest)]
        if not cands:
            presets[name] = None
            presets[f"{name}_note"] = f"no run reached r_final error <= {tol:.1%}"
            continue
        best = min(cands, key=_cost)
        presets[name] = {k: best[k] for k in ("label", "n_wall", "grading", "h_max", "cfl")}
        presets[name].update(err_r_final=best["err_r_final"], err_r_max=best["err_r_max"],
                             wall_s=best["wall_s"], cpu_s=best.get("cpu_s"), threshold=tol)
    out["presets"] = presets
    return out


def _minor_label(x, _pos) -> str:
    """Label the 2x and 5x minor ticks of a log axis (short ranges have no major tick)."""
    if x <= 0:
        return ""
    lead = x / 10 ** math.floor(math.log10(x) + 1e-12)
    return f"{x:g}" if abs(lead - 2) < 1e-6 or abs(lead - 5) < 1e-6 else ""


def _plot(rows, ana, path: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter
    from coupling.io import atomic_save_figure
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.4))
    rows = [dict(r, cost=_cost(r)) for r in rows]
    use_cpu = all(r["cost"] != r["wall_s"] for r in rows)
    lad = [r for r in rows if r.get("level") is not None and r["label"] == f"L{r['level']}"]
    other = [r for r in rows if r not in lad]
    for q, m, c in (("r_final", "o", "C0"), ("r_max", "s", "C1")):
        for ax, xkey in ((axes[0], "cost"), (axes[1], "n_wall")):
            pts = [(r[xkey], 100 * r[f"err_{q}"]) for r in lad if r[f"err_{q}"] > 0]
            if pts:
                ax.loglog(*zip(*pts), m + "-", color=c, label=q.replace("_", " ") + " (ladder, CFL 0.5)")
            pts = [(r[xkey], 100 * r[f"err_{q}"]) for r in other if r[f"err_{q}"] > 0]
            if pts:
                ax.loglog(*zip(*pts), m, color=c, mfc="none", ms=9,
                          label=q.replace("_", " ") + " (stage presets, CFL variant)")
    for r in rows:
        if r["err_r_final"] > 0:
            axes[0].annotate(r["label"], (r["cost"], 100 * r["err_r_final"]),
                             textcoords="offset points", xytext=(4, 4), fontsize=7)
    for ax in axes:
        for tol, ls in ((2.0, "--"), (0.5, ":")):
            ax.axhline(tol, color="gray", ls=ls, lw=1, label=f"{tol:g} %")
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
            axis.set_minor_formatter(FuncFormatter(_minor_label))
        ax.grid(True, which="both", alpha=0.3)
        ax.set_ylabel("relative error vs reference [%]")
    axes[0].set_xlabel("CPU time per run [s] (wall time in the CSV; shared machine)" if use_cpu
                       else "wall time per run [s]")
    axes[1].set_xlabel("elements per initial cavity radius n_wall (ladder: all lengths and dt ∝ 1/n_wall)")
    ref = ana["reference"]
    order = ana["order"]
    fmt = lambda p: "n/a" if p is None else f"{p:.2f}"
    fig.suptitle(f"depth-slice accuracy vs cost, z = {ana.get('depth_um') or float('nan'):.0f} um: reference "
                 f"r_final = {ref['r_final']['value_um']:.4g} um ({ref['r_final']['kind']}, p = "
                 f"{fmt(order['r_final'])}), r_max = {ref['r_max']['value_um']:.4g} um "
                 f"({ref['r_max']['kind']}, p = {fmt(order['r_max'])})", fontsize=9)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    atomic_save_figure(fig, path)
    plt.close(fig)


def accuracy_study(scene, out_dir, comm=None, *, settings: list[dict] | None = None,
                   depth: float | None = None, pulse_index: int | None = None,
                   overrides: dict | None = None) -> dict:
    """Run the ladder, write accuracy_cost.csv/.png and presets.json into out_dir; return a summary.

    ``overrides``: ``SliceProblem`` fields replaced in the base problem of every run (e.g. a
    shorter ``t_relax`` for a quick check); resolution knobs come from ``settings``.
    """
    from mpi4py import MPI
    comm = MPI.COMM_WORLD if comm is None else comm
    rank, size = comm.Get_rank(), comm.Get_size()
    out_dir = Path(out_dir)
    settings = ladder() + preset_settings() if settings is None else settings
    code = _code_hashes()  # of the sources as they are when the runs start
    problem = base_problem(scene, depth=depth, pulse_index=pulse_index)
    if overrides:
        problem = dataclasses.replace(problem, **overrides)
    # warm-up (form compilation, numba kernels) so that the first setting is not charged for it
    from continuum.solid.problem import SolverSettings
    from continuum.solid.slice import run_slice
    run_slice(dataclasses.replace(problem, t_end=2e-11), SolverSettings(n_wall=2.0), MPI.COMM_SELF)
    mine = [_run_one(problem, s, MPI.COMM_SELF) for i, s in enumerate(settings) if i % size == rank]
    rows = [r for part in comm.allgather(mine) for r in part]
    rows.sort(key=lambda r: (r["level"] is None, r["level"] or 0, r["n_wall"], -r["cfl"]))
    ana = analyse(rows)
    ana["depth_um"] = problem.depth * 1e6
    ana["code_sha256"] = code
    summary = {"depth_m": problem.depth, "reference": ana["reference"], "observed_order": ana["order"],
               "presets": ana["presets"],
               "runs": [{k: r[k] for k in ("label", "n_wall", "cfl", "n_steps", "wall_s", "r_max",
                                           "r_final", "err_r_max", "err_r_final", "stopped")}
                        for r in rows]}
    if rank == 0:
        write_outputs(rows, ana, out_dir)
    return summary


def _code_hashes() -> dict:
    """Short content hashes of the modules whose numerics the study measured."""
    import hashlib
    import continuum
    here = Path(continuum.__file__).resolve().parent
    out = {}
    for name in ("solid/slice.py", "solid/_slice_kernel.py", "material.py", "_material_kernel.py",
                 "solid/piston.py", "solid/_piston_kernel.py", "solid/viscosity.py", "solid/problem.py",
                 "solid/energy.py"):
        out[name] = hashlib.sha256((here / name).read_bytes()).hexdigest()[:12]
    return out


def write_outputs(rows: list[dict], ana: dict, out_dir) -> None:
    """accuracy_cost.csv, presets.json and accuracy_cost.png of an analysed run table."""
    from coupling.io import atomic_write_csv, atomic_write_json
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    table = [[r["label"], "" if r["level"] is None else r["level"], f"{r['n_wall']:g}", f"{r['grading']:.5f}",
              f"{r['h_max'] * 1e6:.5g}", f"{r['cfl']:g}", r.get("n_elements", -1), r.get("n_steps", -1),
              f"{r['wall_s']:.3f}", f"{r.get('cpu_s', float('nan')):.3f}",
              f"{r['r_max'] * 1e6:.6f}", f"{r['r_final'] * 1e6:.6f}",
              f"{r['err_r_max']:.3e}", f"{r['err_r_final']:.3e}", ana["reference"]["r_final"]["kind"]]
             for r in rows]
    atomic_write_csv(out_dir / "accuracy_cost.csv", CSV_HEADER, table)
    atomic_write_json(out_dir / "presets.json", {"presets": ana["presets"], "reference": ana["reference"],
                                                 "observed_order": ana["order"],
                                                 "depth_um": ana.get("depth_um"),
                                                 "thresholds_r_final": THRESHOLDS,
                                                 "code_sha256": ana.get("code_sha256")})
    _plot(rows, ana, out_dir / "accuracy_cost.png")


def rows_from_csv(path) -> list[dict]:
    """Run table back from an accuracy_cost.csv (to re-analyse without re-running)."""
    import csv
    rows = []
    with open(path) as fh:
        for r in csv.DictReader(fh):
            rows.append({"label": r["label"], "level": int(r["level"]) if r["level"] else None,
                         "n_wall": float(r["n_wall"]), "grading": float(r["grading"]),
                         "h_max": float(r["h_max_um"]) * 1e-6, "cfl": float(r["cfl"]),
                         "n_elements": int(r["n_elements"]), "n_steps": int(r["n_steps"]),
                         "wall_s": float(r["wall_s"]), "cpu_s": float(r.get("cpu_s") or "nan"),
                         "r_max": float(r["r_max_um"]) * 1e-6,
                         "r_final": float(r["r_final_um"]) * 1e-6})
    return rows


register_study("accuracy", "slice", accuracy_study)

# the committed result of the last study; the slice stage reads its presets.json
RESULTS_DIR = Path(__file__).resolve().parents[1] / "data" / "slice_accuracy"


def proposed_presets() -> dict:
    """The presets proposed by the last committed study (coupling/data/slice_accuracy/presets.json)."""
    return json.loads((RESULTS_DIR / "presets.json").read_text())["presets"]


def reanalyse(csv_path, out_dir, depth_um: float | None = None) -> dict:
    """Re-run the analysis (reference, errors, presets, plot) on a saved accuracy_cost.csv."""
    rows = rows_from_csv(csv_path)
    ana = analyse(rows)
    ana["depth_um"] = depth_um
    old = Path(csv_path).parent / "presets.json"
    if old.is_file():  # keep the record of which code produced the runs
        ana["code_sha256"] = json.loads(old.read_text()).get("code_sha256")
    write_outputs(rows, ana, out_dir)
    return ana


if __name__ == "__main__":
    # python -m coupling.studies.slice_accuracy SCENE OUT_DIR            (run the study)
    # python -m coupling.studies.slice_accuracy --reanalyse CSV OUT_DIR DEPTH_UM
    import sys
    if sys.argv[1] == "--reanalyse":
        res = reanalyse(sys.argv[2], sys.argv[3], float(sys.argv[4]))
        print(json.dumps({k: res[k] for k in ("reference", "order", "presets")}, indent=1))
    else:
        from coupling.scene import load_scene
        res = accuracy_study(load_scene(sys.argv[1]), sys.argv[2])
        print(json.dumps({k: res[k] for k in ("reference", "observed_order", "presets")}, indent=1))
