"""What a stage sees (``StageContext``) and the content-hash cache it writes into.

* ``code_hash()`` — SHA-256 of the source and data files of the xcav packages: the code version
  in every cache key (a stage's, a sweep item's, a study's resumable sweep);
* ``versions()``, ``git_revision()`` — what a result was computed with (summary, report);
* ``cache_root()`` — ``XCAV_CACHE_DIR``, default ``~/.cache/xcav``;
* ``StageContext`` — scene, communicator, inputs, writers into the stage's own folder,
  ``progress`` (rate-limited status lines with an ETA on rank 0, on a terminal or not) and
  ``memo`` (one item of a sweep cached so that finished items survive a failure; each item file
  carries the hash of its value, and a damaged one is named, recomputed and replaced).

Under MPI ``ctx.comm`` is a ``coupling.collective.GuardedComm``: ``progress`` and ``memo`` are
checkpoints at which a rank learns that another rank failed (and leaves the stage).

Stage modules import this module, never ``coupling.planner`` (which plans and runs them: the
planner imports the scene, and the scene loads the stage modules).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from functools import lru_cache
from pathlib import Path
from typing import Callable

from coupling.io import atomic_save_figure, atomic_write_csv, atomic_write_json, dumps_json

PACKAGE_ROOT = Path(__file__).resolve().parent.parent
CODE_PACKAGES = ("xcav", "coupling", "continuum", "atomistic", "meshes")


@lru_cache(maxsize=1)
def code_hash() -> str:
    """SHA-256 of the source and data files of the xcav packages (the code version)."""
    h = hashlib.sha256()
    for pkg in CODE_PACKAGES:
        root = PACKAGE_ROOT / pkg
        for p in sorted(root.rglob("*")):
            if p.is_file() and p.suffix in (".py", ".toml", ".json", ".geo", ".csv", ".table") \
                    and "__pycache__" not in p.parts:
                h.update(str(p.relative_to(PACKAGE_ROOT)).encode())
                h.update(p.read_bytes())
    return h.hexdigest()


def versions() -> dict:
    """Versions of Python and of the packages a result depends on."""
    import platform
    from importlib.metadata import PackageNotFoundError, version
    out = {"python": platform.python_version()}
    for dist in ("xcav", "fenics-dolfinx", "dolfinx-solver-real", "petsc4py", "mpi4py", "lammps", "gmsh",
                 "numpy", "numba", "xraydb"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            pass
    return out


def git_revision() -> dict:
    """The git revision of the source tree (and whether tracked files differ from it)."""
    import subprocess
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=PACKAGE_ROOT, capture_output=True,
                             text=True, timeout=5)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=PACKAGE_ROOT,
                               capture_output=True, text=True, timeout=5)
        if rev.returncode == 0:
            return {"revision": rev.stdout.strip(), "dirty": bool(dirty.stdout.strip())}
    except (OSError, subprocess.SubprocessError):
        pass
    return {"revision": None, "dirty": None}


def cache_root() -> Path:
    env = os.environ.get("XCAV_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "xcav"


ITEM_FORMAT = 1
TTY_EVERY_S = 0.2          # a terminal line is redrawn at most this often
LINE_EVERY_S = 15.0        # plain lines (batch job, tee, a log file): at most one per this


def _value_hash(value) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True, allow_nan=True).encode()).hexdigest()


def read_item(path: Path, key: str):
    """``(value, None)`` of a memo item file, or ``(None, why)`` if it is damaged or not this item."""
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        return None, "not UTF-8 text"
    except json.JSONDecodeError as exc:
        return None, f"not valid JSON ({exc.msg} at line {exc.lineno})"
    except OSError as exc:
        return None, f"unreadable ({exc.strerror or exc})"
    if not isinstance(obj, dict) or obj.get("format") != ITEM_FORMAT or "value" not in obj:
        return None, "not an xcav cache item"
    if obj.get("key") != key:
        return None, "holds another item"
    if obj.get("sha256") != _value_hash(obj["value"]):
        return None, "its content differs from its recorded hash"
    return obj["value"], None


def _eta(seconds: float) -> str:
    if not math.isfinite(seconds) or seconds < 0:
        return "?"
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m" if h else (f"{m}m{s:02d}s" if m else f"{s}s")


class StageContext:
    """What a stage sees: scene, communicator, inputs, and writers into its own folder."""

    def __init__(self, scene, comm, workdir: Path, inputs: dict, input_dirs: dict, key: str,
                 progress_enabled: bool, log: Callable | None = None, stage: str = ""):
        self.scene = scene
        self.comm = comm
        self.workdir = workdir
        self.inputs = inputs
        self._input_dirs = input_dirs
        self.key = key
        self.stage = stage
        self._progress = progress_enabled and comm.rank == 0
        self._tty = sys.stderr.isatty()
        self._last_progress = 0.0
        self._t0 = time.monotonic()
        self._log = log

    def note(self, msg: str) -> None:
        """One line for the user from whichever rank found it (e.g. a damaged cache item)."""
        (self._log or print)(f"xcav: {msg}")

    def checkpoint(self) -> None:
        """Between work items: leave the stage if another MPI rank failed (coupling.collective)."""
        guard = getattr(self.comm, "_xcav_guard", None)
        if guard is not None:
            guard.checkpoint(f"checkpoint in stage {self.stage}")

    @property
    def is_root(self) -> bool:
        return self.comm.rank == 0

    def input_dir(self, output: str) -> Path:
        return self._input_dirs[output]

    def path(self, name: str) -> Path:
        p = self.workdir / name
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    # the writers write on rank 0 (every rank holds the same data), or with ``any_rank`` on the
    # calling rank (an item only that rank computed)
    def write_csv(self, name, header, rows, fmt="%.10g", any_rank: bool = False):
        if self.is_root or any_rank:
            atomic_write_csv(self.path(name), header, rows, fmt)
        return self.workdir / name

    def write_json(self, name, obj, any_rank: bool = False):
        if self.is_root or any_rank:
            atomic_write_json(self.path(name), obj)
        return self.workdir / name

    def save_figure(self, fig, name, dpi=130, any_rank: bool = False):
        if self.is_root or any_rank:
            atomic_save_figure(fig, self.path(name), dpi=dpi)
        import matplotlib.pyplot as plt
        plt.close(fig)
        return self.workdir / name

    def progress(self, i: int, n: int, msg: str = "") -> None:
        """Status with an ETA on rank 0: a redrawn line on a terminal (stderr), otherwise plain
        lines at most every LINE_EVERY_S on stdout, with the stage lines (batch jobs, ``tee``;
        stderr keeps only the one-line errors). Also a checkpoint (see ``checkpoint``)."""
        self.checkpoint()
        if not self._progress:
            return
        now = time.monotonic()
        every = TTY_EVERY_S if self._tty else LINE_EVERY_S
        if 0 < i < n and now - self._last_progress < every:
            return
        self._last_progress = now
        el = now - self._t0
        eta = f", ETA {_eta(el / i * (n - i))}" if 0 < i < n else ""
        line = f"  [{i}/{n}] {msg[:60]} ({_eta(el)} elapsed{eta})" if i < n else \
            f"  [{n}/{n}] {msg[:60]} (done in {_eta(el)})"
        if self._tty:
            sys.stderr.write(f"\r{line:<100}" + ("\n" if i >= n else ""))
            sys.stderr.flush()
        else:
            sys.stdout.write(line + "\n")
            sys.stdout.flush()

    def memo(self, name: str, params: dict, fn: Callable[[], dict]) -> dict:
        """Cache one item of a sweep (e.g. one depth) so finished items survive a failure.

        The key is (code version, stage name, ``name``, ``params``); the value is the JSON dict
        ``fn()`` returns. Collective-safe: call it on the ranks that compute the item.
        """
        self.checkpoint()
        key = hashlib.sha256(json.dumps({"code": code_hash(), "item": name, "params": params},
                                        sort_keys=True, default=str).encode()).hexdigest()
        p = cache_root() / "items" / f"{name}-{key[:24]}.json"
        if p.exists() and not getattr(self, "no_cache", False):
            value, why = read_item(p, key)
            if why is None:
                return value
            self.note(f"cache item {p} is damaged ({why}); recomputing it")
        val = json.loads(dumps_json(fn()))
        atomic_write_json(p, {"format": ITEM_FORMAT, "item": name, "key": key, "sha256": _value_hash(val),
                              "value": val})
        return val
