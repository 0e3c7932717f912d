"""pip install --no-build-isolation .   (offline, with Debian's python3-pip, python3-setuptools
and python3-wheel): builds the Python module with the project's CMake (the target _sdfkit, in
the build folder SDFKIT_BUILD_DIR, default build/, configured if needed) and installs the package
sdfkit. The compiled module links Debian's OpenVDB, OpenMesh, TBB and tinygltf libraries."""
import glob
import os
import shutil
import subprocess

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

SRC = os.path.dirname(os.path.abspath(__file__))


def version():
    with open(os.path.join(SRC, "CMakeLists.txt"), encoding="utf-8") as f:
        for line in f:
            if line.strip().startswith("project(sdfkit"):
                return line.split("VERSION")[1].split()[0].strip(")")
    return "0"


class CMakeExtension(Extension):
    def __init__(self, name):
        super().__init__(name, sources=[])


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build = os.path.abspath(os.environ.get("SDFKIT_BUILD_DIR", os.path.join(SRC, "build")))
        if not os.path.exists(os.path.join(build, "build.ninja")):
            subprocess.check_call(["cmake", "-S", SRC, "-B", build, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release"])
        subprocess.check_call(["cmake", "--build", build, "--target", "_sdfkit", "-j", str(os.cpu_count() or 2)])
        built = glob.glob(os.path.join(build, "python", "sdfkit", "_sdfkit*.so"))
        if not built:
            raise RuntimeError(f"the build in {build} made no python/sdfkit/_sdfkit*.so")
        target = self.get_ext_fullpath(ext.name)
        os.makedirs(os.path.dirname(target), exist_ok=True)
        shutil.copyfile(built[0], target)


setup(
    name="sdfkit",
    version=version(),
    description="Signed distance functions: build, evaluate, mesh, render and check (Python module of sdfkit)",
    packages=["sdfkit"],
    package_dir={"": "python"},
    ext_modules=[CMakeExtension("sdfkit._sdfkit")],
    cmdclass={"build_ext": CMakeBuild},
    python_requires=">=3.9",
    zip_safe=False,
)
