"""Every command block of README.md and docs/ runs as pasted, and leaves the checkout clean.

A fenced ```bash, ```sh or ```console block is run, as one bash script that stops at the first failing
command, in a scratch copy of the checkout (its files as they are now, committed there so that `git status`
can speak), and must exit with 0 or the status a preceding `<!-- exits: N -->` comment states; afterwards
`git status --porcelain` of the copy must be empty: whatever a block writes goes to an ignored path. A block
preceded by `<!-- not run: why -->` is not run (a whole report, the whole suite, a Dask cluster, a Mac); those
stay few, and the test says how many there are.

The copy shares the checkout's .venv and has a copy of its built binaries (build/out and the build's stamp,
so `./run` finds the build current and does not rebuild), which makes a block cost what its command costs.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LANGS = ("bash", "sh", "console")
FENCE = re.compile(r"^(?P<indent>[ \t]*)```(?P<lang>[\w-]*)[ \t]*$")
MARK = re.compile(r"^\s*<!-- (?P<kind>not run|exits): ?(?P<value>.*?) -->\s*$")
# the blocks that cannot run here (suite, report, Dask, Mac, mutation run, the full proof and coverage runs, wheel
# build, …): keep them few
MAX_NOT_RUN = 15
# No time is asserted (the machine is shared): the blocks are meant to take under a minute of the suite
# together, and a block that needs more takes smaller arguments. The timeout only stops a hung command.
BLOCK_TIMEOUT_S = 300


@dataclass(frozen=True)
class Block:
    """A fenced command block: where it is, its text, and what its marker says."""

    path: str
    line: int
    lang: str
    text: str
    not_run: str | None  # the reason, when marked not to run
    exits: int  # the exit status the page states (0 unless marked)

    @property
    def id(self) -> str:
        return f"{self.path}:{self.line}"


def pages() -> list[Path]:
    """README.md and every Markdown page of docs/."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def blocks(path: Path) -> list[Block]:
    """The fenced blocks of a page in the languages that are run, with the marker on the line before each."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out: list[Block] = []
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        start, indent = i, m.group("indent")
        i += 1
        body: list[str] = []
        while i < len(lines) and lines[i].strip() != "```":
            body.append(lines[i][len(indent) :] if lines[i].startswith(indent) else lines[i])
            i += 1
        i += 1
        if m.group("lang") not in LANGS:
            continue
        prev = next((lines[j] for j in range(start - 1, -1, -1) if lines[j].strip()), "")
        mark = MARK.match(prev)
        not_run = mark.group("value") if mark and mark.group("kind") == "not run" else None
        exits = int(mark.group("value")) if mark and mark.group("kind") == "exits" else 0
        rel = path.relative_to(ROOT).as_posix()
        out.append(Block(rel, start + 1, m.group("lang"), "\n".join(body) + "\n", not_run, exits))
    return out


ALL = [b for p in pages() for b in blocks(p)]
# a block that stands on several pages (the export, the two orders of ntsmc's loop) is run once, where it
# first stands: the same commands in the same copy prove nothing more the second time
RUN = list({b.text: b for b in reversed(ALL) if b.not_run is None}.values())[::-1]


def _commands(block: Block) -> str:
    """The block as a script: a console block's commands are its `$ ` lines, the others are output."""
    if block.lang != "console":
        return block.text
    return "".join(line[2:] + "\n" for line in block.text.splitlines() if line.startswith("$ "))


# ------------------------------------------------------------------------------------------ the conventions
def test_the_command_blocks_follow_the_conventions() -> None:
    """Options beside a command, never inside it as [--flag N]; a placeholder (<HOST>) only in a block not run;
    a marker always says why; few blocks are not run; no shell command hides in an untagged fence."""
    problems = []
    for b in ALL:
        if re.search(r"\[--?\w", b.text):
            problems.append(f"{b.id}: an optional flag in brackets inside the command")
        if b.not_run is None and re.search(r"<[A-Z][A-Z_]*>", b.text):
            problems.append(f"{b.id}: a placeholder in a block that is run")
        if b.not_run is not None and len(b.not_run.strip()) < 10:
            problems.append(f"{b.id}: `not run` without its reason")
    for path in pages():
        text = path.read_text(encoding="utf-8")
        for m in re.finditer(r"^[ \t]*```[ \t]*\n(.*?)^[ \t]*```", text, re.S | re.M):
            if re.search(r"^\s*(\./run|ntsmc|python|dask|pip) ", m.group(1), re.M):
                problems.append(f"{path.relative_to(ROOT)}: a command in a fence without bash/sh/console")
    assert not problems, problems
    assert len(RUN) >= 15, len(RUN)  # the README's and the pages' commands were found
    assert len(ALL) - len(RUN) <= MAX_NOT_RUN, [b.id for b in ALL if b.not_run is not None]


def test_ci_runs_the_readmes_test_command() -> None:
    """The quick start's second command is the suite, and .ci/run runs it."""
    quick = next(b for b in ALL if b.path == "README.md")
    commands = [line for line in quick.text.splitlines() if line.strip()]
    assert commands == ["./run ntsmc report", "./run pytest"], commands
    ci = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()]
    assert commands[1] in ci, "the README's test command is not a line of .ci/run"


# ------------------------------------------------------------------------------------------- running them
def _git(cwd: Path, *args: str) -> str:
    env = {**os.environ, "GIT_AUTHOR_NAME": "docs", "GIT_AUTHOR_EMAIL": "docs@localhost"}
    env |= {"GIT_COMMITTER_NAME": "docs", "GIT_COMMITTER_EMAIL": "docs@localhost"}
    done = subprocess.run(["git", *args], cwd=cwd, env=env, capture_output=True, text=True, check=True)
    return done.stdout


@pytest.fixture(scope="module")
def checkout(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A scratch copy of the checkout's files as they are (tracked and new, not ignored), committed in a
    repository of its own; .venv and the built binaries are the checkout's."""
    from ntsmc.build import ensure_built

    paths = ensure_built()  # current before the copy takes the binaries and their stamp
    root = tmp_path_factory.mktemp("checkout")
    listed = _git(ROOT, "ls-files", "-z", "--cached", "--others", "--exclude-standard").split("\0")
    for name in filter(None, listed):
        src = ROOT / name
        if src.is_file():
            (root / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, root / name)  # with its time: ./run compares pyproject.toml with .venv's stamp
    _git(root, "init", "-q")
    (root / ".git" / "info").mkdir(parents=True, exist_ok=True)
    (root / ".git" / "info" / "exclude").write_text(".venv\n")  # the link below (.gitignore has .venv/)
    (root / ".venv").symlink_to(ROOT / ".venv")
    # The build's outputs and its stamp, copied (never linked: a build in the copy must not touch the
    # checkout's), so that the copy's build is current: the stamp's hash is of the same sources and tools.
    shutil.copytree(paths.out_dir, root / "build" / "out", symlinks=True)
    shutil.copy2(paths.out_dir.parent / "ntsmc-build.json", root / "build" / "ntsmc-build.json")
    _git(root, "add", "-A")
    _git(root, "commit", "-q", "-m", "scratch copy")
    assert _git(root, "status", "--porcelain") == ""
    return root


def _rebuilt(checkout: Path, env: dict[str, str]) -> bool:
    """Whether `./run` in the copy had to build (it says so; an up-to-date build says "up to date")."""
    done = subprocess.run(["./run", "true"], cwd=checkout, env=env, capture_output=True, text=True, timeout=1800)
    assert done.returncode == 0, done.stderr[-2000:]
    return "up to date" not in done.stderr


def test_every_command_block_runs_as_pasted_and_leaves_the_checkout_clean(checkout: Path) -> None:
    """Each block in page order, in the copy's root (where a fresh clone's user types them)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTEST_", "VIRTUAL_ENV"))}
    failures, took = [], {}
    assert not _rebuilt(checkout, env), "the copy's build was not current: its blocks would time a build"
    for b in RUN:
        t = time.monotonic()
        done = subprocess.run(
            ["bash", "-e", "-o", "pipefail", "-c", _commands(b)],
            cwd=checkout,
            env=env,
            capture_output=True,
            text=True,
            timeout=BLOCK_TIMEOUT_S,
        )
        took[b.id] = round(time.monotonic() - t, 2)
        if done.returncode != b.exits:
            failures.append(f"{b.id}: exit {done.returncode}, the page says {b.exits}\n{done.stderr[-1500:]}")
        dirty = _git(checkout, "status", "--porcelain")
        if dirty:
            failures.append(f"{b.id}: left the checkout unclean:\n{dirty}")
            _git(checkout, "stash", "-u", "-q")  # so the next block is judged on its own
    assert not failures, "\n\n".join(failures) + f"\n\nseconds per block: {took}"
    examples = checkout / "build" / "examples"
    assert (examples / "campaign.db").is_file()  # the campaign block ran here ...
    assert not list(examples.glob("*.lock")), "a campaign left its lock behind"  # ... and let go of its database


def test_run_keeps_the_callers_directory(tmp_path: Path) -> None:
    """`./run` finds .venv and the build from its own path and runs the command where it was typed: a relative
    output lands there, not in the checkout."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTEST_", "VIRTUAL_ENV"))}
    done = subprocess.run(
        [str(ROOT / "run"), "ntsmc", "simulate", "--T", "0.01", "--out", "x.csv"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=BLOCK_TIMEOUT_S,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert (tmp_path / "x.csv").is_file() and (tmp_path / "x.metrics.json").is_file()
    assert not (ROOT / "x.csv").exists()
