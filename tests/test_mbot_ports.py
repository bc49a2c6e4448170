"""One program per port, and serve's path and numbers (issue 18, defects 4, 5, 9).

- The host's end of the board's port is held exclusively: an advisory lock
  (flock) that refuses a second botlab even as root, a refusal of any other
  process that has the device open (the stock lcm_serial_server takes no lock),
  and TIOCEXCL for the non-root programs that take none (botlab.mbot.transport
  .claim_port).  A second opener is refused naming the port and the holder.
- `botlab serve --serial-link PATH` claims PATH with a lock file beside it: a
  second serve is refused naming the first; a symlink serve did not make is
  never replaced; a killed serve's stale link is, with a note
  (botlab.mbot.serve.claim_link).
- serve's --lcm, --rate and --duration are refused outside their ranges.

Every port is a pseudo-terminal, every bus memq:// (and a fake that fails the
test if a real bus would be opened).  Readiness is the "serving ... on PATH"
line; the time-outs are fail-safes only.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import queue
import signal
import stat
import struct
import subprocess
import sys
import threading
import time

import pytest

from botlab.cli import main
from botlab.mbot.transport import LinkClosed, configure_raw, open_serial

FAIL_SAFE_S = 120.0
#: TIOCGEXCL, _IOR('T', 0x40, int): the terminal's exclusive flag (Linux >= 3.8,
#: the generic ioctl numbering of x86 and arm).
TIOCGEXCL = 0x80045440


class Serve:
    """`botlab serve` in its own process, its stderr read by a thread."""

    def __init__(self, *args: str) -> None:
        self.process = subprocess.Popen([sys.executable, "-m", "botlab.cli", "serve", *args],
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.lines: queue.Queue[str | None] = queue.Queue()
        self.stderr: list[str] = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        with self.process.stderr:
            for line in self.process.stderr:
                self.lines.put(line)
        self.lines.put(None)

    def wait_ready(self) -> list[str]:
        """The stderr lines up to "serving ... on ..." (the robot is ready)."""
        deadline = time.monotonic() + FAIL_SAFE_S
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=1.0)
            except queue.Empty:
                continue
            assert line is not None, f"serve ended: {''.join(self.stderr)}"
            self.stderr.append(line)
            if line.startswith("serving "):
                return self.stderr
        raise AssertionError(f"serve never said it was serving: {''.join(self.stderr)}")

    def finish(self, stop: int | None = signal.SIGTERM) -> tuple[int, str, str]:
        if stop is not None and self.process.poll() is None:
            self.process.send_signal(stop)
        out = self.process.stdout.read()
        self.process.wait(timeout=FAIL_SAFE_S)
        while (line := self.lines.get(timeout=FAIL_SAFE_S)) is not None:
            self.stderr.append(line)
        return self.process.returncode, out, "".join(self.stderr)

    def kill(self) -> None:
        """Ends the process if it still runs, and closes its pipes."""
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        self.process.stdout.close()
        self.reader.join(timeout=FAIL_SAFE_S)  # it closes stderr


def botlab(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "botlab.cli", *args], capture_output=True, text=True,
                          timeout=FAIL_SAFE_S)


def exclusive(fd: int) -> bool:
    try:
        return bool(struct.unpack("i", fcntl.ioctl(fd, TIOCGEXCL, b"\0" * 4))[0])
    except OSError as error:
        if error.errno in (errno.ENOTTY, errno.EINVAL):
            pytest.skip("this kernel cannot report a terminal's exclusive mode (TIOCGEXCL)")
        raise


def encoders_from(host, seconds: float = FAIL_SAFE_S) -> int:
    """Sends TIMESYNCs until the board answers; its first ENCODERS frames."""
    deadline = time.monotonic() + seconds
    got = 0
    while got < 3 and time.monotonic() < deadline:
        host.send("MBOT_TIMESYNC", {"utime": int(time.time() * 1e6)})
        got += sum(channel == "MBOT_ENCODERS" for channel, _ in host.receive(0.05))
    return got


# ---- defect 4: two hosts on one port -----------------------------------------------

HOLDERS = {
    # a second botlab (its own lock)
    "botlab": "from botlab.mbot.transport import open_serial; port = open_serial({path!r})",
    # a program that takes no lock, as the stock lcm_serial_server
    "no-lock": "import os; port = os.open({path!r}, os.O_RDWR | os.O_NOCTTY)",
}


@pytest.mark.parametrize("holder_kind", sorted(HOLDERS))
def test_a_second_host_is_refused_naming_the_port_and_the_holder(tmp_path, holder_kind):
    """On main both hosts printed `connected to serial:P` and drove the robot."""
    path = tmp_path / "mbot_lcm"
    serve = Serve("--serial-link", str(path), "--rate", "5", "--json")
    holder = None
    try:
        serve.wait_ready()
        code = HOLDERS[holder_kind].format(path=str(path)) + "; print('held', flush=True); import sys; sys.stdin.read()"
        holder = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  text=True)
        assert holder.stdout.readline().strip() == "held"
        second = botlab("step", "--link", f"serial:{path}", "--controller", "frame-advanced", "--vx", "-0.3",
                        "--duration", "0.5")
        assert second.returncode == 2, second.stderr
        assert f"serial:{path}: busy: already open in pid {holder.pid} (" in second.stderr
        assert "connected to" not in second.stderr
        holder.stdin.close()   # the holder lets go: the next host gets the port
        holder.wait(timeout=FAIL_SAFE_S)
        host = open_serial(str(path))
        try:
            assert encoders_from(host) >= 3
        finally:
            host.close()
        code, out, err = serve.finish()
    finally:
        if holder is not None:
            if holder.poll() is None:
                holder.kill()
                holder.wait()
            holder.stdout.close()
            if not holder.stdin.closed:
                holder.stdin.close()
        serve.kill()
    assert code == 143, err
    # the refused host sent nothing, not even a TIMESYNC or a zero duty; the
    # TIMESYNCs came from the host that opened the port after the holder
    received = json.loads(out)["commands_received"]
    assert set(received) == {"MBOT_TIMESYNC"}, received


def test_the_port_is_exclusive_while_held_and_free_after(tmp_path):
    from botlab.mbot.serve import serve_serial

    path = tmp_path / "mbot"
    served = serve_serial(path)
    try:
        host = open_serial(str(path))
        assert exclusive(host.fd)
        with pytest.raises(LinkClosed, match=rf"serial:{path}: busy"):
            open_serial(str(path))   # a second open in this process: the lock refuses it too
        host.close()
        assert not exclusive(served.transport.slave_fd)   # cleared on close: serve keeps the terminal open
        open_serial(str(path)).close()
    finally:
        served.close()


def test_a_host_killed_while_holding_leaves_no_exclusive_port_past_the_watchdog(tmp_path):
    """The kernel clears TIOCEXCL only at the terminal's last close, which never
    comes while serve holds it: serve clears it when its watchdog takes the link
    down, so a user who is not root can open the port again."""
    from botlab.mbot.serve import serve_serial

    served = serve_serial(tmp_path / "mbot")
    try:
        host = open_serial(str(tmp_path / "mbot"))
        host.send("MBOT_TIMESYNC", {"utime": 1})
        served.advance(0.1)
        assert served.board.link_up
        os.close(host.fd)    # as a SIGKILL does: no TIOCNXCL
        host.closed = True
        assert exclusive(served.transport.slave_fd)
        served.advance(1.5)  # the board's watchdog: 1 s after the last TIMESYNC
        assert served.board.timeouts == 1
        assert not exclusive(served.transport.slave_fd)
    finally:
        served.close()


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to open the terminal as another user")
def test_tiocexcl_refuses_a_program_that_takes_no_lock_unless_root(tmp_path):
    master, slave = os.openpty()
    try:
        configure_raw(slave)
        name = os.ttyname(slave)
        os.chmod(name, 0o666)   # this test's own pseudo-terminal, for the unprivileged opener
        probe = ("import os, sys; os.setgid(65534); os.setuid(65534)\n"
                 f"try:\n    os.close(os.open({name!r}, os.O_RDWR | os.O_NOCTTY)); print('opened')\n"
                 "except OSError as e:\n    print(os.strerror(e.errno))")

        def unprivileged_open() -> str:
            return subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                                  timeout=FAIL_SAFE_S).stdout.strip()

        host = open_serial(name)
        assert unprivileged_open() == os.strerror(errno.EBUSY)
        host.close()
        assert unprivileged_open() == "opened"
    finally:
        os.close(master)
        os.close(slave)


# ---- defect 5: serve's path --------------------------------------------------------

def test_a_second_serve_on_the_same_path_is_refused_and_the_first_serves_on(tmp_path):
    """On main the second serve exited 0 and removed the path: the first ran on, unreachable."""
    path = tmp_path / "mbot_lcm"
    first = Serve("--serial-link", str(path), "--json")
    try:
        first.wait_ready()
        target = os.readlink(path)
        second = botlab("serve", "--serial-link", str(path), "--duration", "0.5")
        assert second.returncode == 2, second.stderr
        assert (f"botlab serve: error: --serial-link {path}: already served by botlab serve pid "
                f"{first.process.pid} (") in second.stderr
        assert "serving" not in second.stderr
        assert os.readlink(path) == target
        host = open_serial(str(path))
        try:
            assert encoders_from(host) >= 3   # the first serve is still the board there
        finally:
            host.close()
        code, _, err = first.finish()
    finally:
        first.kill()
    assert code == 143, err
    assert not os.path.lexists(path)
    assert os.listdir(tmp_path) == []   # its lock file went too


def _user_symlinks(tmp_path):
    """Symlinks serve did not make: udev's /dev/mbot_lcm to a port (here a pty
    this test holds), the same when the board is unplugged, a link to a file."""
    master, slave = os.openpty()
    regular = tmp_path / "notes.txt"
    regular.write_text("keep me")
    return {"to a port": os.ttyname(slave), "to an unplugged port": "/dev/botlab-test-no-such-ttyACM0",
            "to a file": str(regular)}, (master, slave)


@pytest.mark.parametrize("kind", ["to a port", "to an unplugged port", "to a file"])
def test_a_symlink_serve_did_not_make_is_never_replaced(tmp_path, capsys, kind):
    """On main serve replaced any symlink, and removed it at exit."""
    targets, fds = _user_symlinks(tmp_path)
    try:
        path = tmp_path / "mbot_lcm"
        path.symlink_to(targets[kind])
        code = main(["serve", "--serial-link", str(path), "--duration", "0.05"])
        err = capsys.readouterr().err
        assert code == 2
        assert (f"botlab serve: error: --serial-link {path}: a symlink to {targets[kind]}, not a link botlab "
                f"serve made; refusing to replace it") in err
        assert os.readlink(path) == targets[kind]
        assert (tmp_path / "notes.txt").read_text() == "keep me"
        assert sorted(os.listdir(tmp_path)) == ["mbot_lcm", "notes.txt"]   # no lock file left
    finally:
        for fd in fds:
            os.close(fd)


def test_a_killed_serves_link_is_replaced_with_a_note(tmp_path):
    path = tmp_path / "mbot_lcm"
    killed = Serve("--serial-link", str(path))
    try:
        killed.wait_ready()
    finally:
        killed.kill()  # SIGKILL: no clean-up, the link and its lock file stay
    assert os.path.islink(path)
    serve = Serve("--serial-link", str(path), "--duration", "0.2")
    try:
        serve.wait_ready()
        code, _, err = serve.finish(stop=None)
    finally:
        serve.kill()
    assert code == 0, err
    assert (f"botlab serve: note: replacing the stale link {path} -> /dev/pts/"
            in err) and f"botlab serve pid {killed.process.pid}, which made it, is no longer running" in err
    assert os.listdir(tmp_path) == []


def test_claim_link_tells_a_stale_record_from_a_live_terminal(tmp_path):
    """The pseudo-terminal a killed serve linked may since belong to another
    program (numbers are reused): the lock file's record says whose it was."""
    from botlab.mbot.serve import claim_link, lock_path

    master, slave = os.openpty()   # "reused": a live terminal another program holds
    try:
        name = os.ttyname(slave)
        path = tmp_path / "mbot_lcm"
        path.symlink_to(name)
        with pytest.raises(ValueError, match=rf"a symlink to {name}, not a link botlab serve made"):
            claim_link(path)      # no record: someone else's terminal
        lock_path(path).write_text(f"pid 999999999\nlink {name}\n")   # a killed serve's record
        claim = claim_link(path)
        try:
            assert claim.note.startswith(f"replacing the stale link {path} -> {name}: botlab serve pid 999999999")
            claim.record("/dev/pts/botlab-test")
            with pytest.raises(ValueError, match=rf"already served by botlab serve pid {os.getpid()} \("):
                claim_link(path)  # while this claim holds the lock
        finally:
            claim.release()
        assert os.readlink(path) == name          # not the claim's own link: kept
        assert not lock_path(path).exists()
    finally:
        os.close(master)
        os.close(slave)


def test_at_exit_serve_leaves_a_link_that_is_no_longer_its_own(tmp_path):
    """(Already so on main: pinned.)"""
    path = tmp_path / "mbot_lcm"
    serve = Serve("--serial-link", str(path))
    try:
        serve.wait_ready()
        path.unlink()
        path.symlink_to("/dev/botlab-test-replaced")
        code, _, err = serve.finish()
    finally:
        serve.kill()
    assert code == 143, err
    assert os.readlink(path) == "/dev/botlab-test-replaced"
    assert os.listdir(tmp_path) == ["mbot_lcm"]


# ---- defect 9: serve's numbers -------------------------------------------------------

@pytest.mark.parametrize("args, message", [
    (["--lcm", ""], "--lcm: the URL is empty"),
    (["--lcm", "  "], "--lcm: the URL is empty"),
    (["--lcm", "memq://", "--rate", "inf"], "--rate must be a finite number from 0.1 to 100"),
    (["--lcm", "memq://", "--rate=-inf"], "--rate must be a finite number from 0.1 to 100"),
    (["--lcm", "memq://", "--rate", "1e6"], "--rate must be a finite number from 0.1 to 100"),
    (["--lcm", "memq://", "--rate", "0.01"], "--rate must be a finite number from 0.1 to 100"),
    (["--lcm", "memq://", "--duration", "1e-4"], "--duration must be a finite number of seconds, at least one "
                                                 "board pass (0.00455 s)"),
    (["--lcm", "memq://", "--duration", "nan"], "--duration must be a finite number of seconds"),
])
def test_serves_numbers_and_url_are_refused_outside_their_ranges(monkeypatch, capsys, args, message):
    """On main `--lcm ""` served on LCM's default bus and `--rate inf` served
    flat out; here no bus is ever opened (a fake fails the test if one is)."""
    import lcm

    def no_bus(url=None):
        raise AssertionError(f"serve opened an LCM bus ({url!r}) for input it should refuse")

    monkeypatch.setattr(lcm, "LCM", no_bus)
    code = main(["serve", *args, "--duration", "0.05"] if "--duration" not in args else ["serve", *args])
    err = capsys.readouterr().err
    assert code == 2
    assert f"botlab serve: error: {message}" in err
    assert "serving" not in err


@pytest.mark.parametrize("seed", ["nan", "-1", "1e3", str(2**63)])
def test_serves_seed_is_refused_outside_its_range(capsys, seed):
    """(--seed is the CLI's own, bounded on main too: pinned.)"""
    with pytest.raises(SystemExit) as info:
        main(["serve", "--lcm", "memq://", "--seed", seed, "--duration", "0.05"])
    assert info.value.code == 2
    assert "--seed" in capsys.readouterr().err


def test_the_lowest_rate_leaves_a_host_four_passes_in_its_timeout():
    """The bound's derivation (botlab.cli.commands.serve.RATE_RANGE): at the
    lowest rate a host's encoder timeout spans 4 board passes of wall time."""
    from botlab.cli.commands.serve import RATE_RANGE
    from botlab.mbot.board import BOARD_RATE_HZ
    from botlab.mbot.link import ENCODER_TIMEOUT_S

    pass_wall_s = 1.0 / (BOARD_RATE_HZ * RATE_RANGE[0])
    assert ENCODER_TIMEOUT_S / pass_wall_s == pytest.approx(4.4)


def test_a_terminal_of_another_devpts_is_not_this_one():
    """A chroot's or container's pseudo-terminal N has the host's numbers
    (136, N) but lives in another devpts: its holder does not hold this port
    (make fresh-check's root ran the link tests beside the host's and saw
    them busy).  A real serial port is the same device wherever its node is."""
    from botlab.mbot.transport import _device_identity

    def status(st_dev: int, major: int, minor: int) -> os.stat_result:
        # st_rdev is only settable through the dict of the extra fields
        return os.stat_result((stat.S_IFCHR | 0o620, 1, st_dev, 1, 0, 0, 0, 0, 0, 0),
                              {"st_rdev": os.makedev(major, minor)})

    host, chroot = status(25, 136, 5), status(31, 136, 5)
    assert _device_identity(host) != _device_identity(chroot)
    assert _device_identity(host) == _device_identity(status(25, 136, 5))
    assert _device_identity(status(5, 166, 0)) == _device_identity(status(77, 166, 0))  # /dev/ttyACM0 twice

