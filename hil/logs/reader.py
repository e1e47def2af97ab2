"""Reading frame logs: python-can's readers chosen by suffix, memory bounded, with damage found
and located.

:func:`read_log` yields every frame python-can reads from a log, one by one, in file order. A
damaged file yields every frame before the damage, then raises
:class:`~hil.errors.LogFormatError` as ``LOG: corrupted after frame N (what went wrong)``, ``N``
being the frames yielded. Damage is what python-can's reader raises on (BLF: a bad zlib stream
or object header; CSV: bad base64; candump ``.log``: a malformed line), plus what it would let
through silently or pay for with unbounded memory:

- a text line longer than :data:`~hil.logs.lines.MAX_LINE` bytes, or one that is not UTF-8 text
  (a NUL byte included);
- a BLF size beyond the limits of :mod:`hil.logs.blf_stream`, a ``.blf`` that ends inside an
  object, or one shorter than the size its header records (a finished BLF writer records it);
- a data frame with fewer bytes than its DLC says (an ``.asc`` line cut short).

What the frames survive is a warning, given to ``warn`` once each, never damage: a last line
without a line end (logs of other tools end that way: PEAK's ``.trc``), an ``.asc`` without its
closing ``End TriggerBlock`` (CANoe writes some without), timestamps that go backwards (the
frames stay in file order). candump's screen output in a ``.log`` is named as such, with how to
record a log instead (:mod:`hil.logs.candump`).

Text logs are decoded one line at a time, so damage is found at the line it is in. A BLF log is
compressed in containers (about 128 KiB of frames each) checked as a whole: damage in one loses
the frames of that container before it. A cut at a line end of a ``.log`` or ``.csv`` leaves a
shorter valid log and cannot be told apart from one.
"""

from __future__ import annotations

import gzip
import importlib.util
import os
import re
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any, TextIO, cast

import can
from can.io.generic import BinaryIOMessageReader, MessageReader, TextIOMessageReader

from hil.errors import LogFormatError
from hil.logs import candump
from hil.logs.blf_stream import BoundedBlf
from hil.logs.errors import DamageError, LogWarning
from hil.logs.lines import BoundedLines
from hil.logs.mf4_file import open_mf4

READERS: dict[str, type[MessageReader]] = can.io.MESSAGE_READERS
"""python-can's readers by suffix (``.asc``, ``.blf``, ``.csv``, ``.db``, ``.log``, ``.mf4``,
``.trc``); any of them may be gzip-compressed (``.blf.gz``)."""

Warn = Callable[[str], None]
"""Where :func:`read_log` sends a warning: one line, starting with the log's path."""


def _suffixes(path: Path) -> tuple[str, bool]:
    """The log format's suffix (lower case) and whether the file is gzip-compressed."""
    suffixes = [s.lower() for s in path.suffixes]
    if suffixes and suffixes[-1] == ".gz":
        return (suffixes[-2] if len(suffixes) >= 2 else ""), True
    return (suffixes[-1] if suffixes else ""), False


def check_format(path: str | Path) -> str:
    """The suffix of the format of log ``path`` (``".blf"``, ...), which python-can can read.

    Raises
    ------
    LogFormatError
        The suffix is not one of python-can's readers (:data:`READERS`), or its reader needs a
        package that is not installed (asammdf for ``.mf4``).
    """
    path = Path(path)
    if path.is_dir():
        logs = sorted(p.name for p in path.glob("frames.*"))
        inside = f" (it holds {', '.join(logs)})" if logs else ""
        raise LogFormatError(f"{path}: is a directory{inside}, expected a frame log file")
    suffix, _ = _suffixes(path)
    if suffix not in READERS:
        known = ", ".join(sorted(READERS))
        raise LogFormatError(
            f"{path}: unknown log format {suffix or '(no suffix)'!r}, expected one of {known} "
            f"(optionally gzip-compressed, e.g. .blf.gz)"
        )
    if suffix == ".mf4" and importlib.util.find_spec("asammdf") is None:
        raise LogFormatError(
            f"{path}: reading .mf4 needs the asammdf package: pip install 'diffdrive-hil[mf4]'"
        )
    return suffix


def _open_reader(path: Path, suffix: str, raw: IO[bytes], compressed: bool) -> tuple[Any, Any]:
    """python-can's reader of ``suffix`` over the open file ``raw``, and the bounded stream it
    reads (:class:`BoundedLines` for text, :class:`BoundedBlf` for BLF, else None); the reader
    closes it."""
    reader_type = READERS[suffix]
    if suffix == ".mf4":
        return open_mf4(reader_type, raw, compressed), None
    if issubclass(reader_type, TextIOMessageReader):
        lines = BoundedLines(raw)
        return reader_type(cast(TextIO, lines)), lines
    if suffix == ".blf":
        blf = BoundedBlf(raw)
        return reader_type(cast(Any, blf)), blf  # BLFReader only calls read(n) and close()
    if issubclass(reader_type, BinaryIOMessageReader):
        return reader_type(cast(Any, raw)), None
    raw.close()  # a reader of its own kind (SQLite) opens the path itself
    return reader_type(path), None


def _length_error(msg: can.Message) -> str | None:
    """What is wrong with a data frame that has fewer bytes than its DLC says (a line cut
    short), else None."""
    if msg.is_remote_frame or msg.is_error_frame:
        return None
    expected = msg.dlc if msg.is_fd else min(msg.dlc, 8)
    if len(msg.data) < expected:
        return f"a frame with DLC {msg.dlc} has {len(msg.data)} data bytes"
    return None


def _warn(text: str) -> None:
    warnings.warn(text, LogWarning, stacklevel=4)  # the frame that reads the log


class _Order:
    """Warns, once, at the first frame older than the one before it."""

    def __init__(self, path: Path, warn: Warn) -> None:
        self.path, self.warn = path, warn
        self.previous: float | None = None
        self.warned = False

    def check(self, index: int, t: float) -> None:
        previous, self.previous = self.previous, t
        if previous is not None and t < previous and not self.warned:
            self.warned = True
            self.warn(
                f"{self.path}: timestamps go backwards at frame {index} ({previous:.6f} s, then "
                f"{t:.6f} s); frames are kept in file order"
            )


def read_log(path: str | Path, warn: Warn | None = None) -> Iterator[can.Message]:
    """Every frame of log ``path`` in file order (timestamps [s] as the format keeps them, see
    :mod:`hil.can.recorder`).

    Parameters
    ----------
    path : str or Path
    warn : callable of str, optional
        Gets each warning (one line, starting with ``path``); by default they are issued as
        :class:`~hil.logs.errors.LogWarning`.

    Raises
    ------
    LogFormatError
        Unknown suffix (before any frame), or damage (after the frames before it):
        ``LOG: corrupted after frame N (...)``.
    OSError
        The file cannot be opened.
    """
    path = Path(path)
    suffix = check_format(path)
    warn = warn or _warn
    compressed = _suffixes(path)[1]
    raw = gzip.open(path, "rb") if compressed else open(path, "rb")  # noqa: SIM115
    count, frame_line = 0, 0  # frames yielded; the line of the last one (text logs)
    reader = stream = None
    order = _Order(path, warn)
    try:
        reader, stream = _open_reader(path, suffix, cast(IO[bytes], raw), compressed)
        lines = stream if isinstance(stream, BoundedLines) else None
        for msg in reader:
            problem = _length_error(msg)
            if problem is not None:
                raise DamageError(problem)
            order.check(count, msg.timestamp)
            count += 1
            frame_line = lines.line if lines is not None else 0
            yield msg
        if lines is not None:
            _check_text_end(path, suffix, lines, count, frame_line, warn)
        if isinstance(stream, BoundedBlf):
            _check_blf_end(path, reader, stream, compressed)
    except DamageError as exc:
        raise LogFormatError(f"{path}: corrupted after frame {count} ({exc})") from None
    except Exception as exc:  # python-can's readers raise many kinds of exception on damage
        raise LogFormatError(_failure(path, suffix, stream, count, exc)) from None
    finally:
        if reader is not None:
            reader.stop()
        raw.close()


def _check_text_end(
    path: Path, suffix: str, lines: BoundedLines, count: int, frame_line: int, warn: Warn
) -> None:
    """Warn when a text log may be cut short: an ``.asc`` without ``End TriggerBlock``; a
    ``.trc`` whose unterminated last line is not a frame (PEAK ends its files in a frame line
    without a line end); a ``.log`` or ``.csv`` whose last line has no line end (their writers
    end every line)."""
    if suffix == ".asc":
        if lines.last.lower() != "end triggerblock":
            warn(f"{path}: no 'End TriggerBlock' line: the log may be cut short ({count} frames "
                 "read)")  # fmt: skip
    elif lines.unterminated:
        if frame_line == lines.line:
            if suffix != ".trc":
                warn(f"{path}: line {lines.line} has no line end: the file may be cut short (its "
                     "frame is kept)")  # fmt: skip
        else:
            warn(f"{path}: the file ends inside line {lines.line}, which is not a frame: it may "
                 "be cut short")  # fmt: skip


def _check_blf_end(path: Path, reader: Any, blf: BoundedBlf, compressed: bool) -> None:
    """Raise :class:`DamageError` when a BLF log ends inside an object, or is shorter than its
    header records."""
    if not compressed:
        recorded, size = reader.file_size, os.path.getsize(path)
        if recorded > size:
            raise DamageError(f"the file has {size} bytes, its header records {recorded}")
    if blf.inner_cut:
        raise DamageError("the file ends inside an object: it is cut short")


def _failure(path: Path, suffix: str, stream: Any, count: int, exc: Exception) -> str:
    """The one-line message of an exception python-can's reader raised after ``count`` frames:
    candump's screen output named as such, else the exception, on its line for a text log."""
    lines = stream if isinstance(stream, BoundedLines) else None
    if lines is not None and suffix == ".log" and candump.is_screen_line(lines.last):
        hint = candump.hint(lines.line)
        return f"{path}: corrupted after frame {count} ({hint})" if count else f"{path}: {hint}"
    where = f"line {lines.line}: " if lines is not None and lines.line else ""
    return f"{path}: corrupted after frame {count} ({where}{_one_line(exc)})"


def read_frames(
    path: str | Path, warn: Warn | None = None
) -> tuple[list[can.Message], LogFormatError | None]:
    """Every good frame of log ``path``, and the damage that ended the reading (None when the
    whole file was read). An unknown suffix still raises; ``warn`` as in :func:`read_log`."""
    frames: list[can.Message] = []
    check_format(path)
    try:
        frames.extend(read_log(path, warn))
    except LogFormatError as exc:
        return frames, exc
    return frames, None


_QUOTED = re.compile(r"'[^']*'|\"[^\"]*\"")


def _one_line(exc: BaseException) -> str:
    """``Type: message`` on one line, with quoted text (a piece of the file) left out."""
    text = _QUOTED.sub("'...'", " ".join(str(exc).split()))
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__
