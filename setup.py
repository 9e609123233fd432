# `pip install .` (docs/python.md): the module built by the project's own CMake build, in build-pip/
# (the library and the module only), and installed as kinrepair.*.so. Debian 12: in a virtual
# environment with the system's packages (python3 -m venv --system-site-packages), where pip builds
# with Debian's setuptools and wheel and needs nothing from PyPI; pip refuses Debian's own Python.
import pathlib
import re
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

root = pathlib.Path(__file__).resolve().parent
version = re.search(r"project\(kinrepair VERSION ([0-9.]+)", (root / "CMakeLists.txt").read_text()).group(1)


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build = root / "build-pip"
        subprocess.run(["cmake", "-S", str(root), "-B", str(build), "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
                        "-DKINREPAIR_BUILD_TESTS=OFF", "-DKINREPAIR_BUILD_BENCH=OFF", "-DKINREPAIR_INSTALL=OFF",
                        f"-DPython3_EXECUTABLE={sys.executable}"], check=True)
        # Parallel jobs: CMAKE_BUILD_PARALLEL_LEVEL, as for any cmake --build.
        subprocess.run(["cmake", "--build", str(build), "--target", "kinrepair_python"], check=True)
        built = next((build / "python").glob("kinrepair*.so"))
        out = pathlib.Path(self.get_ext_fullpath(ext.name))
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(built, out)
        # The type stubs beside the module (PEP 561: a .pyi next to a single-file module).
        shutil.copyfile(root / "python" / "kinrepair.pyi", out.parent / "kinrepair.pyi")


setup(
    name="kinrepair",
    version=version,
    description="Repairs optical motion-capture marker data (C3D, TRC)",
    python_requires=">=3.8",
    install_requires=["numpy"],
    ext_modules=[Extension("kinrepair", sources=[])],
    cmdclass={"build_ext": CMakeBuild},
)
