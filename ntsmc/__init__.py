"""ntsmc: nonsingular terminal sliding-mode control (Tran & Kang 2015).

The package is the numerical oracle of the project: the surface (3), the laws
NTSMC (20), ST-NTSMC (28)-(30) and C-TSMC (52), the two-link arm (47)-(49), a
sampled-data simulator and its metrics. Derivations: docs/equations.md.
"""

__version__ = "0.1.0"

import sys
from importlib.machinery import ModuleSpec, PathFinder
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


class _CheckoutSuite:
    """Finds ntsmc.verification in a checkout, where the suite is verification/ beside ntsmc/ (the wheel installs
    it as ntsmc/verification: pyproject.toml's wheel.packages). Last on sys.meta_path: only when ntsmc's own
    directory has no verification/, for whichever tree ntsmc was imported from (the editable checkout, or a copy
    first on PYTHONPATH)."""

    @staticmethod
    def find_spec(fullname: str, path: object = None, target: object = None) -> ModuleSpec | None:
        if fullname != f"{__name__}.verification":
            return None
        return PathFinder.find_spec(fullname, [str(_PACKAGE.parent)])


if (_PACKAGE.parent / "verification" / "__init__.py").is_file() and not (_PACKAGE / "verification").exists():
    sys.meta_path.append(_CheckoutSuite())
