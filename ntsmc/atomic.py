"""Outputs written atomically, with the user's normal file mode.

Every file ntsmc writes goes to a temporary file in the target directory and is then
renamed into place, so a killed command never leaves a torn file that looks like a
result, and a reader never sees half a file. The temporary file gets the mode a plain
`open(path, "w")` would give (0666 less the umask), not mkstemp's 0600, so a CI
artifact step, a container or a colleague can read it.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def normal_mode() -> int:
    """The mode of a newly created regular file: 0o666 & ~umask."""
    return 0o666 & ~_umask()


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside `path` for writers that take a file name; renamed to `path` on success.

    On any error (or an interrupt) the temporary file is removed and `path` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part" + path.suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, normal_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@contextmanager
def atomic_write(path: str | Path, mode: str = "w") -> Iterator[IO[Any]]:
    """`with atomic_write(p) as f: f.write(...)`: p appears complete, or not at all (unchanged if it existed)."""
    with atomic_path(path) as tmp:
        with open(tmp, mode, **({} if "b" in mode else {"encoding": "utf-8", "newline": ""})) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())


def write_text(path: str | Path, text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically."""
    with atomic_write(path) as f:
        f.write(text)
    return Path(path)
