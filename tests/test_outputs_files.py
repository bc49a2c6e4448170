"""Every file botlab writes goes through the one atomic writer (botlab.atomic):
what stands at the target's name is never destroyed.  A symbolic link is kept
and the file it points to replaced; a device or a FIFO is written through and
stays what it was (issue 18: as root, `step --mcap /dev/null` made /dev/null a
53 KB regular file, and a symlink given to --mcap was replaced by a file).

A FIFO in tmp_path, read by a thread, stands in for a device: a rename would put
a regular file in its place just as it did to /dev/null, and no real device is
opened.  Each writer is tried: --mcap (the Foxglove recorder, which streams into
the writer as the command runs), --html, calibrate's --out, sim's --log, the
report directory, and AtomicFile itself.
"""

from __future__ import annotations

import os
import stat
import threading
from pathlib import Path

import pytest
from mcap.reader import make_reader

from botlab.atomic import AtomicFile, atomic_write_bytes
from botlab.cli.app import main

MCAP_MAGIC = b"\x89MCAP0\r\n"
STEP = ["step", "--controller", "frame-advanced", "--vx", "0.5", "--duration", "0.5"]

# command line, the output flag, what the file it writes starts with
WRITERS = [
    pytest.param([*STEP, "--mcap"], MCAP_MAGIC, id="step --mcap"),
    pytest.param(["sim", "--duration", "0.5", "--mcap"], MCAP_MAGIC, id="sim --mcap"),
    pytest.param([*STEP, "--html"], b"<!DOCTYPE html>", id="step --html"),
    pytest.param(["calibrate", "--out"], b"[meta]", id="calibrate --out"),
    pytest.param(["sim", "--duration", "0.5", "--log"], b"time_s,", id="sim --log"),
]


def listing(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


@pytest.mark.parametrize("argv, magic", WRITERS)
def test_a_symlinked_output_keeps_its_link_and_replaces_the_file_it_points_to(tmp_path, capsys, argv, magic):
    real = tmp_path / "real"
    real.write_bytes(b"old content")
    link = tmp_path / "link"
    link.symlink_to(real)
    assert main([*argv, str(link)]) == 0, capsys.readouterr().err
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_bytes().startswith(magic)
    assert listing(tmp_path) == ["link", "real"]  # no temporary left beside either


@pytest.mark.parametrize("argv, magic", WRITERS)
def test_a_fifo_output_is_written_through_and_stays_a_fifo(tmp_path, capsys, argv, magic):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received: list[bytes] = []

    def read() -> None:
        with open(fifo, "rb") as stream:
            received.append(stream.read())

    reader = threading.Thread(target=read, daemon=True)  # a regression must not hang the suite
    reader.start()
    code = main([*argv, str(fifo)])
    err = capsys.readouterr().err
    if code == 0 and reader.is_alive():
        reader.join(timeout=30)
    if reader.is_alive():  # nothing was written through: unblock the reader before failing
        with open(fifo, "wb"):
            pass
        reader.join(timeout=5)
    assert code == 0, err
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode), "the FIFO was replaced"
    assert received and received[0].startswith(magic)
    assert listing(tmp_path) == ["pipe"]


def test_an_mcap_written_through_a_fifo_is_the_whole_recording(tmp_path, capsys):
    """What came out of the pipe is a complete MCAP (summary and all), the same
    bytes as the recording written to a regular file (the simulator is
    deterministic, and the recording holds no clock)."""
    regular = tmp_path / "regular.mcap"
    assert main([*STEP, "--mcap", str(regular)]) == 0
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received: list[bytes] = []

    def read() -> None:
        with open(fifo, "rb") as stream:
            received.append(stream.read())

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    assert main([*STEP, "--mcap", str(fifo)]) == 0
    reader.join(timeout=30)
    capsys.readouterr()
    assert received == [regular.read_bytes()]
    (tmp_path / "copy.mcap").write_bytes(received[0])
    with open(tmp_path / "copy.mcap", "rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.statistics.message_count > 100


def test_a_report_directory_behind_a_symlink_keeps_the_link(tmp_path):
    from botlab.report import write_report
    from botlab.report.sample import sample_run

    real = tmp_path / "reports" / "today"
    real.mkdir(parents=True)
    link = tmp_path / "report"
    link.symlink_to(real, target_is_directory=True)
    index = write_report(sample_run(), link)
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert index == link / "index.html" and index.resolve() == real / "index.html"  # named as the user gave it
    assert (real / "run.json").is_file() and (real / "metrics.json").is_file()
    assert listing(tmp_path) == ["report", "reports"] and listing(tmp_path / "reports") == ["today"]


# --- AtomicFile, the writer all of them share -----------------------------------------------------------

def test_atomic_file_commits_whole_or_leaves_the_old_file(tmp_path):
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    output = AtomicFile(target)
    output.file.write(b"new, ")
    assert target.read_bytes() == b"old"  # nothing shows until the commit
    assert output.temporary.parent == tmp_path and output.temporary.name.startswith(".out.bin.")
    output.file.write(b"whole")
    assert output.commit() == target
    assert target.read_bytes() == b"new, whole" and listing(tmp_path) == ["out.bin"]
    with pytest.raises(ValueError, match="already committed"):
        output.commit()

    again = AtomicFile(target)
    again.file.write(b"half")
    again.discard()
    assert target.read_bytes() == b"new, whole" and listing(tmp_path) == ["out.bin"]


def test_atomic_file_takes_a_temporary_written_by_another_writer_by_name(tmp_path):
    """The MCAP recorder hands the temporary's name to the SDK's own writer."""
    target = tmp_path / "run.mcap"
    output = AtomicFile(target)
    output.file.close()
    output.temporary.write_bytes(b"written by name")
    output.commit()
    assert target.read_bytes() == b"written by name" and listing(tmp_path) == ["run.mcap"]


def test_atomic_file_as_a_context_discards_on_an_interrupt(tmp_path):
    target = tmp_path / "x"
    with pytest.raises(KeyboardInterrupt):
        with AtomicFile(target) as output:
            output.file.write(b"partial")
            raise KeyboardInterrupt
    assert listing(tmp_path) == []


def test_a_device_target_gets_its_temporary_outside_the_devices_folder(tmp_path):
    """A FIFO (as /dev/null) is not replaced, and no temporary is made beside
    it (for a device that would be a stray file in /dev)."""
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    output = AtomicFile(fifo)
    try:
        assert output.through and output.temporary.parent != tmp_path
    finally:
        output.discard()
    assert listing(tmp_path) == ["pipe"] and not output.temporary.exists()


def test_a_failed_write_through_names_the_users_file(tmp_path, monkeypatch):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)

    def full(self) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(AtomicFile, "_copy_through", full)
    with pytest.raises(OSError, match=f"cannot write {fifo}: No space left on device") as info:
        atomic_write_bytes(fifo, b"x")
    assert ".tmp" not in str(info.value)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode) and listing(tmp_path) == ["pipe"]
