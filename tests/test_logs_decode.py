"""Decoding logs with the DBC: globs select Message.Signal names, every value prints as its exact
raw step, frames not in the DBC are counted, CSV has one column per selected signal; and the
plot draws one subplot per unit from the same decoded values."""

import csv
import io
import os
import re
from decimal import Decimal

import can
import matplotlib.image
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hil.can.codec import Codec
from hil.can.recorder import Recorder
from hil.cli.main import main
from hil.errors import ProtocolError
from hil.logs.decode import Decoder, SignalSelection, format_frame, valid, write_csv
from hil.logs.signal_plots import collect, plot_signals, unit_groups

CODEC = Codec()


def _keys(patterns):
    return [c.key for c in SignalSelection(CODEC, patterns).columns]


def test_globs_select_message_signal_names_in_dbc_order():
    assert _keys(["WheelFeedback.*"]) == [
        "WheelFeedback.SpeedLeft", "WheelFeedback.SpeedRight",
        "WheelFeedback.EncoderLeft", "WheelFeedback.EncoderRight",
    ]  # fmt: skip
    assert _keys(["*.E?"]) == ["TrackerStatus.E1", "TrackerStatus.E2", "TrackerStatus.E3"]
    # several globs: their union, still in DBC order; matching is case-sensitive
    assert _keys(["TrackerStatus.E1", "WheelSpeedCmd.Enable"]) == [
        "WheelSpeedCmd.Enable", "TrackerStatus.E1",
    ]  # fmt: skip
    every = _keys(["*"])
    assert len(every) == sum(len(info.signals) for info in CODEC.messages)
    with pytest.raises(ProtocolError, match=re.escape("no DBC signal matches 'wheelfeedback.*'")):
        SignalSelection(CODEC, ["wheelfeedback.*"])


def _raw_signal(message, signal):
    """A strategy of values on the raw grid of ``message.signal`` within its DBC range."""
    sig = CODEC.db.get_message_by_name(message).get_signal_by_name(signal)
    scale, offset = Decimal(repr(float(sig.scale))), Decimal(repr(float(sig.offset)))
    lo = int((Decimal(repr(float(sig.minimum))) - offset) / scale)
    hi = int((Decimal(repr(float(sig.maximum))) - offset) / scale)
    return st.integers(lo, hi).map(lambda raw: raw * scale + offset)


@pytest.mark.parametrize("message", ["WheelFeedback", "PoseMeasurement", "MotorStatus",
                                     "TrackerStatus"])  # fmt: skip
def test_each_value_prints_as_exactly_its_raw_step(message):
    info = CODEC.info(message)
    names = [s for s in info.signals if s not in ("AliveCounter", "Crc")]
    selection = SignalSelection(CODEC, [f"{message}.*"])
    columns = {c.signal: c for c in selection.of(message)}

    @given(st.fixed_dictionaries({name: _raw_signal(message, name) for name in names}))
    def check(exact):
        signals = {name: float(value) for name, value in exact.items()}
        if info.protected:
            signals.update(AliveCounter=0, Crc=0)
        data = CODEC.encode(message, signals)
        frame = can.Message(timestamp=1.5, arbitration_id=info.frame_id, data=data,
                            is_extended_id=False)  # fmt: skip
        (decoded,) = Decoder(CODEC, selection).decode([frame])
        for name, value in exact.items():
            assert Decimal(columns[name].format(decoded.values[name])) == value

    check()


def _frames():
    wheels = {"SpeedLeft": 1.234, "SpeedRight": -0.5, "EncoderLeft": 42, "EncoderRight": 65535}
    feedback = CODEC.encode("WheelFeedback", wheels)
    status = CODEC.encode("TrackerStatus", {"E1": 0.012, "E2": -0.003, "E3": 0.5, "RefTime": 2.5,
                                            "Saturated": 0, "Degraded": 1})  # fmt: skip
    return [
        can.Message(timestamp=0.01, arbitration_id=0x110, data=feedback, is_extended_id=False),
        can.Message(timestamp=0.02, arbitration_id=0x7FF, data=b"\x01", is_extended_id=False),
        can.Message(timestamp=0.02, arbitration_id=0x300, data=status, is_extended_id=False),
        can.Message(timestamp=0.03, arbitration_id=0x110, data=b"\x00\x01", is_extended_id=False),
        can.Message(timestamp=0.04, arbitration_id=0x1ABCDE, data=b"", is_extended_id=True),
        can.Message(timestamp=0.05, arbitration_id=0x110, data=feedback, is_extended_id=False),
    ]


def test_decoder_keeps_selected_signals_and_counts_what_it_cannot_decode():
    decoder = Decoder(CODEC, SignalSelection(CODEC, ["WheelFeedback.Speed*", "*.E1"]))
    out = list(decoder.decode(_frames()))
    assert [(f.timestamp, type(f).__name__) for f in out] == [
        (0.01, "DecodedFrame"), (0.02, "DecodedFrame"), (0.03, "ForeignFrame"),
        (0.05, "DecodedFrame"),
    ]  # fmt: skip
    assert out[0].values == pytest.approx({"SpeedLeft": 1.234, "SpeedRight": -0.5})
    assert out[1].values == pytest.approx({"E1": 0.012})
    assert (decoder.frames, decoder.decoded) == (6, 3)
    assert decoder.foreign == {"extended": 1, "not in the DBC": 1, "length": 1}
    assert decoder.counts() == (
        "6 frames, 3 decoded, 1 with an extended id (ids 0x1ABCDE), 1 not in the DBC (ids "
        "0x7FF), 1 of the wrong length (WheelFeedback 1)"
    )
    assert format_frame(out[0]) == (
        "    0.010000 WheelFeedback    SpeedLeft=1.234 rad/s SpeedRight=-0.500 rad/s"
    )
    # a frame on a selected message's id that is not one is shown as it is
    assert format_frame(out[2]) == (
        "    0.030000 0x110            [2] 00 01 -- 2 bytes on the id of WheelFeedback: not decoded"
    )


def test_csv_has_one_column_per_selected_signal_and_one_row_per_frame():
    selection = SignalSelection(CODEC, ["WheelFeedback.Encoder*", "TrackerStatus.RefTime"])
    out = io.StringIO()
    rows = write_csv(valid(Decoder(CODEC, selection).decode(_frames())), selection.columns, out)
    table = list(csv.reader(io.StringIO(out.getvalue())))
    assert rows == 3
    assert table == [
        ["t", "message", "WheelFeedback.EncoderLeft [ticks]", "WheelFeedback.EncoderRight [ticks]",
         "TrackerStatus.RefTime [s]"],
        ["0.01", "WheelFeedback", "42", "65535", ""],
        ["0.02", "TrackerStatus", "", "", "2.500"],
        ["0.05", "WheelFeedback", "42", "65535", ""],
    ]  # fmt: skip


@pytest.fixture
def log(tmp_path):
    path = tmp_path / "frames.log"  # candump keeps absolute times
    with Recorder(path, codec=CODEC) as recorder:
        for msg in _frames():
            recorder.on_message_received(msg)
    return path


def test_hil_decode_prints_a_line_per_frame_and_counts_on_stderr(log, capsys):
    assert main(["decode", str(log), "--signals", "WheelFeedback.EncoderLeft,*.RefTime"]) == 0
    out, err = capsys.readouterr()
    assert out.splitlines() == [
        "    0.010000 WheelFeedback    EncoderLeft=42 ticks",
        "    0.020000 TrackerStatus    RefTime=2.500 s",
        "    0.030000 0x110            [2] 00 01 -- 2 bytes on the id of WheelFeedback: not "
        "decoded",
        "    0.050000 WheelFeedback    EncoderLeft=42 ticks",
    ]
    assert err == (
        "6 frames, 3 decoded, 1 with an extended id (ids 0x1ABCDE), 1 not in the DBC (ids "
        "0x7FF), 1 of the wrong length (WheelFeedback 1)\n"
    )


def test_hil_decode_writes_csv(log, tmp_path, capsys):
    out = tmp_path / "signals.csv"
    assert main(["decode", str(log), "--signals", "*.SpeedLeft", "--csv", str(out)]) == 0
    table = list(csv.reader(out.open()))
    assert table[0] == ["t", "message", "WheelSpeedCmd.SpeedLeft [rad/s]",
                        "WheelFeedback.SpeedLeft [rad/s]"]  # fmt: skip
    assert [row[3] for row in table[1:]] == ["1.234", "1.234"]
    assert f"2 rows written to {out}" in capsys.readouterr().err


def test_plot_groups_signals_by_unit_and_draws_the_decoded_values(log, tmp_path, capsys):
    selection = SignalSelection(CODEC, ["WheelFeedback.*", "TrackerStatus.E?", "*.Degraded"])
    from hil.logs.reader import read_log

    series = collect(valid(Decoder(CODEC, selection).decode(read_log(log))))
    t, v = series["WheelFeedback.EncoderRight"]
    assert t.tolist() == [0.01, 0.05] and v.tolist() == [65535, 65535]
    assert series["TrackerStatus.E2"][1].tolist() == pytest.approx([-0.003])
    groups = unit_groups(selection.columns, series)
    assert groups == {
        "rad/s": ["WheelFeedback.SpeedLeft", "WheelFeedback.SpeedRight"],
        "ticks": ["WheelFeedback.EncoderLeft", "WheelFeedback.EncoderRight"],
        "m": ["TrackerStatus.E1", "TrackerStatus.E2"],
        "rad": ["TrackerStatus.E3"],
        "": ["TrackerStatus.Degraded"],
    }
    five = matplotlib.image.imread(plot_signals(series, selection.columns, tmp_path / "a.png"))
    one = {"TrackerStatus.E1": series["TrackerStatus.E1"]}
    single = matplotlib.image.imread(plot_signals(one, selection.columns, tmp_path / "b.png"))
    assert five.shape[0] > 2.5 * single.shape[0]  # one subplot per unit

    out = tmp_path / "plot.png"
    assert main(["plot", str(log), "--signals", "WheelFeedback.Speed*", "--out", str(out)]) == 0
    assert out.stat().st_size > 0
    assert capsys.readouterr().out.startswith(f"2 signals from 2 frames plotted to {out}")


def test_hil_decode_keeps_an_existing_csv_and_never_writes_over_its_log(log, tmp_path, capsys):
    out = tmp_path / "signals.csv"
    out.write_text("mine\n")
    assert main(["decode", str(log), "--csv", str(out)]) == 2
    assert out.read_text() == "mine\n"
    err = capsys.readouterr().err
    assert f"{out}: the CSV exists; choose another name, or add --force to overwrite it" in err
    assert main(["decode", str(log), "--csv", str(out), "--force"]) == 0
    assert out.read_text().startswith("t,message,")
    recorded = log.read_bytes()
    assert main(["decode", str(log), "--csv", str(log), "--force"]) == 2
    assert log.read_bytes() == recorded
    assert f"--csv {log}: is the file being read ({log}); choose another" in capsys.readouterr().err
    assert main(["decode", str(log), "--csv", os.devnull]) == 0  # a device is no file to keep
