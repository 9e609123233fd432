# Shared fixtures of the module's tests: the real data (KINREPAIR_DATA_DIR) and the CLI (KINREPAIR_CLI),
# both set by the CTest test PythonSlow.Pytest (python/CMakeLists.txt).
import os
import pathlib
import subprocess

import pytest


@pytest.fixture(scope="session")
def data_dir():
    d = pathlib.Path(os.environ.get("KINREPAIR_DATA_DIR", pathlib.Path(__file__).parents[2] / ".." / "shared" / "data"))
    if not (d / "takes" / "cmu-01_01" / "01_01.c3d").is_file():
        pytest.skip(f"no real data in {d} (KINREPAIR_DATA_DIR)")
    return d


@pytest.fixture(scope="session")
def take_01_01(data_dir):
    return str(data_dir / "takes" / "cmu-01_01" / "01_01.c3d")


@pytest.fixture(scope="session")
def cli_path():
    path = os.environ.get("KINREPAIR_CLI")
    if not path or not os.path.isfile(path):
        pytest.skip("KINREPAIR_CLI does not name the kinrepair CLI")
    return path


@pytest.fixture(scope="session")
def cli(cli_path):
    path = cli_path

    def run(*args):
        subprocess.run([path, "-q", *map(str, args)], check=True)

    return run
