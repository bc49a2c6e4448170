"""Maze format (docs/architecture.md "Maze file"), parser errors, planner, shipped worlds.

Coordinates by hand: cell (r, c) of an n_rows grid has its centre at
x = (c + 0.5) cell_m, y = (n_rows - 1 - r + 0.5) cell_m.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from botlab.experiments.maze.world import (
    DEFAULT_CELL_M,
    Maze,
    MazeError,
    distance_to_polyline,
    load_maze,
    parse_maze,
    path_cells,
    plan_path,
    planned_polyline,
    shipped_worlds,
)

ARCH_EXAMPLE = """\
# cell_m: 0.5
#########
#S  #   #
# # # # #
# #   #G#
#########
"""


def bfs_length(maze: Maze) -> int:
    """Independent 4-connected BFS: moves from S to G (-1 when unreachable)."""
    seen = {maze.start_cell: 0}
    queue = deque([maze.start_cell])
    while queue:
        r, c = queue.popleft()
        if (r, c) == maze.goal_cell:
            return seen[(r, c)]
        for dr, dc in ((0, 1), (-1, 0), (0, -1), (1, 0)):
            nr, nc = r + dr, c + dc
            if 0 <= nr < maze.n_rows and 0 <= nc < maze.n_cols and maze.grid[nr][nc] != "#" \
                    and (nr, nc) not in seen:
                seen[(nr, nc)] = seen[(r, c)] + 1
                queue.append((nr, nc))
    return -1


def check_path_is_valid(maze: Maze) -> list[tuple[int, int]]:
    cells = path_cells(maze)
    assert cells[0] == maze.start_cell and cells[-1] == maze.goal_cell
    for (r0, c0), (r1, c1) in zip(cells, cells[1:]):
        assert abs(r0 - r1) + abs(c0 - c1) == 1          # 4-connected
        assert maze.grid[r1][c1] != "#"                  # free
    assert len(cells) - 1 == bfs_length(maze)            # shortest
    return cells


# ---- the example of docs/architecture.md, by hand ------------------------------

def test_architecture_example_path_by_hand():
    m = parse_maze(ARCH_EXAMPLE, "arch")
    assert (m.n_rows, m.n_cols, m.cell_m) == (5, 9, 0.5)
    # S at row 1, column 1: x = 1.5 * 0.5, y = (5 - 1 - 1 + 0.5) * 0.5.
    assert m.start_cell == (1, 1)
    assert m.start_pose == (0.75, 1.75, 0.0)
    # G at row 3, column 7: x = 7.5 * 0.5, y = (5 - 1 - 3 + 0.5) * 0.5.
    assert m.goal_xy == (3.75, 0.75)
    # The only path: E 2, S 2, E 2, N 2, E 2, S 2 (12 moves).  Turns at the
    # cells (1,3) (3,3) (3,5) (1,5) (1,7), then G (3,7); y = (4.5 - r) * 0.5.
    assert plan_path(m) == [(1.75, 1.75), (1.75, 0.75), (2.75, 0.75), (2.75, 1.75), (3.75, 1.75), (3.75, 0.75)]
    assert len(check_path_is_valid(m)) == 13
    np.testing.assert_allclose(planned_polyline(m)[0], (0.75, 1.75))


def test_tie_prefers_fewer_turns_counting_the_start_heading():
    # Shortest paths E E S S and S S E E (and zigzags): the robot starts
    # heading +x, so E E S S has 1 turn and S S E E has 2.  Waypoints: the
    # turn cell (1, 3) and G (3, 3), with y = (4.5 - r) * 0.5.
    m = parse_maze("#####\n#S  #\n#   #\n#  G#\n#####\n", "room")
    assert plan_path(m) == [(1.75, 1.75), (1.75, 0.75)]
    assert path_cells(m) == [(1, 1), (1, 2), (1, 3), (2, 3), (3, 3)]


def test_tie_counts_a_reversal_as_two_turns():
    # G down-left of S.  W W S S starts with a reversal of the +x start
    # heading (2) and turns once more: 3; S S W W turns a quarter twice: 2.
    # So S first, although -x comes before -y in the direction order.
    m = parse_maze("#####\n#  S#\n#   #\n#G  #\n#####\n", "sw")
    assert path_cells(m) == [(1, 3), (2, 3), (3, 3), (3, 2), (3, 1)]
    assert plan_path(m) == [(1.75, 0.75), (0.75, 0.75)]


def test_tie_between_equal_turns_follows_direction_order():
    # Around the block (2, 3): E N E E E S, E S E E E N, N E E E E S and
    # S E E E E N all take 6 moves and 3 turns.  Order +x, +y, -x, -y: the
    # first move E, then N: (2,2) (1,2) (1,3) (1,4) (1,5) (2,5).
    m = parse_maze("#######\n#     #\n#S # G#\n#     #\n#######\n", "around")
    assert path_cells(m) == [(2, 1), (2, 2), (1, 2), (1, 3), (1, 4), (1, 5), (2, 5)]
    # Turn cells (2,2) (1,2) (1,5) and G (2,5): x = (c + 0.5) / 2, y = (4.5 - r) / 2.
    assert plan_path(m) == [(1.25, 1.25), (1.25, 1.75), (2.75, 1.75), (2.75, 1.25)]


def test_goal_next_to_start_and_a_first_move_that_turns():
    # G right of S: one waypoint, G.  G above S: still one waypoint; S is never one.
    assert plan_path(parse_maze("####\n#SG#\n####")) == [(1.25, 0.75)]
    m = parse_maze("###\n#G#\n#S#\n###")
    assert plan_path(m) == [(0.75, 1.25)]


def test_dots_are_free_like_spaces():
    dotted = parse_maze(ARCH_EXAMPLE.replace("  ", "..").replace(" #", ".#"), "dots")
    assert "." in "".join(dotted.grid)
    plain = parse_maze(ARCH_EXAMPLE, "plain")
    assert plan_path(dotted) == plan_path(plain)
    assert dotted.walls == plain.walls


# ---- header ----------------------------------------------------------------

def test_header_is_optional_and_scales_the_cells():
    no_header = parse_maze("\n".join(ARCH_EXAMPLE.splitlines()[1:]), "nohdr")
    assert no_header.cell_m == DEFAULT_CELL_M == 0.5
    quarter = parse_maze(ARCH_EXAMPLE.replace("0.5", "0.25"), "q")
    assert quarter.cell_m == 0.25
    # Every coordinate halves with the cell: S at (1.5 * 0.25, 3.5 * 0.25).
    assert quarter.start_pose == (0.375, 0.875, 0.0)
    assert plan_path(quarter) == [(x / 2, y / 2) for x, y in plan_path(no_header)]
    assert quarter.size_m == (9 * 0.25, 5 * 0.25)


def test_header_description_and_spacing():
    m = parse_maze("#cell_m:0.4\n# description:  a test maze  \n####\n#SG#\n####", "d")
    assert m.cell_m == 0.4
    assert m.description == "a test maze"
    assert m.n_rows == 3  # header lines are not rows


@pytest.mark.parametrize(
    ("text", "line", "column", "words"),
    [
        ("# cell_m: abc\n####\n#SG#\n####", 1, 11, "number"),
        ("# cell_m: -0.5\n####\n#SG#\n####", 1, 11, "> 0"),
        ("# cell_m: 0\n####\n#SG#\n####", 1, 11, "> 0"),
        ("# cell_m: nan\n####\n#SG#\n####", 1, 11, "finite"),
        ("# cell_m: inf\n####\n#SG#\n####", 1, 11, "finite"),
        ("# cell_m:\n####\n#SG#\n####", 1, 10, "number"),
        ("# size: 3\n####\n#SG#\n####", 1, 3, "unknown header key"),
        ("# cell_m 0.5\n####\n#SG#\n####", 1, 1, "bad header"),
        ("# description: x\n# cell_m: 0\n####\n#SG#\n####", 2, 11, "> 0"),
    ],
)
def test_bad_header(text, line, column, words):
    with pytest.raises(MazeError) as err:
        parse_maze(text, "hdr.txt")
    assert (err.value.line, err.value.column) == (line, column)
    assert words in str(err.value)
    assert str(err.value).startswith(f"hdr.txt:{line}:{column}: ")


# ---- malformed grids: line and column of the fault ---------------------------

@pytest.mark.parametrize(
    ("text", "line", "column", "words"),
    [
        # no S / no G: the end of the grid (last grid line, one past its end)
        ("#####\n#  G#\n#####", 3, 6, "no 'S'"),
        ("#####\n#S  #\n#####\n", 3, 6, "no 'G'"),
        ("# cell_m: 0.5\n#####\n#  G#\n#####", 4, 6, "no 'S'"),
        # a second S or G: where it is
        ("#####\n#SGG#\n#####", 2, 4, "second 'G'"),
        ("#####\n#S G#\n#S  #\n#####", 3, 2, "second 'S'"),
        # ragged rows: where the row departs from the first row's width
        ("#####\n#S G#\n####\n", 3, 5, "ragged"),
        ("#####\n#S G##\n#####", 2, 6, "ragged"),
        ("#####\n\n#S G#\n#####", 2, 1, "ragged"),
        # unknown characters, a tab among them
        ("#####\n#S xG#\n#####", 2, 4, "unknown character 'x'"),
        ("#####\n#S\tG#\n#####", 2, 3, "unknown character"),
        ("#####\n#S G#\n##o##", 3, 3, "unknown character 'o'"),
        # no path: at G
        ("#####\n#S#G#\n#####", 2, 4, "no 4-connected path"),
        ("# cell_m: 0.5\n#######\n#S # G#\n#######", 3, 6, "no 4-connected path"),
        # nothing at all
        ("", 1, 1, "no grid rows"),
        ("# cell_m: 0.5\n", 2, 1, "no grid rows"),
    ],
)
def test_malformed_maze_names_line_and_column(text, line, column, words):
    with pytest.raises(MazeError) as err:
        parse_maze(text, "bad.txt")
    assert isinstance(err.value, ValueError)
    assert (err.value.line, err.value.column) == (line, column), str(err.value)
    assert words in str(err.value)
    assert str(err.value).startswith(f"bad.txt:{line}:{column}: ")


def test_second_marker_message_points_at_the_first():
    with pytest.raises(MazeError, match=r"first is at line 2, column 2"):
        parse_maze("#####\n#S G#\n#S  #\n#####", "two")


def test_a_typo_in_the_first_row_is_not_a_header():
    # '#x###' starts like a header (lower-case letter after '#'): it fails as one,
    # with its line, rather than being skipped.
    with pytest.raises(MazeError) as err:
        parse_maze("#x###\n#S G#\n#####", "typo")
    assert err.value.line == 1


def test_load_maze_file_name_in_errors(tmp_path):
    bad = tmp_path / "broken.txt"
    bad.write_text("#####\n#S G#\n####\n", encoding="utf-8")
    with pytest.raises(MazeError) as err:
        load_maze(bad)
    assert str(bad) in str(err.value)
    assert (err.value.line, err.value.column) == (3, 5)


# ---- walls ---------------------------------------------------------------------

def test_wall_rectangles_by_hand():
    # Rows from the top: y0 = (n_rows - 1 - r) * 0.5.  Row 0 is one run of 4
    # cells, row 1 two single cells, row 2 one run of 4.
    m = parse_maze("####\n#SG#\n####", "w")
    assert m.walls == (
        (0.0, 1.0, 2.0, 1.5),
        (0.0, 0.5, 0.5, 1.0), (1.5, 0.5, 2.0, 1.0),
        (0.0, 0.0, 2.0, 0.5),
    )


def test_wall_grid_from_the_bottom():
    m = parse_maze("####\n#S #\n# G#\n####", "g")
    grid = m.wall_grid()
    assert grid.shape == (4, 4) and grid.dtype == np.uint8
    # Row 0 of the grid is the bottom line of the file ("####"); row 1 is "# G#".
    assert grid[1].tolist() == [1, 0, 0, 1]
    assert grid[2].tolist() == [1, 0, 0, 1]
    assert grid[0].tolist() == grid[3].tolist() == [1, 1, 1, 1]
    assert m.goal_cell == (2, 2) and grid[m.n_rows - 1 - 2, 2] == 0


# ---- shipped worlds --------------------------------------------------------------

def test_shipped_worlds_are_listed():
    names = shipped_worlds()
    assert names == sorted(names)
    assert {"botlab", "s-bends", "square"} <= set(names)


@pytest.mark.parametrize("name", shipped_worlds())
def test_each_shipped_maze_parses_and_plans(name):
    m = load_maze(name)
    assert m.name == name
    assert m.cell_m == 0.5
    assert m.description
    cells = check_path_is_valid(m)
    waypoints = plan_path(m)
    assert waypoints[-1] == m.goal_xy
    # Waypoints are axis-aligned turns: consecutive points share x or y.
    poly = planned_polyline(m)
    for a, b in zip(poly, poly[1:]):
        assert a[0] == b[0] or a[1] == b[1]
    # Closed by walls all around: the robot cannot leave the maze.
    for row in (m.grid[0], m.grid[-1]):
        assert set(row) == {"#"}
    assert all(row[0] == "#" and row[-1] == "#" for row in m.grid)
    # Corridors one cell wide along the path: no 2x2 block of free cells.
    free = m.wall_grid() == 0
    assert not np.any(free[:-1, :-1] & free[1:, :-1] & free[:-1, 1:] & free[1:, 1:])
    # The walls cover exactly the '#' cells.
    area = sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in m.walls)
    assert area == pytest.approx("".join(m.grid).count("#") * 0.25)
    assert len(cells) >= 10


def test_shipped_start_and_goal_by_hand():
    # botlab: 9 rows; S at (1, 1), G at (7, 9).
    b = load_maze("botlab")
    assert (b.n_rows, b.n_cols) == (9, 11)
    assert b.start_pose == (0.75, (9 - 1 - 1 + 0.5) * 0.5, 0.0) == (0.75, 3.75, 0.0)
    assert b.goal_xy == (9.5 * 0.5, (9 - 1 - 7 + 0.5) * 0.5) == (4.75, 0.75)
    # s-bends: 4 rows; S at (2, 1), G at (2, 18).
    s = load_maze("s-bends")
    assert s.start_pose == (0.75, 0.75, 0.0)
    assert s.goal_xy == (18.5 * 0.5, 0.75) == (9.25, 0.75)
    # square: 7 rows; S at (5, 1), G at (3, 1).
    q = load_maze("square")
    assert q.start_pose == (0.75, 0.75, 0.0)
    assert q.goal_xy == (0.75, (7 - 1 - 3 + 0.5) * 0.5) == (0.75, 1.75)


def test_botlab_has_several_turns():
    # E 4, S 2, W 4, S 2, E 4, S 2, E 4 (cells): six turns, then G.
    assert plan_path(load_maze("botlab")) == [
        (2.75, 3.75), (2.75, 2.75), (0.75, 2.75), (0.75, 1.75), (2.75, 1.75), (2.75, 0.75), (4.75, 0.75)]


def test_s_bends_has_a_long_straight_and_tight_s_bends():
    poly = planned_polyline(load_maze("s-bends"))
    seg = np.diff(poly, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    assert lengths[0] == pytest.approx(5.0)       # the straight: 10 cells
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    turns = np.angle(np.exp(1j * np.diff(heading)))
    # Eight quarter turns in left-right pairs (S-bends), 0.5 m jogs between.
    assert np.allclose(np.abs(turns), np.pi / 2)
    assert (np.sign(turns) == [1, -1, -1, 1, 1, -1, -1, 1]).all()
    assert np.allclose(lengths[1:-1:2], 0.5)
    assert np.allclose(lengths[2:-1:2], 1.0)


def test_load_by_path_and_unknown_name(tmp_path):
    f = tmp_path / "mine.txt"
    f.write_text(ARCH_EXAMPLE, encoding="utf-8")
    assert plan_path(load_maze(f)) == plan_path(parse_maze(ARCH_EXAMPLE))
    assert load_maze(str(f)).name == str(f)
    with pytest.raises(ValueError, match="botlab"):
        load_maze("no-such-maze")


# ---- cross-track helper ------------------------------------------------------------

def test_distance_to_polyline_by_hand():
    poly = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    pts = np.array([[0.5, 0.0], [0.5, 0.3], [1.2, 0.5], [-0.3, -0.4], [0.9, 0.05]])
    # on it; 0.3 above the first leg; 0.2 right of the second; 0.5 from (0, 0);
    # 0.05 from the first leg (0.1 from the second).
    np.testing.assert_allclose(distance_to_polyline(pts, poly), [0.0, 0.3, 0.2, 0.5, 0.05])
    np.testing.assert_allclose(distance_to_polyline([[3.0, 4.0]], [[0.0, 0.0]]), [5.0])


# ---- property: the planner is a shortest path on random grids ------------------------

def grid_reachable(grid: list[list[str]], start: tuple[int, int], goal: tuple[int, int]) -> bool:
    """Independent flood fill on the raw character grid (4-connected, '#' blocks,
    outside the grid blocks): whether G can be reached from S at all."""
    rows, cols = len(grid), len(grid[0])
    seen, stack = {start}, [start]
    while stack:
        r, c = stack.pop()
        for nr, nc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if 0 <= nr < rows and 0 <= nc < cols and grid[nr][nc] != "#" and (nr, nc) not in seen:
                seen.add((nr, nc))
                stack.append((nr, nc))
    return goal in seen


def test_flood_fill_on_constructed_grids():
    # The test's own helper on grids whose answer is plain: a wall column between
    # S and G, and the same column with one gap.
    blocked = [list(r) for r in ("S.#..", "..#..", "..#.G")]
    assert not grid_reachable(blocked, (0, 0), (2, 4))
    blocked[1][2] = " "
    assert grid_reachable(blocked, (0, 0), (2, 4))


def test_a_maze_without_a_path_is_refused_naming_the_goal():
    # S boxed in by walls on every side but the maze's edge: no path, provably.
    text = "#######\n#S#   #\n###   #\n#    G#\n#######\n"
    assert not grid_reachable([list(r) for r in text.splitlines()], (1, 1), (3, 5))
    with pytest.raises(MazeError, match="no 4-connected path") as err:
        parse_maze(text, "boxed")
    assert (err.value.line, err.value.column) == (4, 6)
    # a gap in the box: (1,1) (2,1) (3,1) then east to G (3,5), 6 moves
    opened = parse_maze(text.replace("###   #", "# #   #"), "opened")
    assert bfs_length(opened) == 6 and len(path_cells(opened)) == 7


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.sampled_from("#  ."), min_size=3, max_size=7), min_size=3, max_size=7),
       st.data())
def test_random_grids_plan_a_shortest_path(rows, data):
    width = min(len(r) for r in rows)
    grid = [list(r[:width]) for r in rows]
    cells = [(r, c) for r in range(len(grid)) for c in range(width)]
    s, g = data.draw(st.lists(st.sampled_from(cells), min_size=2, max_size=2, unique=True))
    grid[s[0]][s[1]] = "S"
    grid[g[0]][g[1]] = "G"
    # a last row of spaces only is, by the format, a trailing blank line and not a
    # row: its free cells are written '.', as a maze file must write them
    grid[-1] = ["." if ch == " " else ch for ch in grid[-1]]
    text = "\n".join("".join(r) for r in grid)
    reachable = grid_reachable(grid, s, g)
    try:
        m = parse_maze(text, "random")
    except MazeError as err:
        # refused only for the reason that there is, independently, no path
        assert not reachable, str(err)
        assert "no 4-connected path" in str(err)
        assert (err.line, err.column) == (g[0] + 1, g[1] + 1)
        return
    assert reachable
    check_path_is_valid(m)
    assert plan_path(m)[-1] == m.goal_xy


# ---- from the mutation run (issue 9): what the hand-made cases above left open ----------

def test_distance_to_polyline_against_dense_sampling():
    # A polyline away from the origin with oblique segments, against an independent
    # second method: the distance to 20001 points along each segment (spacing below
    # 0.2 mm, so the sampled minimum is within 0.1 mm of the true one).
    # segments of 2.06, 1.58, 0.25 (shorter than 1 m: its squared length is below 1) and 2.5 m
    poly = np.array([[2.0, 1.0], [4.0, 1.5], [3.5, 3.0], [3.3, 2.85], [1.0, 2.5]])
    rng = np.random.default_rng(9)
    pts = rng.uniform([0.0, 0.0], [5.0, 4.0], (40, 2))
    # and points beside the short segment, whose nearest point lies inside it
    pts = np.vstack([pts, [[3.45, 2.86], [3.36, 2.97], [3.5, 2.8]]])
    s = np.linspace(0.0, 1.0, 20001)[:, None]
    dense = np.concatenate([a + s * (b - a) for a, b in zip(poly[:-1], poly[1:])])
    brute = np.min(np.hypot(*(pts[:, None, :] - dense[None, :, :]).transpose(2, 0, 1)), axis=1)
    np.testing.assert_allclose(distance_to_polyline(pts, poly), brute, atol=1e-4)
    # a one-point polyline is that point: (4, 6) is 5 from (1, 2)
    np.testing.assert_allclose(distance_to_polyline([[4.0, 6.0], [1.0, 2.0]], [[1.0, 2.0]]), [5.0, 0.0])


def test_a_file_that_is_not_utf8_is_refused_at_the_bad_byte(tmp_path):
    # byte 0xff at line 2, column 4 (1-based), after a first line of 7 characters
    bad = tmp_path / "bad.txt"
    bad.write_bytes(b"#######\n#S \xff  G#\n#######\n")
    with pytest.raises(MazeError, match=r"not UTF-8 text \(byte 0xff\)") as err:
        load_maze(bad)
    assert (err.value.line, err.value.column) == (2, 4)
    # and on the first line
    bad.write_bytes(b"#\xfe#\n")
    with pytest.raises(MazeError) as err:
        load_maze(bad)
    assert (err.value.line, err.value.column) == (1, 2)


def test_the_bad_byte_is_found_past_several_lines_and_a_leading_blank_line(tmp_path):
    # a blank first line, then the bad byte on line 4, column 2: the line counts every
    # newline before it from the very first byte, the column starts after the last one
    bad = tmp_path / "bad.txt"
    bad.write_bytes(b"\n#####\n#S G#\n#\x80###\n")
    with pytest.raises(MazeError) as err:
        load_maze(bad)
    assert (err.value.line, err.value.column) == (4, 2)
    # the only newline is the very first byte: the bad byte opens line 2
    bad.write_bytes(b"\n\x80#\n")
    with pytest.raises(MazeError) as err:
        load_maze(bad)
    assert (err.value.line, err.value.column) == (2, 1)


def test_the_largest_cell_is_10_m_inclusive():
    # MAX_CELL_M = 10 m is accepted; above it the header's value is refused where it stands
    assert parse_maze(ARCH_EXAMPLE.replace("0.5", "10"), "big").cell_m == 10.0
    with pytest.raises(MazeError, match=r"cell_m must be <= 10 m") as err:
        parse_maze(ARCH_EXAMPLE.replace("0.5", "10.5"), "huge")
    assert (err.value.name, err.value.line, err.value.column) == ("huge", 1, 11)


# ---- the planner's turn rule, against the module doc (mutation run, issue 9) -------------
# The rule: shortest path; among the shortest, fewest turns, a quarter turn 1 and a
# reversal 2, the first move counted from the start heading +x; then the moves, read
# from S, first in the order +x, +y, -x, -y.  Cells are (row, column), row 0 at the top,
# so +y is row - 1.  Waypoints: x = (c + 0.5) * 0.5, y = (n_rows - 1 - r + 0.5) * 0.5.

# (d_row, d_col) of +x, +y, -x, -y, the documented tie order
_RULE_ORDER = ((0, 1), (-1, 0), (0, -1), (1, 0))


def _rule_turns(a: tuple[int, int], b: tuple[int, int]) -> int:
    """Quarter turns from move a to move b, from the vectors: same 0, opposite 2, else 1."""
    dot = a[0] * b[0] + a[1] * b[1]
    return 0 if dot == 1 else (2 if dot == -1 else 1)


def brute_force_path(maze: Maze) -> list[tuple[int, int]]:
    """Every shortest path S -> G enumerated, the documented rule applied to the lot."""
    free = {(r, c) for r, row in enumerate(maze.grid) for c, ch in enumerate(row) if ch != "#"}
    dist = {maze.goal_cell: 0}
    queue = deque([maze.goal_cell])
    while queue:
        r, c = queue.popleft()
        for dr, dc in _RULE_ORDER:
            cell = (r + dr, c + dc)
            if cell in free and cell not in dist:
                dist[cell] = dist[(r, c)] + 1
                queue.append(cell)
    paths: list[list[tuple[int, int]]] = []

    def extend(path: list[tuple[int, int]]) -> None:
        r, c = path[-1]
        if (r, c) == maze.goal_cell:
            paths.append(list(path))
            return
        for dr, dc in _RULE_ORDER:
            cell = (r + dr, c + dc)
            if dist.get(cell, -1) == dist[(r, c)] - 1:
                extend(path + [cell])

    extend([maze.start_cell])

    def key(path):
        moves = [(b[0] - a[0], b[1] - a[1]) for a, b in zip(path, path[1:])]
        turns = sum(_rule_turns(a, b) for a, b in zip([(0, 1)] + moves, moves))
        return turns, [_RULE_ORDER.index(m) for m in moves]

    return min(paths, key=key)


def test_a_turn_from_south_to_east_is_a_quarter_turn():
    # S (3,1), G (2,4); every shortest path has 6 moves:
    #   E S E E N N  (below the wall (3,3)): 0 + 1 + 1 (S->E) + 0 + 1 + 0 = 3
    #   S E E E N N:                         1 + 1 (S->E) + 0 + 0 + 1 + 0 = 3
    #   N N E E E S  (over the top):         1 + 0 + 1 + 0 + 0 + 1 = 3
    #   N N E E S E:                         1 + 0 + 1 + 0 + 1 + 1 (S->E) = 4
    # Three paths tie at 3 turns; +x first takes E S E E N N.  (-y -> +x is
    # d_to - d_from = -3: one quarter turn, costed 2 if the difference were taken % 5,
    # which would leave N N E E E S the only 3.)
    m = parse_maze("######\n#    #\n# # G#\n#S # #\n#    #\n######", "south-east")
    assert path_cells(m) == [(3, 1), (3, 2), (4, 2), (4, 3), (4, 4), (3, 4), (2, 4)]
    # turn cells (3,2) (4,2) (4,4), then G (2,4); n_rows = 6: y = (5.5 - r) * 0.5
    assert plan_path(m) == [(1.25, 1.25), (1.25, 0.75), (2.25, 0.75), (2.25, 1.75)]
    assert path_cells(m) == brute_force_path(m)


def test_a_first_move_reversal_costs_two_and_ties_with_three_quarter_turns():
    # S (1,2), G (3,1), 3 moves:
    #   W S S: reversal of the +x heading (2) + W->S (1) + 0 = 3
    #   S W S: 1 + 1 + 1 = 3
    # A tie, and -x comes before -y: W S S.  (Were a reversal 3, S W S would win.)
    m = parse_maze("####\n# S#\n#  #\n#G##\n####", "reversal-tie")
    assert path_cells(m) == [(1, 2), (1, 1), (2, 1), (3, 1)]
    # turn cell (1,1), then G (3,1); n_rows = 5: y = (4.5 - r) * 0.5
    assert plan_path(m) == [(0.75, 1.75), (0.75, 0.75)]
    assert path_cells(m) == brute_force_path(m)


def test_the_move_with_the_fewest_remaining_turns_is_taken():
    # S (3,1), G (1,3); the only first move is N (1 turn).  From (2,1), heading N:
    #   N then E E: 0 + 1 = 1 more turn (N N E E: 2 in all)
    #   E then N E: 1 + 1 + 1 = 3 more      (N E N E: 4 in all)
    # So N N E E.  The two moves' own turns (0, 1) and remaining turns (1, 2) differ,
    # so taking the move with the most remaining turns would pick E.
    m = parse_maze("#####\n#  G#\n#  ##\n#S###\n#####", "fewest-remaining")
    assert path_cells(m) == [(3, 1), (2, 1), (1, 1), (1, 2), (1, 3)]
    # turn cell (1,1), then G (1,3); S is not a waypoint although its move turns
    assert plan_path(m) == [(0.75, 1.75), (1.75, 1.75)]
    assert path_cells(m) == brute_force_path(m)


def test_the_planner_agrees_with_a_brute_force_of_the_rule_on_small_grids():
    # 300 seeded random grids of 2x2 to 5x5 free-or-wall cells inside a wall border;
    # those with a path are compared with the enumeration of all shortest paths.
    rng = np.random.default_rng(26)
    compared = 0
    for _ in range(300):
        h, w = (int(v) for v in rng.integers(2, 6, size=2))
        grid = [["#" if rng.random() < 0.25 else " " for _ in range(w)] for _ in range(h)]
        cells = [(r, c) for r in range(h) for c in range(w)]
        i, j = rng.choice(len(cells), size=2, replace=False)
        (sr, sc), (gr, gc) = cells[i], cells[j]
        grid[sr][sc], grid[gr][gc] = "S", "G"
        text = "\n".join(["#" * (w + 2)] + ["#" + "".join(row) + "#" for row in grid] + ["#" * (w + 2)])
        try:
            m = parse_maze(text, "random")
        except MazeError:
            continue
        assert path_cells(m) == brute_force_path(m), text
        compared += 1
    assert compared > 150


def test_the_description_is_kept_across_header_lines():
    # the description, then cell_m, and the reverse; no description at all leaves ""
    grid = "####\n#SG#\n####"
    first = parse_maze("# description: a test maze\n# cell_m: 0.4\n" + grid, "d-first")
    assert (first.description, first.cell_m) == ("a test maze", 0.4)
    last = parse_maze("# cell_m: 0.4\n# description: a test maze\n" + grid, "d-last")
    assert (last.description, last.cell_m) == ("a test maze", 0.4)
    assert parse_maze("# cell_m: 0.4\n" + grid, "no-d").description == ""
    assert parse_maze(grid, "no-header").description == ""
