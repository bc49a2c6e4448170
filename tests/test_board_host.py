"""The host's side of botlab's board image (docs/mbot.md, "botlab's board
topics"): the decoder reads BOTLAB_STATUS (240) besides the stock topics, the
link announces the board's version and keeps its status for --json, and
`calibrate --to-board` sends BOTLAB_CALIBRATION (241) and reads the answer in
the board's status counters.  No emulator: a fake board answers through the
real frame codec (the C pack / unpack the image runs)."""

from __future__ import annotations

import math
import struct
from collections import Counter

import pytest

from botlab import _core
from botlab.calibration.fit import LineFit
from botlab.calibration.store import Calibration, Polarity
from botlab.cli import app
from botlab.core.drive import preset_gains
from botlab.mbot import frame, link as link_module
from botlab.mbot.board_calibration import calibration_payload, wheel_gains, write_to_board
from botlab.mbot.board_status import board_summary, version_line
from botlab.mbot.frame import FrameDecoder, encode, encode_frame
from botlab.mbot.link import Link, LinkLosses, report_losses
from botlab.robot.profile import load_profile

PROFILE = load_profile("mbot-105")
COUNTER_NAMES = list(frame.COUNTERS)  # BOTLAB_MBOT_COUNTERS order: the status carries them so


def status_fields(**changes) -> dict:
    """A status whose every field has its own value, so a field read from the
    wrong offset shows."""
    fields = {
        "utime": 1_234_567_890_123, "version": (0, 1, 0), "commit": "0c24126a",
        "passes": 220_000, "overruns": 3, "max_pass_us": 310,
        "decoder": {name: 11 + k for k, name in enumerate(COUNTER_NAMES)},
        "refused": 5, "ignored": 6, "last_refused_topic": 214, "last_refusal": 2,
        "calibrations_accepted": 1, "calibrations_refused": 0, "persist_failures": 0,
        "link_up": True, "stopped_by": 4, "drive_mode": 255, "calibration_source": 1,
        "watchdog_reset": False, "battery_v": 11.75,
    }
    fields.update(changes)
    return fields


def documented_bytes(f: dict) -> bytes:
    """The status as mbot_board.h's comment lays it out, packed by struct:
    an independent reading of the layout the C side packs."""
    return struct.pack("<q3B8s3I7I2IHB3I5Bf", f["utime"], *f["version"], f["commit"].encode().ljust(8, b"\0"),
                       f["passes"], f["overruns"], f["max_pass_us"], *(f["decoder"][n] for n in COUNTER_NAMES),
                       f["refused"], f["ignored"], f["last_refused_topic"], f["last_refusal"],
                       f["calibrations_accepted"], f["calibrations_refused"], f["persist_failures"],
                       int(f["link_up"]), f["stopped_by"], f["drive_mode"], f["calibration_source"],
                       int(f["watchdog_reset"]), f["battery_v"])


# --- the decoder -----------------------------------------------------------

def test_the_board_topics_are_their_own_table_and_the_stock_one_stays_13():
    assert len(frame.TOPICS) == 13 and "BOTLAB_STATUS" not in frame.TOPICS
    assert [(t.id, t.channel, t.size, t.direction) for t in frame.BOARD_TOPICS.values()] == [
        (240, "BOTLAB_STATUS", 91, "board-to-host"), (241, "BOTLAB_CALIBRATION", 60, "host-to-board")]
    assert frame.BOARD_TOPICS_BY_ID[240] is frame.BOARD_TOPICS["BOTLAB_STATUS"]


def test_the_c_side_packs_the_status_as_its_header_documents():
    fields = status_fields()
    assert struct.calcsize("<q3B8s3I7I2IHB3I5Bf") == 91
    assert _core.mbot_status_pack(fields) == documented_bytes(fields)


def test_the_decoder_returns_the_status_the_board_packs_among_stock_frames():
    fields = status_fields()
    odometry = {"utime": 5, "x": 1.0, "y": 0.0, "theta": 0.5}
    stream = (encode("MBOT_ODOMETRY", odometry) + encode_frame(240, documented_bytes(fields))
              + encode("MBOT_ODOMETRY", odometry))
    decoder = FrameDecoder()
    out = []
    for k in range(0, len(stream), 7):  # any chunking
        out += decoder.feed(stream[k:k + 7])
    assert [channel for channel, _ in out] == ["MBOT_ODOMETRY", "BOTLAB_STATUS", "MBOT_ODOMETRY"]
    status = out[1][1]
    assert status == {**fields, "version": (0, 1, 0)}
    assert decoder.counters["dropped_wrong_size"] == decoder.counters["dropped_unknown_topic"] == 0


@pytest.mark.parametrize("size", [0, 90, 92])
def test_a_status_of_the_wrong_size_is_dropped_as_a_wrong_size(size):
    decoder = FrameDecoder()
    data = (documented_bytes(status_fields()) * 2)[:size]
    assert decoder.feed(encode_frame(240, data) + encode("MBOT_TIMESYNC", {"utime": 7})) == [
        ("MBOT_TIMESYNC", {"utime": 7})]
    assert decoder.counters["dropped_wrong_size"] == 1
    assert decoder.counters["dropped_unknown_topic"] == 0


def test_an_unknown_id_next_to_the_board_topics_is_still_unknown():
    decoder = FrameDecoder()
    assert decoder.feed(encode_frame(242, b"\x00" * 91) + encode_frame(239, b"")) == []
    assert decoder.counters["dropped_unknown_topic"] == 2
    assert decoder.counters["dropped_wrong_size"] == 0


def test_a_status_with_a_bad_checksum_is_dropped_as_one():
    decoder = FrameDecoder()
    data = bytearray(encode_frame(240, documented_bytes(status_fields())))
    data[-1] ^= 0xFF
    assert decoder.feed(bytes(data)) == []
    assert decoder.counters["dropped_bad_checksum"] == 1


def test_non_printable_commit_bytes_read_as_question_marks_and_a_nan_battery_stays_nan():
    raw = bytearray(documented_bytes(status_fields(battery_v=float("nan"))))
    raw[11:19] = b"ab\x01\xffcd\0\0"  # after utime (8) and version (3)
    (channel, status), = FrameDecoder().feed(encode_frame(240, bytes(raw)))
    assert channel == "BOTLAB_STATUS" and status["commit"] == "ab??cd"
    assert math.isnan(status["battery_v"])


def test_the_calibration_encodes_to_its_60_bytes_and_reads_back():
    payload = calibration_payload(fitted_calibration(), PROFILE)
    data = encode("BOTLAB_CALIBRATION", payload)
    assert data[5:7] == bytes([241, 0]) and len(data) == 60 + frame.OVERHEAD_BYTES
    (channel, back), = FrameDecoder().feed(data)
    assert channel == "BOTLAB_CALIBRATION"
    assert back["polarity"] == payload["polarity"]
    assert back["left"]["reverse"]["slope"] == pytest.approx(payload["left"]["reverse"]["slope"], rel=1e-7)


def test_a_calibration_with_a_polarity_not_one_is_refused_on_encoding():
    payload = calibration_payload(fitted_calibration(), PROFILE)
    payload["polarity"]["left_motor"] = 0
    with pytest.raises(ValueError, match="left_motor"):
        encode("BOTLAB_CALIBRATION", payload)
    with pytest.raises(ValueError, match="unknown MBot channel 'BOTLAB_NOPE'"):
        encode("BOTLAB_NOPE", {})


# --- the calibration's payload ---------------------------------------------

def _fit(slope: float, intercept: float) -> LineFit:
    return LineFit(slope=slope, intercept=intercept, r2=0.999, n_points=10, deadband_duty=intercept)


def fitted_calibration(gains=None) -> Calibration:
    lines = {"left": {"forward": _fit(1.25, 0.0625), "reverse": _fit(1.5, -0.125)},
             "right": {"forward": _fit(1.75, 0.03125), "reverse": _fit(2.0, -0.09375)}}
    return Calibration(lines=lines, polarity=Polarity(left_encoder=-1, right_encoder=1, left_motor=1, right_motor=-1),
                       gains=gains)


def test_the_payload_carries_the_lines_polarities_and_the_presets_wheel_gains():
    payload = calibration_payload(fitted_calibration(), PROFILE)
    assert payload["left"] == {"forward": {"slope": 1.25, "intercept": 0.0625},
                               "reverse": {"slope": 1.5, "intercept": -0.125}}
    assert payload["right"] == {"forward": {"slope": 1.75, "intercept": 0.03125},
                                "reverse": {"slope": 2.0, "intercept": -0.09375}}
    assert payload["polarity"] == {"left_encoder": -1, "right_encoder": 1, "left_motor": 1, "right_motor": -1}
    # no tuned gains: the profile's preset (mbot-105: heading-hold, wheel loops kp 1.2 ki 16 kd 0.001)
    assert PROFILE.control.gains_preset == "heading-hold"
    for side in ("left", "right"):
        assert payload["gains"][side] == pytest.approx({"kp": 1.2, "ki": 16.0, "kd": 0.001}, rel=1e-6)
    assert wheel_gains(fitted_calibration(), PROFILE)[2] == "preset heading-hold"


def test_the_payload_takes_the_calibrations_own_gains_when_it_has_some():
    from dataclasses import replace

    base = preset_gains("heading-hold")
    gains = replace(base, left_wheel=replace(base.left_wheel, kp=0.5, ki=2.0, kd=0.0),
                    right_wheel=replace(base.right_wheel, kp=0.75, ki=3.0, kd=0.25))
    payload = calibration_payload(fitted_calibration(gains), PROFILE)
    assert payload["gains"] == {"left": {"kp": 0.5, "ki": 2.0, "kd": 0.0},
                                "right": {"kp": 0.75, "ki": 3.0, "kd": 0.25}}
    assert wheel_gains(fitted_calibration(gains), PROFILE)[2] == "calibration"


# --- a fake board on the real codec -------------------------------------------

class FakeBoard:
    """A Transport whose other end is a botlab board as far as its status
    goes: every receive() is one status (or, stock, an ENCODERS frame only),
    through encode and the FrameDecoder; a BOTLAB_CALIBRATION sent is decoded
    and answered as `answer` says: "accept", "refuse", "persist-fail",
    "ignore" (counters never move) or "stock" (no status ever)."""

    def __init__(self, answer: str) -> None:
        self.name = "serial:/dev/fake"
        self.dropped: Counter = Counter()
        self.answer = answer
        self.decoder = FrameDecoder()
        self.status = status_fields(calibrations_accepted=0, calibration_source=0)
        self.received: list[tuple[str, dict]] = []
        self.statuses_sent = 0
        self._after_accept = False

    def send(self, channel, fields) -> None:
        for message in self.decoder.feed(encode(channel, fields)):
            self.received.append(message)
            if message[0] == "BOTLAB_CALIBRATION":
                self._on_calibration()

    def _on_calibration(self) -> None:
        s = self.status
        if self.answer in ("accept", "persist-fail"):
            s.update(calibrations_accepted=s["calibrations_accepted"] + 1, calibration_source=2)
            self._after_accept = self.answer == "persist-fail"
        elif self.answer == "refuse":
            s.update(calibrations_refused=s["calibrations_refused"] + 1, last_refusal=6, refused=s["refused"] + 1)

    def receive(self, timeout_s: float = 0.0):
        self.status["utime"] += 100_000
        self.status["passes"] += 22
        if self.answer == "stock":
            data = encode("MBOT_TIMESYNC", {"utime": self.status["utime"]})  # anything stock
        else:
            data = encode("BOTLAB_STATUS", self.status)
            self.statuses_sent += 1
            if self._after_accept:  # the FRAM write, a pass after the accept, fails
                self.status["persist_failures"] += 1
                self._after_accept = False
        return FrameDecoder().feed(data)

    def close(self) -> None:
        pass


def fake_link(answer: str) -> tuple[Link, FakeBoard]:
    board = FakeBoard(answer)
    link = Link(board, send_timesync=False)
    return link, board


def test_accepted_when_the_accepted_count_grows(capsys):
    link, board = fake_link("accept")
    payload = calibration_payload(fitted_calibration(), PROFILE)
    answer = write_to_board(link, payload, timeout_s=3.0)
    link.close()
    assert answer["accepted"] is True and answer["outcome"] == "accepted"
    assert answer["calibration_source"] == "botlab-fram" and answer["calibrations_accepted"] == 1
    (channel, sent), = [m for m in board.received if m[0] == "BOTLAB_CALIBRATION"]
    assert sent["polarity"] == payload["polarity"] and sent["gains"]["left"]["ki"] == 16.0
    assert sent["right"]["forward"] == {"slope": 1.75, "intercept": 0.03125}  # float32-exact numbers
    # the baseline, the accepting status and one after it (the FRAM write had its pass)
    assert board.statuses_sent == 3
    assert capsys.readouterr().err.count("botlab: the board runs botlab-mbot 0.1.0 (commit 0c24126a)") == 1


def test_refused_names_the_boards_reason():
    link, _ = fake_link("refuse")
    answer = write_to_board(link, calibration_payload(fitted_calibration(), PROFILE), timeout_s=3.0)
    link.close()
    assert answer["accepted"] is False and answer["outcome"] == "refused"
    assert answer["last_refusal"] == "calibration"
    assert "refused the calibration (last refusal: calibration)" in answer["message"]


def test_a_failed_fram_write_after_the_accept_is_a_failure():
    link, _ = fake_link("persist-fail")
    answer = write_to_board(link, calibration_payload(fitted_calibration(), PROFILE), timeout_s=3.0)
    link.close()
    assert answer["accepted"] is False and answer["outcome"] == "persist-failed"
    assert "could not write it to its FRAM (persist_failures 1)" in answer["message"]


def test_a_board_whose_counters_never_move_did_not_answer():
    link, _ = fake_link("ignore")
    answer = write_to_board(link, calibration_payload(fitted_calibration(), PROFILE), timeout_s=0.3)
    link.close()
    assert answer["accepted"] is False and answer["outcome"] == "no-answer"
    assert "did not answer the calibration within 0.3 s" in answer["message"]


def test_a_stock_board_gets_no_calibration_and_is_named(capsys):
    link, board = fake_link("stock")
    answer = write_to_board(link, calibration_payload(fitted_calibration(), PROFILE), timeout_s=0.3)
    link.close()
    assert answer == {"accepted": False, "outcome": "no-status",
                      "message": "the board on serial:/dev/fake does not run botlab's firmware (no BOTLAB_STATUS)"}
    assert not [m for m in board.received if m[0] == "BOTLAB_CALIBRATION"]  # never sent
    assert capsys.readouterr().err == ""  # a stock board: no version line


# --- the link: the version line and --json -------------------------------------

def test_the_link_announces_the_first_status_once_and_keeps_the_last(capsys, monkeypatch):
    link, board = fake_link("ignore")
    for _ in range(3):
        link.receive(0.0)
    assert link.board_status["utime"] == board.status["utime"] and link.received["BOTLAB_STATUS"] == 3
    assert capsys.readouterr().err == "botlab: the board runs botlab-mbot 0.1.0 (commit 0c24126a)\n"
    losses = LinkLosses(received=10)
    monkeypatch.setattr(link_module, "_OPENED_LOSSES", [(link.name, losses)])
    monkeypatch.setattr(link_module, "_OPENED_LINKS", [link])
    link.losses = losses
    board_json = report_losses({"x": 1})["link"]["board"]
    link.close()
    assert board_json["version"] == "0.1.0" and board_json["commit"] == "0c24126a"
    assert board_json["calibration_source_name"] == "profile" and board_json["stopped_by_name"] == "no-command"
    assert board_json["passes"] == board.status["passes"]


def test_a_stock_board_adds_no_board_to_the_json(monkeypatch):
    link, _ = fake_link("stock")
    link.receive(0.0)
    monkeypatch.setattr(link_module, "_OPENED_LOSSES", [(link.name, link.losses)])
    monkeypatch.setattr(link_module, "_OPENED_LINKS", [link])
    result = report_losses({"x": 1})
    link.close()
    assert link.board_status is None and "board" not in result["link"]


def test_the_version_line_and_summary_of_an_unknown_code():
    status = status_fields(commit="", calibration_source=9, version=(1, 12, 3))
    assert version_line(status) == "botlab: the board runs botlab-mbot 1.12.3 (commit unknown)"
    assert board_summary(status)["calibration_source_name"] == "9"


# --- the CLI ---------------------------------------------------------------------

@pytest.mark.parametrize("spec", ["sim", "lcm"])
def test_to_board_without_a_serial_link_is_refused_before_the_robot_moves(tmp_path, capsys, spec):
    out = tmp_path / "c.toml"
    assert app.main(["calibrate", "--link", spec, "--out", str(out), "--to-board"]) == 2
    err = capsys.readouterr().err
    assert f"it needs --link serial:PATH, not --link {spec}" in err and "connecting" not in err
    assert not out.exists()


# --- a stock-protocol board on a real pseudo-terminal -------------------------------

def test_the_served_board_a_stock_protocol_one_is_named_and_keeps_its_link(tmp_path, capsys):
    """`botlab serve`'s board speaks the stock topics only: --to-board's
    exchange finds no status, sends nothing, and the link stays up (TIMESYNC
    went on: the board still publishes); a BOTLAB_CALIBRATION sent anyway is
    ignored by it, not refused."""
    from lockstep import lockstep_link

    with lockstep_link(tmp_path / "mbot_lcm") as (served, host):
        answer = write_to_board(host, calibration_payload(fitted_calibration(), PROFILE), timeout_s=0.5)
        assert answer["outcome"] == "no-status" and host.board_status is None
        encoders_before = host.received["MBOT_ENCODERS"]
        host.send("BOTLAB_CALIBRATION", calibration_payload(fitted_calibration(), PROFILE))
        for _ in range(3):
            host.receive(0.0)
        assert host.received["MBOT_ENCODERS"] > encoders_before
        assert served.board.ignored["BOTLAB_CALIBRATION"] == 1
    assert "runs botlab-mbot" not in capsys.readouterr().err


# --- the CLI's wiring, the robot the simulator and the board a fake -----------------

def _calibrate_against(monkeypatch, answer: str, tmp_path, *extra):
    """`botlab calibrate --link serial:/dev/fake --to-board`: the sweep on the
    simulator (the link's robots are tested in test_mbot_end_to_end), the
    board the fake."""
    import json

    from botlab.cli.commands import calibrate
    from botlab.sim.robot import sim_robot_factory

    link, board = fake_link(answer)
    monkeypatch.setattr(calibrate, "factory_for", lambda profile, args: sim_robot_factory(profile))
    monkeypatch.setattr(link_module, "last_opened_link", lambda: link)
    out = tmp_path / "c.toml"
    code = app.main(["calibrate", "--link", "serial:/dev/fake", "--out", str(out), "--to-board", *extra])
    link.close()
    return code, out, board, json


def test_calibrate_to_board_accepted(monkeypatch, tmp_path, capsys):
    code, out, board, json = _calibrate_against(monkeypatch, "accept", tmp_path, "--json")
    captured = capsys.readouterr()
    assert code == 0 and out.exists()
    to_board = json.loads(captured.out)["to_board"]
    assert to_board["accepted"] is True and to_board["calibration_source"] == "botlab-fram"
    assert to_board["gains_source"] == "preset heading-hold"
    from botlab.calibration.store import load_calibration

    written = load_calibration(out)
    (_, sent), = [m for m in board.received if m[0] == "BOTLAB_CALIBRATION"]
    for side in ("left", "right"):
        for direction in ("forward", "reverse"):
            assert sent[side][direction]["slope"] == pytest.approx(written.lines[side][direction].slope, rel=1e-6)
            assert sent[side][direction]["intercept"] == pytest.approx(
                written.lines[side][direction].intercept, rel=1e-6, abs=1e-7)


def test_calibrate_to_board_says_so_without_json(monkeypatch, tmp_path, capsys):
    code, _, _, _ = _calibrate_against(monkeypatch, "accept", tmp_path)
    assert code == 0 and "wrote the calibration to the board's FRAM" in capsys.readouterr().err


def test_calibrate_to_a_stock_board_exits_1_with_the_file_written(monkeypatch, tmp_path, capsys):
    code, out, _, _ = _calibrate_against(monkeypatch, "stock", tmp_path)
    assert code == 1 and out.exists()
    assert ("the board on serial:/dev/fake does not run botlab's firmware (no BOTLAB_STATUS): the calibration "
            "file was written, the board was not changed") in capsys.readouterr().err


def test_calibrate_to_a_refusing_board_exits_1_naming_the_refusal(monkeypatch, tmp_path, capsys):
    code, out, _, json = _calibrate_against(monkeypatch, "refuse", tmp_path, "--json")
    captured = capsys.readouterr()
    assert code == 1 and out.exists()
    assert "refused the calibration (last refusal: calibration)" in captured.err
    assert json.loads(captured.out)["to_board"]["outcome"] == "refused"


def test_the_fram_block_of_a_payload_reads_back_and_a_flipped_byte_is_no_block():
    """mbot_fram_botlab_block takes the payload's nested dict (it looked the
    full path, "left.forward.slope", up in the leaf table before)."""
    payload = calibration_payload(fitted_calibration(), PROFILE)
    block = _core.mbot_fram_botlab_block(payload)
    assert len(block) == 72 and block[:4] == b"BLCB"
    back = _core.mbot_fram_botlab_parse(block)
    assert back["left"] == payload["left"] and back["right"] == payload["right"]  # float32-exact lines
    assert back["polarity"] == payload["polarity"]
    assert back["gains"]["left"]["kp"] == struct.unpack("<f", struct.pack("<f", 1.2))[0]
    flipped = bytearray(block)
    flipped[20] ^= 0x01
    assert _core.mbot_fram_botlab_parse(bytes(flipped)) is None
    with pytest.raises(ValueError, match=r"calibration\.left\.forward\.slope: missing"):
        _core.mbot_calibration_pack({**payload, "left": {"forward": {}, "reverse": payload["left"]["reverse"]}})
