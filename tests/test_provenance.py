"""ntsmc.provenance's version lookup against importlib.metadata, whose answer it must give."""

from __future__ import annotations

import importlib.metadata
import sys
from pathlib import Path

import pytest

from ntsmc.provenance import _installed_version, code_version


@pytest.mark.parametrize("name", ["ntsmc", "numpy", "click", "rich", "pyarrow"])
def test_installed_version_is_importlib_metadata_version(name: str) -> None:
    assert _installed_version(name) == importlib.metadata.version(name)


def test_installed_version_takes_the_first_on_sys_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    info = tmp_path / "ntsmc-9.8.7.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ntsmc\nVersion: 9.8.7\n\nVersion: 1.0 (the body)\n")
    monkeypatch.setattr(sys, "path", [str(tmp_path), *sys.path])
    importlib.invalidate_caches()
    assert _installed_version("ntsmc") == "9.8.7" == importlib.metadata.version("ntsmc")


def test_installed_version_of_an_absent_package_is_none() -> None:
    assert _installed_version("no_such_package_ntsmc_test") is None


def test_code_version_names_the_installed_version() -> None:
    assert code_version()["ntsmc"] == importlib.metadata.version("ntsmc")


def test_a_simulate_command_does_not_import_importlib_metadata(tmp_path) -> None:
    # importlib.metadata and the e-mail parser it pulls in cost a short command some tens of ms: neither the
    # provenance nor the build's up-to-date check may need them
    import subprocess
    import sys

    code = (
        "import sys; from ntsmc.cli import main\n"
        "try:\n"
        f"    main(['simulate', '--T', '0.01', '--out', {str(tmp_path / 'run.csv')!r}])\n"
        "except SystemExit:\n"
        "    pass\n"
        "print('importlib.metadata' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert (tmp_path / "run.csv").is_file(), out  # the command ran
    assert out.strip().splitlines()[-1] == "False", out
