"""Plans and runs: which stages a scene needs, in which order, cached by content hash.

A *stage* is a function ``f(ctx) -> dict`` that produces named outputs from the resolved
scene and the outputs of other stages. A scene names the outputs it wants; ``make_plan``
walks the ``needs`` graph back from them and orders the smallest set of stages that yields
them (topological order); ``check_plan`` also runs the scene checks of every planned stage
(``coupling.registry.register_validator``), so bad input is refused before any stage runs.
``run_plan`` executes it:

* each stage's cache key is a SHA-256 over (stage name, the scene tables it declared, the
  keys of its inputs, the source of the xcav packages); a finished stage with the same key is
  taken from the cache (``XCAV_CACHE_DIR``, default ``~/.cache/xcav``) unless ``no_cache``,
  after every file of the entry was checked against the hash it recorded; a damaged entry is
  named in one line, recomputed and replaced (``coupling.cache``); ``--no-cache`` replaces the
  entry it recomputed;
* a stage runs in a temporary folder (locked while it runs) that is renamed into the cache only
  when the stage returned, so the cache never holds a half-written stage; its files are then
  copied (atomically) into the run folder;
* the run folder is checked, claimed and locked first (``coupling.runfolder``): a second run
  into it is refused; ``summary.json`` is written first with status "running" and last with
  "ok", "failed" or "interrupted", listing every file of the run with its hash; files the run
  did not write are moved into ``DIR/.stale-<time>/``;
* a stage result may carry ``validity``: one-line statements of what the result is known to
  miss (``coupling.validity``); they go into ``summary.json`` under ``validity``.

Under MPI every rank runs the plan (stages share ``ctx.comm``); rank 0 does the file work and
every step's outcome is shared (``coupling.collective``): a failure on one rank ends every rank,
with the same verdict, within a few seconds.
The stage, table and study registries are ``coupling.registry``; what a stage sees, the code
hash and the cache root are ``coupling.context``.
"""
from __future__ import annotations

import hashlib
import json
import os
import platform
import shutil
import socket
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from coupling import cache, registry
from coupling.context import StageContext, cache_root, code_hash, git_revision, versions
from coupling.errors import RunError, SceneError
from coupling.io import atomic_copy, atomic_write_bytes, atomic_write_json, dumps_json
from coupling.registry import Stage
from coupling.runfolder import RunFolder, check_folder
from coupling.scene import scene_to_dict, scene_to_toml

if TYPE_CHECKING:
    from coupling.collective import Outcome


# --------------------------------------------------------------------------- planning
def get_study(kind: str, model: str) -> Callable:
    """The registered study ``(kind, model)``, after loading the study modules."""
    import coupling.studies  # noqa: F401  (registers every study)
    return registry.study(kind, model)


def make_plan(scene) -> list[Stage]:
    """The smallest ordered list of stages that yields ``scene.run.outputs``."""
    import coupling.stages  # noqa: F401  (a scene comes from scene_model(), which loaded them)
    wanted = list(scene.run.outputs)
    required: set[str] = set()

    def need(output, chain=()):
        if output in chain:
            raise RuntimeError(f"cycle in stage graph: {' -> '.join(chain + (output,))}")
        if output not in registry._PRODUCER:
            raise SceneError("run.outputs", output, f"no stage produces it; allowed: {sorted(registry._PRODUCER)}")
        sname = registry._PRODUCER[output]
        if sname in required:
            return
        required.add(sname)
        for dep, req in registry._STAGES[sname].needs_for(scene):
            if req:
                need(dep, chain + (output,))

    for o in wanted:
        need(o)
    # order: depth-first topological over all planned stages (optional edges count when both planned)
    order: list[str] = []
    seen: set[str] = set()

    def visit(sname):
        if sname in seen:
            return
        seen.add(sname)
        for dep, _req in registry._STAGES[sname].needs_for(scene):
            prod = registry._PRODUCER.get(dep)
            if prod in required:
                visit(prod)
        order.append(sname)

    for o in wanted:
        visit(registry._PRODUCER[o])
    return [registry._STAGES[s] for s in order]


def check_plan(scene) -> list[Stage]:
    """The plan, after the scene checks of every planned stage (each check once)."""
    plan = make_plan(scene)
    planned = {o for st in plan for o in st.produces}
    done: list = []
    for st in plan:
        for fn in registry.validators(st.name):
            if fn not in done:
                done.append(fn)
                fn(scene, planned)
    return plan


def stage_key(st: Stage, scene, input_keys: dict[str, str]) -> str:
    sd = scene_to_dict(scene)
    payload = {
        "stage": st.name,
        "sections": {s: sd.get(s) for s in st.sections},
        "inputs": input_keys,
        "code": code_hash(),
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


# --------------------------------------------------------------------------- running
@dataclass
class StageRecord:
    name: str
    status: str = "pending"
    cached: bool = False
    wall_s: float = 0.0
    key: str = ""
    results: dict = field(default_factory=dict)
    error: str | None = None


class _Run:
    """The file side of one run, on rank 0: run folder, cache, summary (see the module docstring)."""

    def __init__(self, scene, out_dir: Path, plan, comm, log):
        self.scene, self.out_dir, self.plan, self.log = scene, Path(out_dir), plan, log
        self.folder = RunFolder(self.out_dir)
        self.croot = cache_root()
        self.t_start = time.time()
        self.work: Path | None = None
        self.work_lock: int | None = None
        self.summary = {
            "status": "running",
            "title": scene.run.title,
            "outputs": list(scene.run.outputs),
            "plan": [s.name for s in plan],
            "stages": {},
            "results": {},
            "validity": {},
            "files": {},
            "scene": scene_to_dict(scene),
            "versions": versions(),
            "git": git_revision(),
            "host": {"name": socket.gethostname(), "platform": platform.platform(), "cores": os.cpu_count(),
                     "mpi_ranks": comm.size},
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }

    # -- start
    def open(self):
        check_folder(self.out_dir, "-o")
        check_folder(self.croot, "XCAV_CACHE_DIR", "cache folder")
        self.folder.claim()
        self.folder.lock()
        n = cache.clean_orphans(self.croot)
        if n:
            self.log(f"xcav: removed {n} temporary cache file(s) that interrupted runs left in {self.croot}")
        shutil.rmtree(self.out_dir / "errors", ignore_errors=True)
        atomic_write_json(self.out_dir / "summary.json", self.summary)
        self._write_own("scene.resolved.toml", scene_to_toml(self.scene).encode())

    def _write_own(self, rel: str, data: bytes, stage: str | None = None):
        atomic_write_bytes(self.out_dir / rel, data)
        self.folder.record(rel, hashlib.sha256(data).hexdigest(), len(data), stage)

    # -- per stage
    def entry(self, st: Stage, key: str) -> Path:
        return self.croot / "stages" / f"{st.name}-{key[:24]}"

    def lookup(self, st: Stage, key: str, no_cache: bool):
        """("hit", results) of a verified entry, or ("run", temp folder) to run the stage in."""
        final = self.entry(st, key)
        self.replace = no_cache
        if not no_cache and final.exists():
            try:
                results, _files = cache.verify(final, key)
                return "hit", results
            except cache.Damaged as why:
                self.log(f"xcav: cache entry {final} is damaged ({why}); recomputing stage {st.name}")
                self.replace = True
        self.work, self.work_lock = cache.new_workdir(self.croot / "stages", st.name)
        return "run", str(self.work)

    def drop_work(self):
        if self.work is not None:
            cache.discard(self.work)
            cache.release(self.work_lock)
            self.work, self.work_lock = None, None

    def commit(self, st: Stage, key: str, res: dict):
        cache.write_result(self.work, st.name, key, res)
        cache.install(self.work, self.entry(st, key), replace=self.replace)
        cache.release(self.work_lock)
        self.work, self.work_lock = None, None

    def publish(self, st: Stage, key: str):
        """Copy the entry's files (the verified manifest only) into the run folder."""
        final = self.entry(st, key)
        _results, files = cache.verify(final, key)
        for rel, meta in files.items():
            atomic_copy(final / rel, self.out_dir / rel)
            self.folder.record(rel, meta["sha256"], meta["bytes"], st.name)

    def error_record(self, stage: str, error: str, detail):
        rec = {"stage": stage, "error": error, "traceback": detail if isinstance(detail, str) else None}
        self._write_own(f"errors/{stage}.json", dumps_json(rec).encode(), stage)

    # -- end
    def finish(self, status: str, manifest: bool = True, **extra):
        """The last summary; ``manifest``: this rank holds the run's file list (rank 0), so the
        summary lists it and the files the run did not write are moved aside."""
        self.summary.update(extra)
        self.summary["status"] = status
        self.summary["wall_s"] = time.time() - self.t_start
        self.summary["finished"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        if manifest:
            self.summary["files"] = dict(sorted(self.folder.files.items()))
            moved, where = self.folder.sweep()
            if moved:
                self.log(f"xcav: moved {moved} file(s) this run did not write into {where}")
        atomic_write_json(self.out_dir / "summary.json", self.summary)

    def close(self):
        self.drop_work()
        self.folder.unlock()


def _worst(outcomes: list[Outcome]) -> Outcome:
    # an interrupt ends the run as interrupted; bad input (exit 2) before a failure (exit 1)
    order = {"interrupted": 0, "input": 1, "failed": 2}
    return sorted(outcomes, key=lambda o: (order[o.kind], o.rank))[0]


def run_plan(scene, out_dir: Path, *, no_cache: bool = False, comm=None, progress: bool | None = None,
             log=print) -> dict:
    """Execute the plan for ``scene`` into ``out_dir``; returns the summary dict.

    Raises ``RunError`` (after writing the failed summary) when a stage fails, the stage's
    ``InputError`` when it met bad input, ``KeyboardInterrupt`` (after writing the "interrupted"
    summary) on SIGINT / SIGTERM; every rank raises the same.
    """
    from coupling.collective import Guard, GuardedComm, PeerFailure, collective_imports, error_of, outcome_of
    if comm is None:
        from mpi4py import MPI
        comm = MPI.COMM_WORLD
    root = comm.rank == 0
    if progress is None:
        progress = True
    guard = Guard(comm)
    try:
        # on every rank (the checks read files: a file one rank cannot read fails them all)
        plan = guard.agree("scene checks", lambda: check_plan(scene))
    except BaseException:
        guard.close()
        raise
    run = _Run(scene, out_dir, plan, comm, log if root else (lambda *a, **k: None))
    state = {"stage": None, "work": None}

    def on_abort(o: Outcome):
        # this rank failed and another never came: record, say it, and let MPI_Abort end the job
        # (the ranks it kills release their locks; their temp folder is removed here)
        stage = state["stage"] or "?"
        try:
            if state["work"] is not None:
                cache.discard(state["work"])
            if o.kind == "failed":
                run.error_record(stage, o.error, o.detail)
            run.summary["stages"][stage] = {"name": stage, "status": "failed", "error": o.error}
            run.finish("interrupted" if o.kind == "interrupted" else "failed", manifest=root)
        except Exception:       # noqa: BLE001 - the line below must still be printed
            pass
        sys.stderr.write(f"xcav: stage {stage} failed on MPI rank {o.rank}: {o.error}"
                         f" (details in {run.out_dir / 'errors' / (stage + '.json')})\n")
    guard.on_abort = on_abort
    keys: dict[str, str] = {}
    results: dict[str, dict] = {}
    dirs: dict[str, Path] = {}
    try:
        guard.share("open", run.open if root else None)
        for st in plan:
            state["stage"] = st.name
            rec = StageRecord(st.name)
            inputs, input_dirs, input_keys = {}, {}, {}
            for dep, _req in st.needs_for(scene):
                if dep in results:
                    inputs[dep] = results[dep]
                    input_dirs[dep] = dirs[dep]
                    input_keys[dep] = keys[dep]
            key = stage_key(st, scene, input_keys)
            rec.key = key
            t0 = time.time()
            kind, value = guard.share(f"lookup {st.name}", (lambda: run.lookup(st, key, no_cache)) if root else None)
            if kind == "hit":
                res = value
                rec.cached = True
                run.log(f"stage {st.name}: cached ({run.entry(st, key).name})")
            else:
                run.log(f"stage {st.name}: running")
                collective_imports(comm)
                state["work"] = Path(value)
                ctx = StageContext(scene, GuardedComm.of(comm, guard), Path(value), inputs, input_dirs, key,
                                   progress, log=print, stage=st.name)
                ctx.no_cache = no_cache
                outcome, bad = None, None
                try:
                    res = st.func(ctx) or {}
                    res = json.loads(dumps_json(res))          # must be JSON-able
                except PeerFailure as pf:
                    bad = pf.outcomes
                except (Exception, KeyboardInterrupt) as exc:  # noqa: BLE001 - the verdict decides
                    outcome = outcome_of(exc, comm.rank, traceback.format_exc())
                if bad is None:
                    bad = guard.verdict(outcome)
                if bad:
                    o = _worst(bad)
                    rec.status = {"interrupted": "interrupted"}.get(o.kind, "failed")
                    rec.error = o.error
                    rec.wall_s = time.time() - t0
                    run.summary["stages"][st.name] = {k: v for k, v in rec.__dict__.items() if k != "results"}
                    if root:
                        run.drop_work()
                        if o.kind == "failed":
                            run.error_record(st.name, o.error, o.detail)
                        if o.kind == "interrupted":
                            run.finish("interrupted", interrupted_by=o.error)
                        else:
                            run.finish("failed")
                    exc = error_of(o)
                    if o.kind == "failed":
                        where = f" on MPI rank {o.rank}" if comm.size > 1 else ""
                        exc = RunError(f"stage {st.name} failed{where}: {o.error} "
                                       f"(details in {run.out_dir / 'errors' / (st.name + '.json')})")
                    exc.xcav_recorded = True
                    raise exc
                guard.share(f"commit {st.name}", (lambda: run.commit(st, key, res)) if root else None)
                state["work"] = None
            guard.share(f"publish {st.name}", (lambda: run.publish(st, key)) if root else None)
            rec.status = "ok"
            rec.wall_s = time.time() - t0
            rec.results = res
            results[st.name] = res
            for o in st.produces:
                results[o] = res
                keys[o] = key
                dirs[o] = run.entry(st, key)
            run.summary["stages"][st.name] = {k: v for k, v in rec.__dict__.items() if k != "results"}
            run.summary["results"][st.name] = res
            if res.get("validity"):
                run.summary["validity"][st.name] = list(res["validity"])
        state["stage"] = None
        guard.share("finish", (lambda: run.finish("ok")) if root else None)
    except KeyboardInterrupt as exc:
        if root and not getattr(exc, "xcav_recorded", False):
            run.drop_work()
            run.finish("interrupted", interrupted_by=str(exc) or "SIGINT")
        raise
    except Exception as exc:
        # a failure outside a stage (the run folder, the cache): the summary says failed, if it exists
        if root and not getattr(exc, "xcav_recorded", False) and (run.out_dir / "summary.json").exists() \
                and run.folder._fd is not None:
            run.drop_work()
            run.finish("failed", error=str(exc))
        raise
    finally:
        if root:
            run.close()
        guard.close()
    return run.summary
