"""All-or-nothing writes: the old file or directory survives any failure, and
no temporary is left behind."""

import os
import stat

import pytest

from botlab import atomic
from botlab.atomic import atomic_directory, atomic_write_bytes, atomic_write_text


def listing(directory):
    return sorted(os.listdir(directory))


def test_write_replaces_the_content_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "index.html"
    target.write_bytes(b"old")
    atomic_write_bytes(target, b"new content")
    assert target.read_bytes() == b"new content"
    assert listing(tmp_path) == ["index.html"]


def test_write_text_is_utf8_and_keeps_newlines(tmp_path):
    target = tmp_path / "a.txt"
    atomic_write_text(target, "µ\nline\r\n")
    assert target.read_bytes() == "µ\nline\r\n".encode("utf-8")


def test_chunks_from_a_generator_are_concatenated(tmp_path):
    target = tmp_path / "big.bin"
    atomic_write_bytes(target, (bytes([k]) * 3 for k in range(4)))
    assert target.read_bytes() == b"\x00\x00\x00\x01\x01\x01\x02\x02\x02\x03\x03\x03"


def test_writer_raising_midway_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "metrics.json"
    target.write_bytes(b'{"old": true}')

    def half_then_fail():
        yield b'{"new": '
        raise RuntimeError("simulated crash while writing")

    with pytest.raises(RuntimeError, match="simulated crash"):
        atomic_write_bytes(target, half_then_fail())
    assert target.read_bytes() == b'{"old": true}'
    assert listing(tmp_path) == ["metrics.json"]


def test_interrupt_at_the_rename_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "run.json"
    target.write_bytes(b"old")

    def interrupted(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(atomic.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"old"
    assert listing(tmp_path) == ["run.json"]


def test_a_new_file_gets_the_umask_mode_and_an_old_file_keeps_its_mode(tmp_path):
    old_mask = os.umask(0o027)
    try:
        fresh = tmp_path / "fresh"
        atomic_write_bytes(fresh, b"x")
        assert stat.S_IMODE(fresh.stat().st_mode) == 0o640  # 0o666 & ~0o027
    finally:
        os.umask(old_mask)
    kept = tmp_path / "kept"
    kept.write_bytes(b"x")
    kept.chmod(0o604)
    atomic_write_bytes(kept, b"y")
    assert stat.S_IMODE(kept.stat().st_mode) == 0o604


def make_old_report(directory):
    directory.mkdir()
    (directory / "index.html").write_text("old page")
    (directory / "sub").mkdir()
    (directory / "sub" / "data.txt").write_text("old data")


def test_directory_is_swapped_in_whole_on_success(tmp_path):
    final = tmp_path / "report"
    make_old_report(final)
    with atomic_directory(final) as tmp:
        assert tmp.parent == tmp_path and tmp != final
        assert (final / "index.html").read_text() == "old page"  # untouched while building
        (tmp / "index.html").write_text("new page")
    assert listing(final) == ["index.html"]  # the old sub/ is gone with the old directory
    assert (final / "index.html").read_text() == "new page"
    assert listing(tmp_path) == ["report"]  # no temporary or old copy left


def test_a_new_directory_is_created_with_the_umask_mode(tmp_path):
    old_mask = os.umask(0o022)
    try:
        with atomic_directory(tmp_path / "deep" / "report") as tmp:
            (tmp / "a").write_text("a")
    finally:
        os.umask(old_mask)
    final = tmp_path / "deep" / "report"
    assert listing(final) == ["a"]
    assert stat.S_IMODE(final.stat().st_mode) == 0o755  # 0o777 & ~0o022, not mkdtemp's 0o700


@pytest.mark.parametrize("error", [RuntimeError("experiment failed"), KeyboardInterrupt()])
def test_directory_failure_keeps_the_old_content_and_no_temporary(tmp_path, error):
    final = tmp_path / "report"
    make_old_report(final)
    with pytest.raises(type(error)):
        with atomic_directory(final) as tmp:
            (tmp / "index.html").write_text("half a new page")
            raise error
    assert listing(final) == ["index.html", "sub"]
    assert (final / "index.html").read_text() == "old page"
    assert (final / "sub" / "data.txt").read_text() == "old data"
    assert listing(tmp_path) == ["report"]


def test_directory_failure_without_an_old_directory_creates_nothing(tmp_path):
    with pytest.raises(ValueError):
        with atomic_directory(tmp_path / "report"):
            raise ValueError("boom")
    assert listing(tmp_path) == []


def test_failed_swap_puts_the_old_directory_back(tmp_path, monkeypatch):
    final = tmp_path / "report"
    make_old_report(final)
    real_rename = os.rename
    calls = []

    def rename_new_in_fails(src, dst):
        calls.append((src, dst))
        if len(calls) == 2:  # 1: old aside, 2: new in (fails), 3: old back
            raise OSError("disk full")
        real_rename(src, dst)

    monkeypatch.setattr(atomic.os, "rename", rename_new_in_fails)
    with pytest.raises(OSError, match="disk full"):
        with atomic_directory(final) as tmp:
            (tmp / "index.html").write_text("new page")
    assert len(calls) == 3
    assert (final / "index.html").read_text() == "old page"
    assert listing(tmp_path) == ["report"]


def test_a_file_in_the_way_is_refused_and_left_alone(tmp_path):
    final = tmp_path / "report"
    final.write_text("not a directory")
    with pytest.raises(NotADirectoryError, match="report"):
        with atomic_directory(final):
            pytest.fail("the block must not run")
    assert final.read_text() == "not a directory"
    assert listing(tmp_path) == ["report"]


# ---- issue 9: what is at the target's name is never destroyed ---------------------------


def test_a_fifo_is_written_through_and_stays_a_fifo(tmp_path):
    # `--log /dev/stdout` or a named pipe: a rename would have put a regular file
    # in the pipe's place (as root, `--log /dev/full` replaced the device node;
    # a FIFO in a temporary directory is the safe stand-in for a device here)
    import threading

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received = []
    def read() -> None:
        with open(fifo, "rb") as stream:
            received.append(stream.read())

    reader = threading.Thread(target=read, daemon=True)  # a regression must not hang the suite
    reader.start()
    atomic_write_bytes(fifo, [b"first ", b"second"])
    reader.join(timeout=10)
    assert received == [b"first second"]
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]


def test_a_symlink_is_kept_and_its_file_replaced(tmp_path):
    real = tmp_path / "real.toml"
    real.write_text("old")
    link = tmp_path / "link.toml"
    link.symlink_to(real)
    atomic_write_text(link, "new")
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_text() == "new"


def test_a_directory_is_not_replaced(tmp_path):
    (tmp_path / "d").mkdir()
    with pytest.raises(IsADirectoryError, match="cannot write"):
        atomic_write_text(tmp_path / "d", "x")
    assert (tmp_path / "d").is_dir()
