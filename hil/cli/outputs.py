"""Where the sub-commands write: run directories and log files that never mix with old ones.

A run directory given with ``--out`` must be missing or empty; one that holds a previous run is
refused unless ``--force``, which empties it first: only a directory ``hil`` wrote (one holding
a :data:`MARKERS` file) that holds nothing but what ``hil`` writes (:data:`OUTPUTS`), and never
one holding the scenario file being run. A default run directory is
``runs/<stem>-<local time>``, made unique (``-2``, ``-3``, ...) when another run started in the
same second. A log file must not exist (unless ``--force``, which overwrites it) and its
directory must.
"""

from __future__ import annotations

import argparse
import fnmatch
import shutil
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from hil.errors import OutputError

#: Files that mark a directory as one ``hil`` wrote (a run's, a node's or a sweep's), which
#: ``--force`` may empty.
MARKERS = ("scenario.toml", "summary.json", "sweep.csv", "sweep.json")

#: What ``hil`` writes in a run directory (name patterns): a run's and a node's files, their
#: frame log and plots, a sweep's table, report, plots and ``runs/`` folder. ``--force``
#: removes these and refuses to touch a directory that holds anything else.
OUTPUTS = (
    *MARKERS, "trace.csv", "truth.csv", "frames.*", "run.mcap", "path.png", "errors.png",
    "inputs.png", "wheels.png", "hist_rms_error.png", "vs_*.png", "runs",
)  # fmt: skip


def add_force_option(p: argparse.ArgumentParser | Any, what: str) -> None:
    """``--force``: replace what ``what`` names when it exists."""
    p.add_argument("--force", action="store_true", help=f"replace {what} if it exists")


def run_directory(
    requested: Path | None,
    stem: str,
    force: bool,
    prog: str,
    inputs: Sequence[Path] = (),
    writes: Sequence[Path] = (),
) -> Path:
    """The directory a run writes to: ``requested`` (see :func:`claim_directory`: ``inputs``
    the files the command reads, ``writes`` files it writes besides :data:`OUTPUTS`), or a
    fresh ``runs/<stem>-<time>`` (see :func:`fresh_directory`) when None."""
    if requested is None:
        return fresh_directory(Path("runs"), stem, time.strftime("%Y%m%d-%H%M%S"))
    claim_directory(requested, force, prog, inputs, writes)
    return requested


def made_for_the_run(requested: Path | None) -> bool:
    """True when the run directory will be made for this run (ask before the run makes it): a
    default ``runs/...`` one (``requested`` None), or an ``--out`` that does not exist yet. Only
    such a one is dropped again by :func:`drop_if_empty`."""
    return requested is None or not requested.exists()


@contextmanager
def dropped_if_left_empty(path: Path, made_here: bool) -> Iterator[None]:
    """On an exception in the block, :func:`drop_if_empty` run directory ``path``."""
    try:
        yield
    except BaseException:
        drop_if_empty(path, made_here)
        raise


def drop_if_empty(path: Path, made_here: bool) -> None:
    """Remove run directory ``path`` when it was made for this run (``made_here``, from
    :func:`made_for_the_run`) and is empty (the run failed or was stopped before it wrote
    anything it keeps)."""
    if made_here and path.is_dir() and not any(path.iterdir()):
        path.rmdir()


def fresh_directory(parent: Path, stem: str, stamp: str) -> Path:
    """A new, empty directory ``parent/<stem>-<stamp>``, or ``...-2``, ``...-3``, ... when that
    exists (another run started in the same second); made with its parents."""
    parent.mkdir(parents=True, exist_ok=True)
    for n in range(1, 10_000):
        path = parent / (f"{stem}-{stamp}" if n == 1 else f"{stem}-{stamp}-{n}")
        try:
            path.mkdir()
        except FileExistsError:
            continue
        return path
    raise OutputError(f"{parent}: 9999 run directories named {stem}-{stamp}-N already")


def claim_directory(
    path: Path,
    force: bool,
    prog: str,
    inputs: Sequence[Path] = (),
    writes: Sequence[Path] = (),
) -> None:
    """Check that run directory ``path`` may be written: missing or empty; or, with ``force``,
    a directory ``hil`` wrote, which is emptied (saying so on stderr).

    Raises
    ------
    OutputError
        ``path`` is a file; or it is not empty and ``force`` is false; or ``force`` is true but
        it holds none of :data:`MARKERS` (so it is not ``hil``'s to clear), or something that
        is neither one of :data:`OUTPUTS` nor of the ``writes`` files (the user's), or one of
        the ``inputs`` files.
    """
    if not path.exists():
        return
    if not path.is_dir():
        raise OutputError(f"{path}: exists and is not a directory; choose another --out")
    entries = list(path.iterdir())
    if not entries:
        return
    if not force:
        raise OutputError(
            f"{path}: the directory is not empty (a previous run's outputs would mix with this "
            f"one's); choose another --out, or add --force to replace them"
        )
    if not any((path / name).exists() for name in MARKERS):
        raise OutputError(
            f"{path}: not a directory hil wrote (none of {', '.join(MARKERS)} in it); refusing "
            f"to empty it, even with --force"
        )
    own = {w.resolve() for w in writes}
    foreign = sorted(
        e.name
        for e in entries
        if not any(fnmatch.fnmatchcase(e.name, p) for p in OUTPUTS) and e.resolve() not in own
    )
    if foreign:
        shown = ", ".join(foreign[:5]) + (", ..." if len(foreign) > 5 else "")
        raise OutputError(
            f"{path}: holds files hil did not write ({shown}); refusing to empty it, even with "
            f"--force: choose another --out"
        )
    directory = path.resolve()
    for source in inputs:
        if source.is_file() and source.resolve().is_relative_to(directory):
            raise OutputError(
                f"{path}: holds {source}, which this command reads; refusing to empty it, even "
                f"with --force: choose another --out"
            )
    for entry in entries:
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()
    print(f"{prog}: --force: removed the {len(entries)} previous outputs in {path}",
          file=sys.stderr)  # fmt: skip


def new_log_file(path: Path, force: bool, what: str = "log") -> None:
    """Check that file ``path`` (a ``what``: a log, a CSV) may be written: its directory
    exists, and it is no file yet (or ``force``: it is one, to be overwritten); a pipe or a
    device (``/dev/stdout``) is written as it is.

    Raises
    ------
    OutputError
        Its directory does not exist, it is a directory, or it is a file and ``force`` is false.
    """
    parent = path.parent
    if not parent.is_dir():
        raise OutputError(f"{path}: no such directory {str(parent)!r} to write the {what} in")
    if path.is_dir():
        raise OutputError(f"{path}: is a directory, expected a {what} file")
    if path.is_file() and not force:
        raise OutputError(
            f"{path}: the {what} exists; choose another name, or add --force to overwrite it"
        )


def not_the_input(output: Path, source: Path, option: str) -> None:
    """Refuse to write ``output`` over ``source``, the file being read (even with --force).

    Raises
    ------
    OutputError
        Both name the same file.
    """
    if output.exists() and source.exists() and output.samefile(source):
        raise OutputError(f"{option} {output}: is the file being read ({source}); choose another")
