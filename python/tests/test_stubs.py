# The type stubs (python/kinrepair.pyi): what the built module's signatures give (scripts/python-stubs.py
# --check), installed beside the module, and what mypy makes of code that uses them.
import os
import pathlib
import subprocess
import sys

import pytest

import kinrepair

ROOT = pathlib.Path(__file__).resolve().parents[2]
MODULE_DIR = pathlib.Path(kinrepair.__file__).parent


def test_the_stubs_are_what_the_module_gives():
    env = dict(os.environ, PYTHONPATH=str(MODULE_DIR))
    p = subprocess.run([sys.executable, str(ROOT / "scripts" / "python-stubs.py"), "--check"], env=env,
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    # The build puts them beside the module, where type checkers and editors look.
    assert (MODULE_DIR / "kinrepair.pyi").read_text() == (ROOT / "python" / "kinrepair.pyi").read_text()


GOOD = '''
import kinrepair
take = kinrepair.read("walk.c3d")
repaired, report = kinrepair.repair(take, template="cmu41", max_gap="0.5s", threads=2)[:2]
frames: int = repaired.num_frames
xyz = repaired.positions[:, 0] * 100.0
linear, fill_report = kinrepair.fill(take, "linear", max_gap=120)
subject, text = kinrepair.calibrate(take, template="cmu41")
motion = kinrepair.solve(take, subject=subject)
kinrepair.write_gltf(motion, "walk.glb", markers=take, name="walk")
take.rate = 120.0
try:
    kinrepair.read("cut.c3d")
except kinrepair.Error as e:
    where = (e.file, e.place, e.message)
'''

BAD = '''
import kinrepair
take = kinrepair.read(5)
kinrepair.fill(take, "linear", maxgap=3)
take.rate = "fast"
count: str = take.num_markers
kinrepair.repair(take, "cmu41")
'''


def mypy(tmp_path, name, code):
    pytest.importorskip("mypy", reason="mypy (python3-mypy) is not installed")
    f = tmp_path / name
    f.write_text(code)
    env = dict(os.environ, MYPYPATH=str(MODULE_DIR))
    return subprocess.run([sys.executable, "-m", "mypy", "--no-incremental", "--cache-dir", str(tmp_path / "cache"),
                           "--python-version", "3.11", str(f)], env=env, capture_output=True, text=True, cwd=tmp_path)


def test_mypy_accepts_code_that_uses_the_module_as_documented(tmp_path):
    p = mypy(tmp_path, "good.py", GOOD)
    assert p.returncode == 0, p.stdout + p.stderr


def test_mypy_finds_each_misuse(tmp_path):
    p = mypy(tmp_path, "bad.py", BAD)
    assert p.returncode == 1, p.stdout + p.stderr
    lines = {int(line.split(":")[1]) for line in p.stdout.splitlines() if ": error:" in line}
    # One error on each line after the import (the code's lines 3-7).
    assert lines == {3, 4, 5, 6, 7}, p.stdout
