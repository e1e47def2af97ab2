"""The frame recorder: every frame on the bus into a log file, in a python-can format by suffix.

Formats (python-can's writers): ``.blf`` (the default when the path has no suffix), ``.asc``,
``.log`` (candump -L) and ``.csv``. Every frame read back by ``can.LogReader`` has the id,
flags and payload that were recorded; timestamps come back

- ``.blf``: to 1 ns from the file's start time, which BLF keeps to 1 ms;
- ``.asc``: to 1 us from the header's date, which ASC keeps to 1 ms
  (``can.ASCReader(relative_timestamp=False)`` adds it);
- ``.log``: absolute, to 1 us; ``.csv``: absolute, exact.

BLF and ASC count time from a start: the first frame's time (truncated to 1 ms) in a log of
Unix time, and t = 0 in a log of simulation time (any time before 1990, which BLF's header
cannot date), so a simulation-time log keeps its times exactly even when its first frame comes
late (held by a delay fault, say). The ASC date's milliseconds are written with three digits,
as CANoe and ``can.ASCReader`` read them (python-can's writer drops the leading zeros).

Identical frames give byte-identical files: each frame is written with the recorder's fixed
logical channel name (the virtual interface puts its process-global channel name into every
message), and the ASC header's date, which python-can takes from the wall clock, is the first
frame's timestamp in local time instead.

The recorder is a ``can.Listener`` (usable with ``can.Notifier``) and a context manager; it is
flushed and closed on a normal end, on an exception and on Ctrl-C. It also counts frames per
DBC message name and feeds a :class:`~hil.can.busload.BusLoadMeter`.

A process killed outright (``kill -9``, a power cut of the PC) closes nothing, and python-can's
writers keep what they have not yet written: the BLF writer compresses frames into a container
only once 128 KiB are buffered (about a minute of a robot's traffic) and writes the file header
(start time, size, counts) only when it stops; the text writers keep a few KiB of lines. A
recorder given a ``flush_interval`` therefore writes all it holds at least that often
(:meth:`Recorder.flush_if_due`, called by its owner): the buffered BLF objects as one container,
then the header as it would be at the end, so python-can's ``BLFReader`` (and
:func:`hil.logs.reader.read_log`) read the file of a killed recorder, absolute times included, up
to the last flush. Flushing ends a BLF container where the wall clock says, so the file's bytes
would depend on when the flushes came: only real-time logs (``hil record``, ``hil node``,
``hil run --realtime``), which are not reproducible anyway, are flushed by time; a lockstep run's
log is written exactly as before, byte for byte.
"""

from __future__ import annotations

import math
import threading
import time
from collections import Counter
from datetime import datetime
from pathlib import Path
from types import TracebackType
from typing import Any

import can
from can.io.generic import FileIOMessageWriter
from can.util import channel2int

from hil.can.busload import BusLoadMeter
from hil.can.codec import Codec
from hil.errors import LogFormatError

FORMATS = (".blf", ".asc", ".log", ".csv", ".mf4")
"""Log suffixes the recorder writes; the first is the default."""


#: [s] 1990-01-01 UTC: BLF's header cannot date an earlier start; earlier times are taken as
#: simulation time.
UNIX_TIME_FROM = 631_152_000.0


def log_start(first: float) -> float:
    """Where BLF and ASC logs count time from, for a first frame at ``first`` [s]: 0 for
    simulation time, else ``first`` truncated to 1 ms (the resolution of their start dates)."""
    return 0.0 if first < UNIX_TIME_FROM else math.floor(first * 1000.0) / 1000.0


class ReproducibleASCWriter(can.ASCWriter):
    """python-can's ASC writer, with the header's date taken from the first frame.

    ``can.ASCWriter`` writes ``date <now>`` when it opens the file. This writer discards that
    header and writes the same three lines when the first event arrives, dated with the log's
    start (:func:`log_start` of its timestamp; local time, as python-can's ``Begin
    Triggerblock`` line and ``ASCReader`` use), or with t = 0 when the log stays empty.
    """

    def __init__(self, file: Any, **kwargs: Any) -> None:
        super().__init__(file, **kwargs)
        self.file.seek(0)
        self.file.truncate()
        self._dated = False

    def _format_header_datetime(self, dt: datetime) -> str:
        return dt.strftime(self.FORMAT_DATE.format(f"{dt.microsecond // 1000:03d}"))

    def _write_date(self, timestamp: float) -> None:
        self._dated = True
        date = self._format_header_datetime(datetime.fromtimestamp(timestamp))
        self.file.write(f"date {date}\nbase hex  timestamps absolute\ninternal events logged\n")

    def log_event(self, message: str, timestamp: float | None = None) -> None:
        if not self._dated:
            start = log_start(timestamp or 0.0)
            self._write_date(start)
            # what python-can's writer does at its first event, from the log's start
            self.started = self.last_timestamp = start
            date = self._format_header_datetime(datetime.fromtimestamp(start))
            self.file.write(f"Begin Triggerblock {date}\n")
            self.header_written = True
            super().log_event("Start of measurement", start)
        super().log_event(message, timestamp)

    def stop(self) -> None:
        if not self._dated and not self.file.closed:
            self._write_date(0.0)
        super().stop()


#: [s] of wall time between two flushes of a real-time log: a crash loses at most that much.
FLUSH_INTERVAL = 0.5


def flush_writer(writer: can.io.generic.MessageWriter) -> None:
    """Write what ``writer`` buffers to its file and the file to the OS: for a BLF writer the
    buffered objects as containers (python-can writes one only when 128 KiB are buffered) and
    the file header as :meth:`can.BLFWriter.stop` would write it, so that a reader finds the
    start time, size and counts of the file up to here."""
    if isinstance(writer, can.BLFWriter):
        while writer._buffer_size:  # each call writes one container of at most 128 KiB
            writer._flush()
        end = writer.file.tell()
        writer.file.seek(0)
        writer._write_header(end)
        writer.file.seek(end)
    if isinstance(writer, FileIOMessageWriter):  # every format of FORMATS
        writer.file.flush()


def log_path(path: str | Path) -> Path:
    """The file a recorder of ``path`` writes: ``path``, with ``.blf`` appended when it has no
    suffix."""
    path = Path(path)
    return path.with_suffix(FORMATS[0]) if not path.suffix else path


def _open_writer(path: Path) -> can.io.generic.MessageWriter:
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise LogFormatError(
            f"log file {str(path)!r}: unknown format {suffix!r}, expected one of {FORMATS}"
        )
    if suffix == ".asc":
        return ReproducibleASCWriter(path)
    if suffix == ".mf4":
        from hil.can.mf4 import ReproducibleMF4Writer

        return ReproducibleMF4Writer(path, log_start)
    # python-can's writer of the suffix, as can.Logger would pick it (which reads every
    # installed package's entry points on each call, for writer plugins: 3 ms and more)
    return _WRITERS[suffix](path)


_WRITERS: dict[str, type[can.io.generic.MessageWriter]] = {
    ".blf": can.BLFWriter,
    ".log": can.CanutilsLogWriter,
    ".csv": can.CSVWriter,
}


class Recorder(can.Listener):
    """Write every frame it is given to a log file; count frames; measure the bus load.

    Parameters
    ----------
    path : str or Path
        Log file; the suffix picks the format (:data:`FORMATS`), ``.blf`` when it has none
        (:func:`log_path`). Missing parent directories are made; an existing file is
        overwritten (``hil record`` and ``hil node --log`` refuse both first).
    channel_name : str
        Logical channel written for every frame (``"can0"`` is channel 1 in BLF and ASC).
    codec : Codec, optional
        For the message names of :attr:`counts` (the packaged DBC by default).
    bitrate : int, optional [bit/s]
        Bit rate of the bus-load meter; the DBC's ``Baudrate`` by default.
    flush_interval : float, optional [s]
        Wall time between two flushes of the file (:meth:`flush_if_due`); None (the default)
        leaves buffering to the writer until :meth:`stop`, as a lockstep log needs.

    Attributes
    ----------
    path : Path
        The file written (with ``.blf`` appended when the given path had no suffix).
    counts : Counter of str
        Frames per DBC message name; ids not in the DBC count as ``"unknown"``.
    frames : int
        Frames written.
    busload : BusLoadMeter
    """

    def __init__(
        self,
        path: str | Path,
        channel_name: str = "can0",
        codec: Codec | None = None,
        bitrate: int | None = None,
        flush_interval: float | None = None,
    ) -> None:
        path = log_path(path)
        codec = Codec() if codec is None else codec
        if path.suffix.lower() in FORMATS:
            path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = _open_writer(path)
        self.path = path
        self.channel_name = channel_name
        self.counts: Counter[str] = Counter()
        self.frames = 0
        self.busload = BusLoadMeter(codec.bitrate if bitrate is None else bitrate)
        self._names = {info.frame_id: info.name for info in codec.messages}
        # what each frame's channel is set to while it is written: the BLF and ASC writers
        # number the channel (channel2int of the name, then + 1), so hand them that number
        numbered = isinstance(self._writer, (can.BLFWriter, can.ASCWriter))
        number = channel2int(channel_name) if numbered else None
        if number is not None and not 0 <= number < 65535:
            self._writer.stop()
            raise LogFormatError(
                f"log channel {channel_name!r} would be {path.suffix} channel {number + 1}; "
                "that format numbers channels 1..65535 (use a name such as 'can0' or 'vcan1')"
            )
        if path.suffix.lower() == ".mf4" and not 0 <= (channel2int(channel_name) or 0) < 256:
            self._writer.stop()
            raise LogFormatError(
                f"log channel {channel_name!r} would be MF4 bus channel "
                f"{channel2int(channel_name)}; MF4 numbers channels 0..255 (e.g. 'can0')"
            )
        self._frame_channel: str | int | None = number if numbered else channel_name
        self._closed = False
        self.flush_interval = flush_interval
        self._next_flush = math.inf if flush_interval is None else time.monotonic()
        # frames come from a notifier's thread while the owner flushes (hil record)
        self._lock = threading.Lock()

    def on_message_received(self, msg: can.Message) -> None:
        """Write one frame (after :meth:`stop` frames are refused with :class:`LogFormatError`)."""
        with self._lock:
            if self._closed:
                raise LogFormatError(
                    f"log file {str(self.path)!r} is closed: cannot record a frame"
                )
            name = (
                "unknown" if msg.is_extended_id else self._names.get(msg.arbitration_id, "unknown")
            )
            self.counts[name] += 1
            self.frames += 1
            self.busload.add(msg)
            if self.frames == 1 and isinstance(self._writer, can.BLFWriter):
                self._writer.start_timestamp = log_start(msg.timestamp)
            channel = msg.channel
            msg.channel = self._frame_channel
            try:
                self._writer.on_message_received(msg)
            finally:
                msg.channel = channel

    def flush(self) -> None:
        """Write every frame recorded so far to the file (:func:`flush_writer`), so that it
        survives the process being killed; nothing after :meth:`stop`."""
        with self._lock:
            if not self._closed:
                flush_writer(self._writer)

    def flush_if_due(self) -> None:
        """:meth:`flush` when ``flush_interval`` [s] of wall time has passed since the last one
        (never without a ``flush_interval``)."""
        interval = self.flush_interval
        if interval is not None and time.monotonic() >= self._next_flush:
            self._next_flush = time.monotonic() + interval
            self.flush()

    def stop(self) -> None:
        """Flush and close the file; calling it again does nothing."""
        with self._lock:
            if not self._closed:
                self._closed = True
                self._writer.stop()

    close = stop

    def __enter__(self) -> Recorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.stop()
