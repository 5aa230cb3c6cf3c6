"""Outputs written atomically, with the user's normal file mode.

Every file ntsmc writes goes to a temporary file in the target directory and is then
renamed into place, so a killed command never leaves a torn file that looks like a
result, and a reader never sees half a file. The temporary file gets the mode a plain
`open(path, "w")` would give (0666 less the umask), not mkstemp's 0600, so a CI
artifact step, a container or a colleague can read it.

A write that fails (a full disk, a vanished directory, an I/O error) raises `ntsmc.errors.WriteError`,
an OSError whose message names the target and the reason; the old file, if there was
one, is left as it was, and the directories created for the new one are removed again.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from ntsmc.errors import WriteError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def normal_mode() -> int:
    """The mode of a newly created regular file: 0o666 & ~umask."""
    return 0o666 & ~_umask()


def reason(exc: BaseException) -> str:
    """The one-line reason of an I/O error: its strerror ('No space left on device'), else its first line.

    pyarrow raises OSError without errno for a full disk, the errno in its message.
    """
    text = str(getattr(exc, "strerror", None) or exc).strip()
    # pyarrow: "Error writing bytes to file. Detail: [errno 28] No space left on device"
    code = re.search(r"\[errno (\d+)\]", text, re.IGNORECASE)
    if code:
        return os.strerror(int(code.group(1)))
    return text.splitlines()[0] if text else type(exc).__name__


def make_parents(path: Path) -> list[Path]:
    """Create the missing directories above `path`; return them, outermost first (to remove on failure)."""
    missing = []
    up = path.parent
    while not up.exists() and up != up.parent:
        missing.append(up)
        up = up.parent
    missing.reverse()
    for d in missing:
        d.mkdir(exist_ok=True)
    return missing


def remove_dirs(created: list[Path]) -> None:
    """Remove directories made by `make_parents` again, innermost first, as far as they are still empty."""
    for d in reversed(created):
        try:
            d.rmdir()
        except OSError:
            break


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside `path` for writers that take a file name; renamed to `path` on success.

    On any error (or an interrupt) the temporary file is removed and `path` is left as it was;
    an OSError is raised again as `WriteError` naming `path`.
    """
    path = Path(path)
    created: list[Path] = []
    tmp: str | None = None
    try:
        created = make_parents(path)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part" + path.suffix)
        os.close(fd)
        yield Path(tmp)
        os.chmod(tmp, normal_mode())
        os.replace(tmp, path)
    except BaseException as exc:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        remove_dirs(created)
        if isinstance(exc, OSError) and not isinstance(exc, WriteError):
            raise WriteError(path, reason(exc), exc.errno) from exc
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


def copy_file(src: str | Path, dest: str | Path) -> Path:
    """Copy the file `src` to `dest` atomically (dest's directories are made as needed); return dest."""
    with atomic_path(dest) as tmp:
        shutil.copyfile(src, tmp)
    return Path(dest)
