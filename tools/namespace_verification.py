"""Rewrite every use of the top-level `verification` package as `ntsmc.verification`, the name it installs under
(pyproject.toml's wheel.packages; the checkout keeps verification/ at the top level, and its editable install
maps ntsmc.verification onto it).

    python tools/namespace_verification.py [ROOT]     (then: ruff check --fix --select I . && ruff format .)

Idempotent: a second run changes nothing. In code only import statements change (`from verification.x import y`,
`import verification.x as y`, `import verification` -> `from ntsmc import verification`); in strings and comments
the dotted names of the suite's modules (`"verification.surface:surface_derivative"`, ``verification.record``,
`python -m verification.mutation`), never paths (`verification/`) or other words. tests/test_layers.py names the
files of verification/ as modules of ntsmc.verification. Prints each file it changed, and each line that still
names `verification` as a module in code, for a reader to look at.
"""

from __future__ import annotations

import io
import re
import sys
import tokenize
from pathlib import Path

DIRS = ("ntsmc", "verification", "tests", "benchmarks", "examples", "tools")
SKIP = {Path("tools/namespace_verification.py")}

FROM_IMPORT = re.compile(r"^(\s*)from verification((?:\.\w+)*) import ", re.M)
IMPORT_AS = re.compile(r"^(\s*)import verification((?:\.\w+)+) as ", re.M)
IMPORT_BARE = re.compile(r"^(\s*)import verification\s*$", re.M)
LEFT_IN_CODE = re.compile(r"^\s*(?:from|import) verification\b", re.M)


def _module_names(root: Path) -> list[str]:
    """The suite's modules (verification/<name>.py and its subpackages), longest first."""
    names = {p.stem if p.name != "__init__.py" else p.parent.name for p in (root / "verification").rglob("*.py")}
    names.discard("verification")
    return sorted(names, key=len, reverse=True)


def _rewrite_text(text: str, modules: list[str]) -> str:
    """The dotted module names inside one string or comment token."""
    pattern = re.compile(r"(?<![\w.])verification\.(" + "|".join(map(re.escape, modules)) + r")\b")
    return pattern.sub(r"ntsmc.verification.\1", text)


def _rewrite_strings(source: str, modules: list[str]) -> str:
    """Apply _rewrite_text to the string and comment tokens of a Python source, the code left as it is."""
    lines = source.splitlines(keepends=True)
    starts = [0]
    for line in lines:
        starts.append(starts[-1] + len(line))
    spans = []
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type in (tokenize.STRING, tokenize.COMMENT):
            spans.append((starts[tok.start[0] - 1] + tok.start[1], starts[tok.end[0] - 1] + tok.end[1]))
    out, last = [], 0
    for a, b in spans:
        out += [source[last:a], _rewrite_text(source[a:b], modules)]
        last = b
    out.append(source[last:])
    return "".join(out)


def _rewrite_layers_test(source: str) -> str:
    """tests/test_layers.py: the files under verification/ are the modules ntsmc.verification.*."""
    if '"ntsmc." + name' in source:
        return source
    source = source.replace(
        '    name = ".".join(path.relative_to(ROOT).with_suffix("").parts)\n',
        '    name = ".".join(path.relative_to(ROOT).with_suffix("").parts)\n'
        '    if name.startswith("verification"):  # installed inside ntsmc (pyproject.toml\'s wheel.packages)\n'
        '        name = "ntsmc." + name\n',
    )
    return source.replace('module.startswith("verification")', 'module.startswith("ntsmc.verification")')


def rewrite(source: str, modules: list[str]) -> str:
    """The source with `verification` as `ntsmc.verification` (see the module docstring)."""
    new = FROM_IMPORT.sub(r"\1from ntsmc.verification\2 import ", source)
    new = IMPORT_AS.sub(r"\1import ntsmc.verification\2 as ", new)
    new = IMPORT_BARE.sub(r"\1from ntsmc import verification", new)
    return _rewrite_strings(new, modules)


def main(argv: list[str]) -> int:
    root = Path(argv[1]).resolve() if len(argv) > 1 else Path(__file__).resolve().parents[1]
    modules = _module_names(root)
    for d in DIRS:
        for path in sorted((root / d).rglob("*.py")) if (root / d).is_dir() else []:
            rel = path.relative_to(root)
            if rel in SKIP or "__pycache__" in rel.parts:
                continue
            old = path.read_text()
            new = rewrite(old, modules)
            if rel == Path("tests/test_layers.py"):
                new = _rewrite_layers_test(new)
            if new != old:
                path.write_text(new)
                print(f"rewrote {rel}")
            for m in LEFT_IN_CODE.finditer(new):
                line = new.count("\n", 0, m.start()) + 1
                print(f"look at {rel}:{line}: {new.splitlines()[line - 1].strip()}")
    pyproject = root / "pyproject.toml"
    text = pyproject.read_text()
    fixed = text.replace('known-first-party = ["ntsmc", "verification"]', 'known-first-party = ["ntsmc"]')
    if fixed != text:
        pyproject.write_text(fixed)
        print("rewrote pyproject.toml")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
