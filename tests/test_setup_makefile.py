"""Set-up without root: the Makefile's Debian packages go through one helper
(tools/apt-install.sh) that uses sudo when not root and, when it cannot,
prints the install line and stops; `make run` asks only for what running needs.

Every case runs the real make targets on a copy of the Makefile and the
helper, with PATH holding only stub executables: a fake `id` (the uid), and
fake `sudo` and `apt-get` that record their argv, so nothing is installed.
BOTLAB_SETUP_MAKEFILE=<file> runs the same cases on another Makefile (the
cases fail on the one before this change, which called apt-get directly).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MAKEFILE = Path(os.environ.get("BOTLAB_SETUP_MAKEFILE", ROOT / "Makefile"))
MAKE = shutil.which("make")
RUN_PACKAGES = {"cmake", "ninja-build", "g++"}
NOT_FOR_RUN = {"libgtest-dev", "chromium", "gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "clang",
               "libclang-rt-dev"}

pytestmark = pytest.mark.skipif(MAKE is None, reason="needs GNU make")


def _stub(folder: Path, name: str, body: str) -> None:
    path = folder / name
    path.write_text("#!/bin/sh\n" + body)
    path.chmod(0o755)


@pytest.fixture
def box(tmp_path):
    """A repository copy and a stub-only PATH; returns a runner of make."""
    repo = tmp_path / "repo"
    (repo / "tools").mkdir(parents=True)
    shutil.copy(MAKEFILE, repo / "Makefile")
    helper = ROOT / "tools" / "apt-install.sh"
    if helper.exists():
        shutil.copy(helper, repo / "tools" / "apt-install.sh")
    for name in ("pyproject.toml", "CMakeLists.txt"):
        (repo / name).write_text("")
    stubs = tmp_path / "bin"
    stubs.mkdir()
    log = tmp_path / "calls.log"
    _stub(stubs, "id", 'echo "${STUB_UID:-1000}"\n')
    _stub(stubs, "apt-get", f'echo "apt-get $*" >> "{log}"\n')
    for tool in ("mkdir", "touch", "find", "cat", "uname"):
        found = shutil.which(tool)
        if found:
            (stubs / tool).symlink_to(found)

    def make(*args: str, uid: int = 1000, sudo_rc: int | None = 0, present: tuple[str, ...] = (),
             python: str = "python3-not-installed") -> subprocess.CompletedProcess[str]:
        if sudo_rc is None:
            (stubs / "sudo").unlink(missing_ok=True)
        else:
            _stub(stubs, "sudo", f'echo "sudo $*" >> "{log}"\nexit {sudo_rc}\n')
        for command in present:
            _stub(stubs, command, "exit 0\n")
        # A clean environment: no MAKEFLAGS of an outer make, no real PATH.
        env = {"PATH": str(stubs), "HOME": str(tmp_path), "STUB_UID": str(uid), "LC_ALL": "C"}
        return subprocess.run([MAKE, "--no-print-directory", f"PYTHON={python}", *args], cwd=repo,
                              env=env, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                              timeout=60)

    make.repo = repo
    make.calls = lambda: log.read_text().splitlines() if log.exists() else []
    return make


def _installed(calls: list[str]) -> set[str]:
    """Packages named by the apt-get install calls (direct or through sudo)."""
    packages: set[str] = set()
    for call in calls:
        words = call.split()
        if "install" in words:
            packages |= {w for w in words[words.index("install") + 1:] if not w.startswith("-")}
    return packages


def test_not_root_installs_the_run_packages_through_sudo_without_a_prompt(box):
    result = box("system-deps", uid=1000)
    assert result.returncode == 0, result.stderr
    calls = box.calls()
    # Only sudo ran apt-get (as a user, apt-get itself cannot lock dpkg);
    # -n because stdin is no terminal: fail at once rather than wait for a password.
    assert calls and all(c.startswith("sudo -n ") for c in calls), calls
    assert calls[0] == "sudo -n apt-get update -qq"
    assert RUN_PACKAGES <= _installed(calls)
    assert not _installed(calls) & NOT_FOR_RUN
    assert (box.repo / ".venv" / ".system-deps").exists()


def test_root_runs_apt_get_itself(box):
    result = box("system-deps", uid=0)
    assert result.returncode == 0, result.stderr
    calls = box.calls()
    assert calls and all(c.startswith("apt-get ") for c in calls), calls
    assert RUN_PACKAGES <= _installed(calls)


def test_without_sudo_the_install_line_is_printed_and_the_build_stops(box):
    result = box("system-deps", uid=1000, sudo_rc=None)
    assert result.returncode != 0
    assert box.calls() == []
    line = next(l for l in result.stderr.splitlines() if "apt-get install" in l)
    command = line[line.index("apt-get install"):].split()
    assert command[:3] == ["apt-get", "install", "-y"]
    assert RUN_PACKAGES <= set(command[3:]) and not set(command[3:]) & NOT_FOR_RUN
    assert not (box.repo / ".venv" / ".system-deps").exists()


def test_sudo_that_needs_a_password_prints_the_sudo_line_and_stops(box):
    result = box("system-deps", uid=1000, sudo_rc=1)
    assert result.returncode != 0
    assert box.calls() == ["sudo -n apt-get update -qq"]
    assert "sudo apt-get install -y cmake ninja-build g++" in result.stderr
    assert not (box.repo / ".venv" / ".system-deps").exists()


def test_nothing_is_installed_when_every_probe_passes(box):
    # sys.executable has ensurepip and its headers, as a working Python set-up does.
    result = box("system-deps", uid=1000, present=("cmake", "ninja", "g++"), python=sys.executable)
    assert result.returncode == 0, result.stderr
    assert box.calls() == []


def test_dry_run_of_make_run_asks_for_no_test_only_package(box):
    result = box("-n", "run", uid=1000)
    assert result.returncode == 0, result.stderr
    assert "apt-install.sh" in result.stdout and "cmake:cmake" in result.stdout
    for package in NOT_FOR_RUN:
        assert package not in result.stdout, package
    assert box.calls() == []


def test_every_install_target_goes_through_the_one_helper(box):
    targets = ("system-deps", "test-deps", "chromium", "arm-toolchain", "clang")
    result = box("-n", *targets, uid=1000)
    assert result.returncode == 0, result.stderr
    assert "apt-get" not in result.stdout
    assert result.stdout.count("tools/apt-install.sh") == len(targets)
    for package in ("libgtest-dev", "chromium", "gcc-arm-none-eabi", "clang", "libclang-rt-dev"):
        assert package in result.stdout, package


# ---- make fresh-check (tools/fresh-check.sh): only that it is there, is valid shell
# and unmounts on any exit; running it takes a root and 15-30 minutes, never in `make test`.
FRESH_CHECK = ROOT / "tools" / "fresh-check.sh"


def test_fresh_check_is_a_target_of_its_own_outside_make_test():
    listed = subprocess.run([MAKE, "--no-print-directory", "-n", "fresh-check"], cwd=ROOT, capture_output=True,
                            text=True, timeout=60)
    assert listed.returncode == 0, listed.stderr
    assert listed.stdout.split() == ["tools/fresh-check.sh"]
    tree = subprocess.run([MAKE, "--no-print-directory", "-p", "-n", "-q", "test"], cwd=ROOT, capture_output=True,
                          text=True, timeout=60)
    test_rule = next(line for line in tree.stdout.splitlines() if line.startswith("test:"))
    assert "fresh-check" not in test_rule


def test_fresh_check_is_valid_shell_and_unmounts_in_a_trap():
    assert os.access(FRESH_CHECK, os.X_OK)
    parsed = subprocess.run(["bash", "-n", str(FRESH_CHECK)], capture_output=True, text=True, timeout=60)
    assert parsed.returncode == 0, parsed.stderr
    lines = FRESH_CHECK.read_text().splitlines()
    body = lambda name: lines[lines.index(f"{name}() {{"):][:lines[lines.index(f"{name}() {{"):].index("}") + 1]
    trap_at = lines.index("trap cleanup EXIT")
    # SIGINT and SIGTERM exit, so the EXIT trap runs for them too
    assert any(l.startswith("trap ") and l.endswith(" INT") and "exit 130" in l for l in lines)
    assert any(l.startswith("trap ") and l.endswith(" TERM") and "exit 143" in l for l in lines)
    assert any("unmount_all" in l for l in body("cleanup"))
    assert any(l.strip().startswith("umount ") for l in body("unmount_all"))
    # every mount is made after the trap is set (by mount_root, called after it)
    mount_lines = [i for i, l in enumerate(lines) if l.strip().startswith("mount ")]
    assert mount_lines and all(lines.index("mount_root() {") < i for i in mount_lines)
    assert lines.index("mount_root") > trap_at


def test_fresh_check_refuses_without_root_and_touches_nothing(tmp_path):
    repo = tmp_path / "repo"
    (repo / "tools").mkdir(parents=True)
    shutil.copy(FRESH_CHECK, repo / "tools" / "fresh-check.sh")
    stubs = tmp_path / "bin"
    stubs.mkdir()
    _stub(stubs, "id", "echo 1000\n")
    done = subprocess.run([str(repo / "tools" / "fresh-check.sh")], env={"PATH": f"{stubs}:/usr/bin:/bin"},
                          stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=60)
    assert done.returncode == 1
    assert "needs root" in done.stderr
    assert not (repo / "build").exists()


def test_make_run_installs_the_glib_that_the_lcm_wheel_links(box):
    """The lcm wheel's extension is linked to the system's GLib (no copy inside the
    wheel): on a clean bookworm root `make run` failed at `lcm-gen not found ...
    libglib-2.0.so.0: cannot open shared object file` (make fresh-check)."""
    import importlib.util
    spec = importlib.util.find_spec("lcm")
    extension = next(Path(spec.origin).parent.glob("_lcm*.so"))
    linked = subprocess.run(["ldd", str(extension)], capture_output=True, text=True, timeout=60)
    assert "libglib-2.0.so.0" in linked.stdout, linked.stdout
    missing = box("system-deps", "GLIB_SO=/nonexistent/libglib-2.0.so.0", uid=0)
    assert missing.returncode == 0, missing.stderr
    assert "libglib2.0-0" in _installed(box.calls())
