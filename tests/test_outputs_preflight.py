"""Every output path of every command is checked before the command runs
(before a robot moves), and every refusal names the flag and the user's path,
exit status 2 (issue 18, defects 2 and 3).

Before: `--mcap ""` and `--html ""` exited 0 and wrote nothing; `--mcap X
--html X` was accepted and the MCAP overwrote the page; `--html /proc/x.html`
ran the robot and then exited 2 (as root os.access says /proc is writable);
`--mcap /proc/x.mcap` said only `No such file or directory (os error 2)`;
`serve --serial-link ""` complained about `.`; serve into a read-only folder
named a hidden temporary.  /proc stands for a folder where no file can be
created, for root and for anyone else (nothing is written there: the attempt
fails).
"""

from __future__ import annotations

import errno
import os

import pytest

from botlab.cli.app import build_parser, main
from botlab.cli.commands._common import check_outputs
from botlab.sim.robot import SimRobot

STEP = ["step", "--controller", "frame-advanced", "--vx", "0.5", "--duration", "0.5"]


@pytest.fixture
def no_robot(monkeypatch):
    """Fails the test if any simulated robot is made: the refusal must come first."""
    made = []

    def refuse(self, *args, **kwargs):
        made.append(1)
        raise AssertionError("a robot was made before the outputs were checked")

    monkeypatch.setattr(SimRobot, "__init__", refuse)
    return made


def refused(capsys, argv) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    return err


@pytest.mark.parametrize("argv, flag", [
    ([*STEP, "--mcap", ""], "--mcap"),
    ([*STEP, "--html", ""], "--html"),
    (["calibrate", "--out", ""], "--out"),
    (["sim", "--log", ""], "--log"),
    (["lab", "--out", ""], "--out"),
    (["umbmark", "--out", ""], "--out"),
    (["serve", "--serial-link", ""], "--serial-link"),
])
def test_an_empty_output_path_is_refused_naming_the_flag(tmp_path, monkeypatch, capsys, no_robot, argv, flag):
    monkeypatch.chdir(tmp_path)
    err = refused(capsys, argv)
    assert f"error: {flag}: the path is empty" in err
    assert "'.'" not in err  # not a complaint about the current directory
    assert not no_robot and os.listdir(tmp_path) == []


@pytest.mark.parametrize("argv, flag", [
    ([*STEP, "--html", "/proc/botlab-x.html"], "--html /proc/botlab-x.html"),
    ([*STEP, "--mcap", "/proc/botlab-x.mcap"], "--mcap /proc/botlab-x.mcap"),
    (["calibrate", "--out", "/proc/botlab-c.toml"], "--out /proc/botlab-c.toml"),
    (["sim", "--log", "/proc/botlab-run.csv"], "--log /proc/botlab-run.csv"),
    (["lab", "--out", "/proc/botlab-report"], "--out /proc/botlab-report"),
    (["serve", "--serial-link", "/proc/botlab-mbot"], "--serial-link /proc/botlab-mbot"),
])
def test_a_folder_that_takes_no_new_file_is_refused_before_the_robot_moves(capsys, no_robot, argv, flag):
    err = refused(capsys, argv)
    assert f"error: {flag}: cannot create a file in directory '/proc'" in err
    assert ".tmp" not in err and "os error" not in err
    assert not no_robot


def test_two_outputs_on_one_file_are_refused_naming_both(tmp_path, capsys, no_robot):
    same = tmp_path / "run"
    err = refused(capsys, [*STEP, "--mcap", str(same), "--html", str(same)])
    assert f"--html {same} and --mcap {same} are the same file" in err
    assert os.listdir(tmp_path) == [] and not no_robot


def test_two_outputs_on_one_file_through_a_symlink_are_refused(tmp_path, capsys, no_robot):
    real = tmp_path / "page.html"
    real.write_text("old page")
    link = tmp_path / "run.mcap"
    link.symlink_to(real)
    err = refused(capsys, [*STEP, "--html", str(real), "--mcap", str(link)])
    assert f"--mcap {link}" in err and f"--html {real}" in err and "are the same file" in err
    assert real.read_text() == "old page" and not no_robot


def test_serve_refuses_its_link_and_its_recording_on_one_path(tmp_path, capsys):
    path = tmp_path / "mbot"
    err = refused(capsys, ["serve", "--serial-link", str(path), "--mcap", str(path)])
    assert "--mcap" in err and "--serial-link" in err and "the same file" in err
    assert os.listdir(tmp_path) == []


def test_a_file_inside_the_report_directory_that_is_replaced_whole_is_refused(tmp_path, capsys, monkeypatch):
    import botlab.experiments.lab as lab

    def must_not_run(*args, **kwargs):
        raise AssertionError("the lab ran before its outputs were checked")

    monkeypatch.setattr(lab, "run_lab", must_not_run)
    report = tmp_path / "report"
    report.mkdir()
    (report / "run.json").write_text("{}")  # a previous report: replaceable
    err = refused(capsys, ["lab", "--out", str(report), "--mcap", str(report / "lab.mcap")])
    assert f"--mcap {report / 'lab.mcap'}: is inside --out {report}, which is replaced whole" in err
    assert sorted(os.listdir(report)) == ["run.json"]


def test_an_output_on_an_input_file_is_refused(tmp_path, capsys, monkeypatch):
    calibration = tmp_path / "c.toml"
    assert main(["calibrate", "--out", str(calibration)]) == 0
    before = calibration.read_bytes()
    capsys.readouterr()
    made = []
    monkeypatch.setattr(SimRobot, "__init__", lambda self, *a, **k: made.append(1))
    err = refused(capsys, [*STEP, "--calibration", str(calibration), "--html", str(calibration)])
    assert f"--html {calibration}: is the --calibration file {calibration}" in err
    assert calibration.read_bytes() == before and not made


@pytest.mark.parametrize("command", ["umbmark", "tune"])
def test_a_calibration_updated_in_place_is_not_a_clash(tmp_path, command):
    """--calibration C alone, or with --out C, is the documented in-place update
    of umbmark and tune: accepted.  Another output on C is refused."""
    calibration = tmp_path / "c.toml"
    calibration.write_text("[meta]\n")
    argv = [command, *(["--loop", "wheel"] if command == "tune" else []), "--calibration", str(calibration)]
    check_outputs(build_parser().parse_args(argv))
    check_outputs(build_parser().parse_args([*argv, "--out", str(calibration)]))
    with pytest.raises(ValueError, match=r"--calibration .* and --mcap .* are the same file"):
        check_outputs(build_parser().parse_args([*argv, "--mcap", str(calibration)]))


def test_every_output_flag_of_every_command_is_declared():
    """The check can only check what it knows: every flag whose help or metavar
    says it is written (FILE, DIR, a link PATH) is a declared output."""
    parser = build_parser()
    subparsers = next(a for a in parser._actions if a.choices and isinstance(a.choices, dict))
    missing = []
    for name, command in subparsers.choices.items():
        declared = {flag for flag, _kind, _fallback in command.get_default("_outputs") or ()}
        for action in command._actions:
            text = f"{action.help or ''}".lower()
            writes = any(word in text for word in ("write", "record the run", "link a pseudo-terminal"))
            if action.option_strings and writes and action.option_strings[0] not in declared \
                    and action.option_strings[0] not in ("--json", "--calibration", "--live", "--board-control"):
                missing.append(f"{name} {action.option_strings[0]}")
    assert missing == []


def test_serve_into_a_read_only_folder_names_the_flag_and_the_path(tmp_path, capsys, monkeypatch):
    """The folder passes the check, then the file system refuses the link (a
    read-only remount, as in the issue): the message is the user's path, not
    the hidden temporary the OS names."""
    path = tmp_path / "mbot"

    def read_only(src, dst, *args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS), src, None, str(dst))

    monkeypatch.setattr(os, "symlink", read_only)
    err = refused(capsys, ["serve", "--serial-link", str(path)])
    assert f"error: --serial-link {path}: cannot link the pseudo-terminal there: Read-only file system" in err
    assert ".tmp" not in err and "/dev/pts" not in err
    assert os.listdir(tmp_path) == []


def test_an_lcmlog_recording_inside_the_default_report_directory_is_refused(tmp_path, capsys, monkeypatch):
    """report --from-lcmlog writes --mcap first, then swaps in the report
    directory (default: report): a recording inside it would be swapped away."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "report").mkdir()
    (tmp_path / "report" / "run.json").write_text("{}")
    err = refused(capsys, ["report", "--from-lcmlog", "run.lcm", "--mcap", "report/run.mcap"])
    assert "--mcap report/run.mcap: is inside --out report, which is replaced whole" in err
    assert sorted(os.listdir(tmp_path / "report")) == ["run.json"]
