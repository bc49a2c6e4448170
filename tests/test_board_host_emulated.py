"""The host against botlab's real board image, run by the rp2040js emulator
(firmware/emulator/run.mjs --pty-fd: CDC1 on a pseudo-terminal) and opened as
`--link serial:PTY` opens a board: the version line, the status, and the
calibration exchange judged by the image's own checks (docs/mbot.md,
"botlab's board topics").  The emulator runs the image at about 0.07 times
real time here, so these tests exchange a few statuses, not a sweep."""

from __future__ import annotations

import contextlib
import math
import os
import pty
import re
import shutil
import subprocess
import tty
from pathlib import Path

import pytest

from botlab.mbot.board_calibration import calibration_payload, write_to_board
from botlab.mbot.link import Link
from botlab.robot.profile import load_profile

ROOT = Path(__file__).resolve().parents[1]
ELF = ROOT / "build" / "firmware" / "botlab-mbot.elf"
RUN = ROOT / "firmware" / "emulator" / "run.mjs"
PROFILE = load_profile("mbot-105")
#: Wall time the emulated board may take to answer: at 0.07 times real time a
#: status (every 22 passes, 0.1 s of its clock) takes 1.5 s of wall time.
ANSWER_TIMEOUT_S = 10.0

# skipped without node or the image, as the emulator's own tests are; a
# missing node_modules fails, naming make emulator
pytestmark = pytest.mark.skipif(shutil.which("node") is None or not ELF.exists(),
                                reason="the board emulator needs node and the image (make emulator, make firmware)")


@contextlib.contextmanager
def emulated_board(tmp_path: Path, fram: Path | None = None):
    """A Link to the image on a pseudo-terminal, opened as --link serial:PTY
    opens it.  This process keeps both ends open: the slave, for node (a
    master whose slave no one holds reads EIO), and the master, which makes
    this process the port's board to open_serial's holder scan, as `botlab
    serve` is (botlab.board_emulator.serve_on_pty closes its master, so the
    scan takes its slave for another program's and refuses the port).  fram: the FRAM's
    512 bytes, loaded at boot (blank when the file does not exist) and saved
    back when the board stops."""
    if not (RUN.parent / "node_modules").is_dir():
        pytest.fail(f"no {RUN.parent / 'node_modules'}: make emulator")
    master, slave = pty.openpty()
    tty.setraw(slave)
    log = open(tmp_path / "emulator.log", "wb")
    fram_args = ["--fram", str(fram), "--fram-save"] if fram is not None else []
    proc = subprocess.Popen(["node", str(RUN), "--elf", str(ELF), "--pty-fd", str(master), "--battery-v", "12",
                             *fram_args],
                            pass_fds=(master,), stdout=subprocess.PIPE, stderr=log, cwd=ROOT)
    try:
        ready = proc.stdout.readline().decode()
        assert '"ready":true' in ready, f"the emulated board did not enumerate: {ready!r}"
        link = Link.open(f"serial:{os.ttyname(slave)}", connect_timeout_s=ANSWER_TIMEOUT_S)
        link.encoder_timeout_s = ANSWER_TIMEOUT_S
        try:
            yield link
        finally:
            link.close()
    finally:
        proc.terminate()  # the emulator saves the FRAM as it stops
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        finally:
            proc.stdout.close()
            os.close(slave)
            os.close(master)
            log.close()


def _first_status(link: Link) -> dict:
    import time

    deadline = time.monotonic() + ANSWER_TIMEOUT_S
    while link.board_status is None and time.monotonic() < deadline:
        link.receive(0.05)
    assert link.board_status is not None, "the image sent no BOTLAB_STATUS"
    return link.board_status


# first in the file: the module's board below is not up yet while it runs

@pytest.mark.xfail(strict=True, reason="the image's FRAM I/O is a stub (firmware/board/src/pins.rs fram_read and "
                                       "fram_write return Err): persist_failures 1, and a reboot reads no block")
def test_the_calibration_survives_a_reboot_in_the_boards_fram(tmp_path):
    """The exchange, then the board stopped (the emulator saves its FRAM) and
    booted again on it: its status says botlab's block (source 2), and the
    block holds the lines sent, to float32."""
    import struct

    from botlab import _core
    from test_board_host import fitted_calibration

    fram = tmp_path / "fram.bin"
    payload = calibration_payload(fitted_calibration(), PROFILE)
    with emulated_board(tmp_path, fram) as link:
        _first_status(link)
        answer = write_to_board(link, payload, ANSWER_TIMEOUT_S)
    assert answer["outcome"] == "accepted", answer
    start = _core.MBOT_FRAM_BOTLAB_ADDRESS
    block = _core.mbot_fram_botlab_parse(fram.read_bytes()[start:start + 72])
    assert block is not None, "no valid botlab block in the saved FRAM"
    f32 = lambda x: struct.unpack("<f", struct.pack("<f", x))[0]  # noqa: E731
    for side in ("left", "right"):
        for direction in ("forward", "reverse"):
            for key in ("slope", "intercept"):
                assert block[side][direction][key] == f32(payload[side][direction][key])
    assert block["polarity"] == payload["polarity"]
    with emulated_board(tmp_path, fram) as link:
        assert _first_status(link)["calibration_source"] == 2


@pytest.fixture(scope="module")
def board(tmp_path_factory):
    """One boot for the module (a boot and a status take 3 s of wall time):
    (link, its first status, what the link printed on stderr meanwhile)."""
    import io

    with emulated_board(tmp_path_factory.mktemp("emulated")) as link:
        printed = io.StringIO()
        with contextlib.redirect_stderr(printed):
            first = dict(_first_status(link))
        yield link, first, printed.getvalue()


def test_the_host_names_the_image_and_reads_its_status(board):
    _, status, printed = board
    assert re.fullmatch(r"botlab: the board runs botlab-mbot 0\.1\.0 \(commit [0-9a-f]{8}\)\n", printed), printed
    assert status["version"] == (0, 1, 0) and status["link_up"] is True
    assert status["calibration_source"] == 0  # a blank FRAM: the image's own config
    assert status["calibrations_accepted"] == status["calibrations_refused"] == 0
    assert math.isfinite(status["battery_v"])


def test_the_image_refuses_a_calibration_its_firmware_cannot_use(board):
    from test_board_host import fitted_calibration

    link, _, _ = board
    before = dict(link.board_status)
    payload = calibration_payload(fitted_calibration(), PROFILE)
    payload["left"]["forward"]["slope"] = math.nan
    answer = write_to_board(link, payload, ANSWER_TIMEOUT_S)
    assert answer["outcome"] == "refused" and answer["last_refusal"] == "calibration", answer
    assert answer["calibrations_refused"] == before["calibrations_refused"] + 1
    assert answer["calibrations_accepted"] == before["calibrations_accepted"]  # nothing changed
    assert link.board_status["calibration_source"] == before["calibration_source"]


def test_the_image_takes_the_calibrations_payload(board):
    from test_board_host import fitted_calibration

    link, _, _ = board
    before = dict(link.board_status)
    answer = write_to_board(link, calibration_payload(fitted_calibration(), PROFILE), ANSWER_TIMEOUT_S)
    # its own checks passed it and its firmware runs on it; whether the FRAM
    # write worked is the image's I/O's: accepted, or persist-failed
    assert answer["calibrations_accepted"] == before["calibrations_accepted"] + 1, answer
    assert answer["calibrations_refused"] == before["calibrations_refused"]
    assert answer["calibration_source"] == "botlab-fram"
    assert answer["outcome"] in ("accepted", "persist-failed")

