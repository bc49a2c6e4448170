"""`--html FILE` on step, odometry-check, square, maze, umbmark and sim: the lab's page for one run.

Each command's page is checked against a second derivation: the same run made
through the Python API (same robot, seed and arguments, so the same numbers)
and its section drawn with the experiment's own section.py (the lab's code):
the command's <section> must be that section's HTML byte for byte, and its
metrics list the command's --json.  A bad path is refused before the robot
moves; a page that fails to render leaves the old file as it was.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import pytest

from botlab.cli.app import main
from botlab.report import RunData, render_html
from botlab.report.render import CSP
from botlab.robot.profile import load_profile
from botlab.sim.robot import sim_robot_factory


def run_command(capsys, *argv: str) -> tuple[int, dict, str]:
    code = main([*argv, "--json"])
    captured = capsys.readouterr()
    return code, (json.loads(captured.out) if captured.out.strip() else {}), captured.err


def sections_of(page: str) -> dict[str, str]:
    return {key: html for html, key in re.findall(r'(<section id="sec-([^"]+)".*?</section>)', page, re.S)}


def section_html(section) -> str:
    """The lab's rendering of one section, alone on a page."""
    page = render_html(RunData({}, [section]))
    return next(iter(sections_of(page).values()))


def metrics_list(html: str) -> dict[str, str]:
    return dict(re.findall(r"<tr><td>([^<]+)</td><td[^>]*>([^<]*)</td></tr>", html))


def check_page(path: Path, keys: list[str]) -> str:
    page = path.read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>") and f'content="{CSP}"' in page
    assert re.findall(r'<section id="sec-([^"]+)"', page) == keys
    assert "no run data was saved with it" in page  # the footer of a page on its own
    assert not list(path.parent.glob(f".{path.name}*"))  # no temporary left
    return page


PROFILE = load_profile("mbot-105")
FACTORY = sim_robot_factory(PROFILE)


def test_step_html(tmp_path, capsys):
    from botlab.experiments.step.run import run_step
    from botlab.experiments.step.section import step_section

    out = tmp_path / "step.html"
    code, result, _ = run_command(capsys, "step", "--controller", "frame-advanced", "--vx", "0.3", "--duration",
                                  "1", "--seed", "3", "--html", str(out))
    assert code == 0
    page = check_page(out, ["step"])
    again = run_step(FACTORY, PROFILE, "frame-advanced", vx_m_s=0.3, duration_s=1.0, seed=3)
    assert sections_of(page)["step"] == section_html(step_section(again))
    shown = metrics_list(sections_of(page)["step"])
    assert float(shown["rise_time_s"]) == pytest.approx(result["rise_time_s"], rel=1e-3)
    assert float(shown["truth.iae"]) == pytest.approx(result["truth"]["iae"], rel=1e-3)
    assert page.count("<img ") == 1


def test_open_loop_step_html_has_both_legs(tmp_path, capsys):
    out = tmp_path / "open.html"
    code, result, _ = run_command(capsys, "step", "--controller", "open-loop", "--vx", "0.3", "--duration", "1",
                                  "--html", str(out))
    assert code == 0
    page = check_page(out, ["step"])
    assert "open-loop, reverse" in page and "reverse.iae" in page and "reverse" in result


def test_odometry_check_html(tmp_path, capsys):
    from botlab.experiments.odometry_check.run import run_odometry_check
    from botlab.experiments.odometry_check.section import odometry_section
    from botlab.experiments.registry import ODOMETRY

    out = tmp_path / "odometry.html"
    code, result, _ = run_command(capsys, "odometry-check", "--html", str(out))
    assert code == 0
    page = check_page(out, [ODOMETRY.key])
    again = run_odometry_check(FACTORY, PROFILE, seed=1)
    assert sections_of(page)[ODOMETRY.key] == section_html(odometry_section(ODOMETRY, again))
    assert len(result["trials"]) == 5 and page.count("<tr><td>straight</td>") == 1


def test_square_html(tmp_path, capsys):
    from botlab.experiments.registry import SQUARE
    from botlab.experiments.square.run import run_square
    from botlab.experiments.square.section import square_section

    out = tmp_path / "square.html"
    code, result, _ = run_command(capsys, "square", "--side", "0.5", "--html", str(out))
    assert code == 0
    page = check_page(out, [SQUARE.key])
    again = run_square(FACTORY, PROFILE, side_m=0.5, seed=1)
    assert sections_of(page)[SQUARE.key] == section_html(square_section(SQUARE, again))
    assert float(metrics_list(page)["time_s"]) == pytest.approx(result["time_s"], rel=1e-3)


def test_maze_html_is_written_even_when_the_run_misses_its_goal(tmp_path, capsys):
    from botlab.experiments.maze.run import run_maze
    from botlab.experiments.maze.section import maze_section
    from botlab.experiments.maze.world import load_maze
    from botlab.experiments.registry import MAZE

    out = tmp_path / "maze.html"
    code, result, _ = run_command(capsys, "maze", "--html", str(out))
    page = check_page(out, [MAZE.key])
    assert code == (0 if result["completed"] else 1)  # a missed goal still gets its picture
    again = run_maze(FACTORY, PROFILE, load_maze("botlab"), "pursuit", "slow", seed=1)
    expected = maze_section(MAZE, [again], figure_robot=PROFILE.name, figure_maze=again.maze)
    assert sections_of(page)[MAZE.key] == section_html(expected)
    assert page.count("<img ") == 1
    assert "pairs" not in page  # no target about pairs of runs for a single run


def test_umbmark_html(tmp_path, capsys):
    from botlab.experiments.registry import UMBMARK

    out = tmp_path / "umbmark.html"
    code, result, _ = run_command(capsys, "umbmark", "--runs", "1", "--side", "1", "--out",
                                  str(tmp_path / "cal.toml"), "--html", str(out))
    assert code == 0
    page = check_page(out, [UMBMARK.key])
    shown = metrics_list(page)
    assert float(shown["mbot-105.e_d"]) == pytest.approx(result["e_d"], rel=1e-4)
    assert float(shown["mbot-105.true_e_d"]) == pytest.approx(result["true_e_d"], rel=1e-4)
    assert page.count("<img ") == 2


def test_sim_html(tmp_path, capsys):
    out = tmp_path / "sim.html"
    code, result, _ = run_command(capsys, "sim", "--duration", "2", "--vx", "0.25", "--wz", "0.5", "--html",
                                  str(out))
    assert code == 0
    page = check_page(out, ["run", "wheels", "motion", "steps"])
    assert page.count("<img ") == 2 + 3 + 2  # wheels 2, motion 3, one figure per step (v and w)
    steps = sections_of(page)["steps"]
    assert "forward speed (m/s)" in steps and "turn rate (rad/s)" in steps
    shown = metrics_list(sections_of(page)["run"])
    assert float(shown["odometry_error_m"]) == pytest.approx(result["odometry_error_m"], rel=1e-3)


@pytest.mark.parametrize("command", [
    ["step", "--controller", "wheel-pid", "--vx", "0.3"], ["odometry-check"], ["square"], ["maze"],
    ["umbmark", "--out", "cal.toml"], ["sim"]])
def test_a_bad_html_path_is_refused_before_anything_runs(tmp_path, capsys, monkeypatch, command):
    monkeypatch.chdir(tmp_path)
    start = time.perf_counter()
    assert main([*command, "--html", str(tmp_path / "missing" / "page.html")]) == 2
    err = capsys.readouterr().err
    assert "--html" in err and "does not exist" in err
    assert main([*command, "--html", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
    assert time.perf_counter() - start < 1.0  # refused, not run
    assert list(tmp_path.iterdir()) == []     # nothing written, not even the calibration


def test_a_page_that_fails_to_render_leaves_the_old_file(tmp_path, capsys, monkeypatch):
    import botlab.report.parallel as render  # the page's figures are drawn there

    out = tmp_path / "page.html"
    out.write_text("old page\n")

    def broken(figure):
        raise ValueError(f"figure {figure.name!r}: broken on purpose")
    monkeypatch.setattr(render, "render_png", broken)
    code = main(["sim", "--duration", "1", "--html", str(out)])
    assert code == 2 and "broken on purpose" in capsys.readouterr().err
    assert out.read_text() == "old page\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["page.html"]
