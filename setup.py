"""Ships fmu_src/ (the C sources of the core and the FMUs, the vendored FMI headers, the CMake
files) inside the package as ntsmc/_fmu_src, so that an installed ntsmc builds its native parts
into a per-user cache (ntsmc.build). Everything else is configured in pyproject.toml."""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent


class BuildPyWithNativeSources(build_py):
    """build_py that also copies fmu_src/ to <build>/ntsmc/_fmu_src."""

    def run(self) -> None:
        super().run()
        src = HERE / "fmu_src"
        if not src.is_dir():  # building from an sdist that already holds the copy
            return
        dest = Path(self.build_lib) / "ntsmc" / "_fmu_src"
        if dest.exists():
            shutil.rmtree(dest)
        shutil.copytree(src, dest, ignore=shutil.ignore_patterns("__pycache__", ".*", "*.pyc"))


# setuptools' own build tree apart from the CMake tree that ntsmc.build keeps in build/
setup(cmdclass={"build_py": BuildPyWithNativeSources}, options={"build": {"build_base": "build/setuptools"}})
