"""Every shipped scene is valid as written: ``xcav validate`` and ``xcav run --dry-run`` accept it
(schema, unit strings, and every check of the stages it plans), so a user never meets a broken
example."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENES = sorted((ROOT / "scenes").glob("*.toml"))
XCAV = Path(sys.executable).with_name("xcav")


def test_there_are_scenes():
    names = {p.name for p in SCENES}
    assert {"default.toml", "paper.toml"} <= names


@pytest.mark.parametrize("scene", SCENES, ids=[p.stem for p in SCENES])
def test_scene_validates_and_plans(scene, tmp_path):
    env = dict(os.environ, XCAV_CACHE_DIR=str(tmp_path / "cache"))
    v = subprocess.run([str(XCAV), "validate", str(scene)], capture_output=True, text=True, env=env, timeout=300)
    assert v.returncode == 0, v.stderr
    assert '"run"' in v.stdout                  # the resolved scene, SI JSON
    d = subprocess.run([str(XCAV), "run", str(scene), "--dry-run", "-o", str(tmp_path / "out")],
                       capture_output=True, text=True, env=env, timeout=300)
    assert d.returncode == 0, d.stderr
    assert "Traceback" not in d.stderr
    assert not (tmp_path / "out" / "summary.json").exists()     # a dry run writes no result
