"""What the commands share: gain options generated from the registry, path types and output checks, progress.

Every command that takes gains uses `gain_options` (one flag per registry key, named
after the paper's symbol: `--lambda`, `--k1 9,8`, `--boundary-layer`), so a flag, its
help, its range and its default are written once, in ntsmc.registry.
"""

from __future__ import annotations

import errno
import os
import stat
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import click
from rich.console import Console, ConsoleDimensions

from ntsmc.build import build_seconds
from ntsmc.registry import GAINS, Param

F = TypeVar("F", bound=Callable[..., Any])

# Lines and tables sent to a pipe or a file are not wrapped: a reader greps them or a program parses them, and
# rich's fallback of 80 columns would cut a table's descriptions to a few characters.
UNWRAPPED_WIDTH = 10_000


class OutputConsole(Console):
    """A rich Console that wraps at the terminal's width, and not at all when its output is not a terminal."""

    @property
    def size(self) -> ConsoleDimensions:
        size = super().size
        return size if self.is_terminal else ConsoleDimensions(UNWRAPPED_WIDTH, size.height)

    @size.setter
    def size(self, new_size: tuple[int, int]) -> None:
        Console.size.fset(self, new_size)  # type: ignore[attr-defined]


console = OutputConsole(stderr=True)


def flag(key: str) -> str:
    """The command-line flag of a registry key: `boundary_layer` → `--boundary-layer`."""
    return "--" + key.replace("_", "-")


def param_help(p: Param) -> str:
    """One line of help from a registry entry: meaning, equation, range, default, unit."""
    if p.choices:  # a choice (anti_windup, discretisation): its names
        default = "" if p.default is None else f"; default {p.choice_name(p.default)}"
        return f"{p.equation}: {p.description.split(':')[0]} (one of {', '.join(p.choices)}{default})"
    shape = "one value or one per joint as 'a,b'" if p.shape == "joint" else "one value"
    default = "" if p.default is None else f"; default {p.default:g}"
    unit = f" {p.unit}" if p.unit else ""
    return (
        f"{p.symbol} of {p.equation}: {p.description}{unit} ({shape}; {p.range.text.removeprefix('must be ')}{default})"
    )


def parse_values(text: str, option: str) -> float | list[float]:
    """'12' → 12.0, '12,10' → [12.0, 10.0]; click.BadParameter (exit 2) for anything else."""
    parts = [x.strip() for x in str(text).split(",")]
    try:
        vals = [float(x) for x in parts]
    except ValueError:
        raise click.BadParameter(
            f"must be a number or comma-separated numbers (one per joint), got {text!r}", param_hint=option
        ) from None
    return vals[0] if len(vals) == 1 else vals


def gain_options(keys: Iterable[str], params: dict[str, Param] | None = None) -> Callable[[F], F]:
    """Decorator adding one string option per registry key (its flag, its help); values go to **kwargs."""
    table = params or GAINS
    keys = list(keys)

    def deco(fn: F) -> F:
        for key in reversed(keys):
            fn = click.option(flag(key), key, type=str, default=None, metavar="X[,X]", help=param_help(table[key]))(fn)
        return fn

    return deco


def collect_gains(kwargs: dict[str, Any], keys: Iterable[str]) -> dict[str, Any]:
    """The gain flags that were given, parsed (registry keys → values)."""
    out: dict[str, Any] = {}
    for key in keys:
        text = kwargs.pop(key, None)
        if text is not None:
            choice = key in GAINS and bool(GAINS[key].choices) and not text.strip().lstrip("-").isdigit()
            out[key] = (
                text.strip() if choice else parse_values(text, flag(key))
            )  # a choice by name: the registry checks it
    return out


# The executors' flags of the commands that run many closed loops (campaign run, gains tune): one spelling
workers_option = click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="Local worker processes (default: all cores; 1 runs in this process).",
)
scheduler_option = click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="Run on the Dask distributed cluster of this scheduler (e.g. tcp://10.0.0.5:8786) instead.",
)


def usage_error(exc: Exception) -> click.UsageError:
    """A ValueError from the library as a one-line usage error (exit 2, no traceback)."""
    return click.UsageError(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)


# ------------------------------------------------------------------ paths and outputs
# --force of the commands that had it: every output's suffix now names its format and only regular files are
# replaced, so nothing is left for it to allow; it is still accepted so that existing scripts keep working
FORCE_HELP = "No effect (kept for existing scripts): an output is replaced when its suffix names what is written."


_KIND_NAMES = (
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISSOCK, "a socket"),
)


def _not_regular(path: Path) -> str | None:
    """What `path` is if it exists and is not a regular file ('a directory', 'a FIFO', …), following links."""
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:  # absent (or a dangling link, which the rename replaces)
        return "a loop of symbolic links" if exc.errno == errno.ELOOP else None
    if stat.S_ISREG(mode):
        return None
    what = "a directory" if stat.S_ISDIR(mode) else next((n for f, n in _KIND_NAMES if f(mode)), "not a regular file")
    return f"a link to {os.path.realpath(path)}, {what}" if path.is_symlink() else what


class PathArg(click.Path):
    """click.Path that refuses an empty name, for a file a name ending in a slash, and a device or a FIFO.

    pathlib reads '' as '.' (the current directory) and drops a trailing slash, so without this
    `--out ''` would write into the current directory and `--out r.csv/` to r.csv. Reading a FIFO
    would wait for a writer forever; replacing a device node (`--out /dev/full`) would destroy it.
    """

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if isinstance(value, str):  # a default is already a Path
            if not value.strip():
                self.fail(f"an empty path names no file; got {value!r}", param, ctx)
            if not self.dir_okay and value.endswith(("/", os.sep)):
                self.fail(f"{value!r} ends in a slash, which names a directory; give a file name", param, ctx)
        # a device or a FIFO is neither read (a FIFO would block the command) nor replaced
        what = _not_regular(Path(os.fspath(value)))
        if what is not None and what != "a directory":
            wanted = {(True, False): "a regular file", (False, True): "a directory"}.get(
                (self.file_okay, self.dir_okay), "a regular file or a directory"
            )
            self.fail(f"{os.fspath(value)} is {what}, not {wanted}", param, ctx)
        return super().convert(value, param, ctx)


@dataclass(frozen=True)
class Output:
    """A file a command writes: its path, the option that names it, and the suffixes it may have.

    `kinds`: the suffixes (lower case) of the formats the command writes there; the suffix chooses
    the format, so a name with another suffix is refused (empty: any suffix).
    """

    path: Path
    option: str = "--out"
    kinds: tuple[str, ...] = ()


def _check_length(out: Path, option: str) -> None:
    """Refuse a name longer than the file system takes, the temporary file's name beside it included.

    ntsmc.atomic writes `.<name>.<8 random>.part<suffix>` first: its length decides, not the name's.
    """
    up = next((u for u in (out.parent, *out.parent.parents) if os.path.isdir(u)), Path("."))
    try:
        limit = os.pathconf(up, "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = 255
    for part in out.parent.parts:
        if len(os.fsencode(part)) > limit:
            raise click.BadParameter(
                f"the directory name {part[:40]}… is {len(os.fsencode(part))} bytes; the file system takes at most "
                f"{limit}",
                param_hint=option,
            )
    extra = len(".." + "12345678" + ".part") + len(os.fsencode(out.suffix))
    name = len(os.fsencode(out.name))
    if name + extra > limit:
        raise click.BadParameter(
            f"the file name {out.name[:40]}… is {name} bytes; at most {limit - extra} here (the file system takes "
            f"{limit}, and the temporary file written beside it adds {extra})",
            param_hint=option,
        )


def _check_place(out: Path, option: str) -> None:
    """Refuse an output whose directory cannot be made or written; nothing is created here."""
    parent = out.parent
    for up in (parent, *parent.parents):
        if os.path.lexists(up):
            if not up.is_dir():
                what = "a link to nothing" if not os.path.exists(up) else _not_regular(up) or "a file"
                raise click.BadParameter(f"cannot write {out}: {up} is {what}, not a directory", param_hint=option)
            if not os.access(up, os.W_OK | os.X_OK):
                raise click.BadParameter(
                    f"cannot write {out}: {up} is not writable (permission denied)", param_hint=option
                )
            return


def check_outputs(outputs: Iterable[Output], inputs: Iterable[Path | None] = ()) -> None:
    """Refuse, before any work and before anything is created, outputs that cannot or must not be written.

    Each output must name a file (not '' nor a directory), be a regular file if it exists (never a device,
    a FIFO or a link to one), carry one of its `kinds` of suffix, lie under directories that exist or can be
    made, and differ from every input and from every other output (also through a link). click.BadParameter
    (exit 2) names the path and the option.
    """
    ins = [Path(p) for p in inputs if p is not None]
    outs = list(outputs)
    for k, o in enumerate(outs):  # first what the paths name, so that one path given twice is said as such
        out, option = Path(o.path), o.option
        if not out.name or out.name in (".", ".."):
            raise click.BadParameter(f"{str(o.path)!r} names no file; give a file name", param_hint=option)
        for inp in ins:
            if _same_file(out, inp):
                raise click.BadParameter(
                    f"{out} is also an input of this command; choose another output file", param_hint=option
                )
        for other in outs[:k]:
            if _same_file(out, other.path):
                raise click.BadParameter(
                    f"{out} is also the file of {other.option}; give each output its own file", param_hint=option
                )
    for o in outs:
        out, option = Path(o.path), o.option
        what = _not_regular(out)
        if what == "a directory":
            raise click.BadParameter(f"{out} is a directory; give a file name", param_hint=option)
        if what is not None:
            raise click.BadParameter(f"{out} is {what}, not a regular file; refusing to write to it", param_hint=option)
        if o.kinds and out.suffix.lower() not in o.kinds:
            raise click.BadParameter(
                f"the name {out.name} must end in {' or '.join(o.kinds)} (the suffix chooses the format written); "
                f"got {repr(out.suffix) if out.suffix else 'no suffix'}",
                param_hint=option,
            )
        _check_length(out, option)
        _check_place(out, option)
        if os.path.exists(out) and not os.access(out, os.W_OK):
            raise click.BadParameter(f"cannot replace {out}: permission denied", param_hint=option)


def check_output(
    out: Path, inputs: Iterable[Path | None] = (), *, option: str = "--out", kinds: tuple[str, ...] = ()
) -> Path:
    """`check_outputs` for a command with one output file; returns it."""
    check_outputs([Output(Path(out), option, kinds)], inputs)
    return Path(out)


def check_result_outputs(out: Path, inputs: Iterable[Path | None] = (), *, option: str = "--out") -> Path:
    """Check a result file (CSV or Parquet by its suffix) and the <name>.metrics.json beside it; return the latter."""
    from ntsmc.result import RESULT_SUFFIXES, metrics_path  # deferred: numpy, which --help does not need

    out = Path(out)
    # a path with no file name is refused by its own check, before the metrics name would be needed
    metrics = metrics_path(out)
    check_outputs([Output(out, option, RESULT_SUFFIXES), Output(metrics, f"{option} (its .metrics.json)")], inputs)
    return metrics


def check_output_dir(out: Path, inputs: Iterable[Path | None] = (), *, option: str = "--out") -> Path:
    """Refuse, before any work, an output directory that is a file, lies under one, or is not writable.

    Nothing is created here: the command makes the directory when it writes its first file.
    """
    out = Path(out)
    what = _not_regular(out)
    if what is None and os.path.exists(out):
        what = "a file"
    if what not in (None, "a directory"):
        raise click.BadParameter(f"{out} is {what}, not a directory; give a directory name", param_hint=option)
    for inp in inputs:
        if inp is not None and _same_file(out, Path(inp)):
            raise click.BadParameter(f"{out} is also an input of this command", param_hint=option)
    if what == "a directory":
        if not os.access(out, os.W_OK | os.X_OK):
            raise click.BadParameter(f"cannot write into {out}: permission denied", param_hint=option)
    else:
        _check_length(out / "x", option)  # its own name as a directory component
        _check_place(out, option)
    return out


def _same_file(a: Path, b: Path) -> bool:
    """Whether two paths name one file: the same inode if both exist, else the same resolved path."""
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.realpath(a) == os.path.realpath(b)  # realpath, unlike resolve, never raises on a link loop


# ------------------------------------------------------------------ progress
class Progress:
    """Progress of one long job: a rich bar on a terminal, plain lines every 10 % or 10 s otherwise.

    The elapsed time, the rate and the ETA leave out a native build the job started (its first use of the C
    core in a checkout), which reports its own progress (ntsmc.build)."""

    def __init__(self, title: str, *, interval_s: float = 10.0) -> None:
        self.title = title
        self.tty = console.is_terminal and sys.stderr.isatty()
        self.interval_s = interval_s
        self._t0 = time.monotonic()
        self._build0 = build_seconds()
        self._last_t = self._t0
        self._last_frac = 0.0
        self._bar: Any = None
        self._task: Any = None

    def __enter__(self) -> "Progress":
        if self.tty:
            from rich.progress import (
                BarColumn,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )  # deferred: rich is slow to import
            from rich.progress import Progress as Bar  # deferred: rich is slow to import

            self._bar = Bar(
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                TextColumn("{task.percentage:>3.0f}%"),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                console=console,
                transient=False,
            )
            self._bar.__enter__()
            self._task = self._bar.add_task(self.title, total=1.0)
        return self

    def update(self, done: int, total: int) -> None:
        """`done` of `total` units are finished."""
        frac = done / total if total > 0 else 1.0
        if self._bar is not None:
            self._bar.update(self._task, completed=frac)
            return
        now = time.monotonic()
        if frac >= 1.0 or frac - self._last_frac >= 0.1 or now - self._last_t >= self.interval_s:
            elapsed = now - self._t0 - (build_seconds() - self._build0)
            eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
            rate = done / elapsed if elapsed > 0 else float("nan")
            console.print(
                f"{self.title}: {done}/{total} ({100 * frac:.0f} %), {rate:.3g}/s, "
                f"elapsed {elapsed:.1f} s, ETA {eta:.1f} s",
                highlight=False,
                soft_wrap=True,
            )
            self._last_t, self._last_frac = now, frac

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.__exit__(None, None, None)


@contextmanager
def progress(title: str) -> Iterator[Progress]:
    """`with progress("title") as p: p.update(k, K)`."""
    with Progress(title) as p:
        yield p
