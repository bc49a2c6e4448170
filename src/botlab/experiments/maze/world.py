"""Maze worlds: the text format (docs/path_follower.md, its grammar and coordinates),
its parser and the planner that turns a maze into the path the follower drives (the
shortest 4-connected path of free cells, the fewest turns among those).
Walls are given as rectangles and as a grid
(``Maze.wall_grid()``, bottom row first, the simulator's layout).

    >>> m = parse_maze("#####\n#S G#\n#####", "tiny")
    >>> m.start_pose, m.goal_xy
    ((0.75, 0.75, 0.0), (1.75, 0.75))
    >>> plan_path(m)
    [(1.75, 0.75)]
"""

from __future__ import annotations

import functools
import math
import os
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from botlab.tomlkeys import byte_position
from botlab.experiments.maze.options import shipped_worlds

DEFAULT_CELL_M = 0.5
WALL = "#"
FREE = " ."
START = "S"
GOAL = "G"
GRID_CHARS = WALL + FREE + START + GOAL

Cell = tuple[int, int]  # (row, column), row 0 = the first grid line

# Moves as (d_row, d_col) in the tie order: +x, +y, -x, -y.  Row indices grow
# downwards, so +y is d_row = -1.
MOVES: tuple[Cell, ...] = ((0, 1), (-1, 0), (0, -1), (1, 0))
EAST = 0

# Cells wider than this are no maze for a small robot (a typo in cell_m);
# the narrowest a robot can pass is checked against its profile when driven.
MAX_CELL_M = 10.0

_HEADER = re.compile(r"#\s*(?P<key>[a-z_][a-z0-9_]*)\s*:\s*(?P<value>.*?)\s*$")
_HEADER_START = re.compile(r"#\s*[a-z]")


class MazeError(ValueError):
    """A malformed maze; ``line`` and ``column`` are 1-based."""

    def __init__(self, name: str, line: int, column: int, message: str) -> None:
        super().__init__(f"{name}:{line}:{column}: {message}")
        self.name = name
        self.line = line
        self.column = column
        self.reason = message


@dataclass(frozen=True)
class Maze:
    name: str
    cell_m: float
    grid: tuple[str, ...]            # rows as written, S and G included
    start_cell: Cell
    goal_cell: Cell
    walls: tuple[tuple[float, float, float, float], ...]  # (x0, y0, x1, y1) m
    description: str = ""

    @property
    def n_rows(self) -> int:
        return len(self.grid)

    @property
    def n_cols(self) -> int:
        return len(self.grid[0])

    @property
    def size_m(self) -> tuple[float, float]:
        """(width, height) of the maze in metres."""
        return self.n_cols * self.cell_m, self.n_rows * self.cell_m

    def cell_center(self, cell: Cell) -> tuple[float, float]:
        r, c = cell
        return (c + 0.5) * self.cell_m, (self.n_rows - 1 - r + 0.5) * self.cell_m

    def is_free(self, cell: Cell) -> bool:
        r, c = cell
        return 0 <= r < self.n_rows and 0 <= c < self.n_cols and self.grid[r][c] != WALL

    @property
    def start_pose(self) -> tuple[float, float, float]:
        """(x_m, y_m, heading_rad): the centre of S, heading +x."""
        x, y = self.cell_center(self.start_cell)
        return x, y, 0.0

    @property
    def goal_xy(self) -> tuple[float, float]:
        return self.cell_center(self.goal_cell)

    def wall_grid(self) -> np.ndarray:
        """(n_rows, n_cols) uint8, 1 = wall, row 0 = the bottom line of the file:
        the layout of the simulator's world (sim_world.h, walls[j * width + i]
        with cell (i, j) spanning [i cell_m, (i+1) cell_m] x [j cell_m, (j+1) cell_m])."""
        rows = [[1 if ch == WALL else 0 for ch in row] for row in reversed(self.grid)]
        return np.array(rows, dtype=np.uint8)


def _parse_header(name: str, lineno: int, raw: str, cell_m: float, description: str) -> tuple[float, str]:
    match = _HEADER.fullmatch(raw)
    if match is None:
        raise MazeError(name, lineno, 1, f"bad header line {raw!r}: expected '# key: value'")
    key, value = match.group("key"), match.group("value")
    value_col = match.start("value") + 1
    if key == "cell_m":
        try:
            cell_m = float(value)
        except ValueError:
            raise MazeError(name, lineno, value_col, f"cell_m must be a number, not {value!r}") from None
        if not math.isfinite(cell_m) or cell_m <= 0.0:
            raise MazeError(name, lineno, value_col, f"cell_m must be finite and > 0, not {value!r}")
        if cell_m > MAX_CELL_M:
            raise MazeError(name, lineno, value_col, f"cell_m must be <= {MAX_CELL_M:g} m (a maze for a small "
                                                     f"robot), not {value!r}")
        return cell_m, description
    if key == "description":
        return cell_m, value
    raise MazeError(name, lineno, match.start("key") + 1,
                    f"unknown header key {key!r} (known: cell_m, description)")


def parse_maze(text: str, name: str = "<maze>") -> Maze:
    """Parses a maze; a malformed one raises MazeError naming line and column."""
    lines = text.splitlines()
    cell_m, description = DEFAULT_CELL_M, ""
    i = 0
    while i < len(lines) and _HEADER_START.match(lines[i]):
        cell_m, description = _parse_header(name, i + 1, lines[i], cell_m, description)
        i += 1
    first_grid = i
    # Trailing blank lines are the end of the file, not rows.
    end = len(lines)
    while end > first_grid and lines[end - 1].strip() == "":
        end -= 1
    rows = lines[first_grid:end]
    if not rows:
        raise MazeError(name, first_grid + 1, 1, "no grid rows")

    width = len(rows[0])
    start: tuple[Cell, int, int] | None = None
    goal: tuple[Cell, int, int] | None = None
    for r, row in enumerate(rows):
        lineno = first_grid + r + 1
        for c, ch in enumerate(row):
            if ch not in GRID_CHARS:
                raise MazeError(name, lineno, c + 1,
                                f"unknown character {ch!r} (use '#' wall, ' ' or '.' free, 'S', 'G')")
            if ch in (START, GOAL):
                seen = start if ch == START else goal
                if seen is not None:
                    raise MazeError(name, lineno, c + 1,
                                    f"second {ch!r} (the first is at line {seen[1]}, column {seen[2]})")
                if ch == START:
                    start = ((r, c), lineno, c + 1)
                else:
                    goal = ((r, c), lineno, c + 1)
        if len(row) != width:
            raise MazeError(name, lineno, min(len(row), width) + 1,
                            f"ragged row: {len(row)} characters, the first row has {width}")
    last_line, last_col = first_grid + len(rows), width + 1
    if start is None:
        raise MazeError(name, last_line, last_col, "no 'S' (start) in the maze")
    if goal is None:
        raise MazeError(name, last_line, last_col, "no 'G' (goal) in the maze")

    maze = Maze(name=name, cell_m=cell_m, grid=tuple(rows), start_cell=start[0], goal_cell=goal[0],
                walls=_wall_rectangles(rows, cell_m), description=description)
    if _distances_to(maze, maze.goal_cell)[maze.start_cell] < 0:
        raise MazeError(name, goal[1], goal[2],
                        f"no 4-connected path of free cells from 'S' (line {start[1]}, column "
                        f"{start[2]}) to 'G'")
    return maze


def _wall_rectangles(rows: list[str], cell_m: float) -> tuple[tuple[float, float, float, float], ...]:
    n_rows = len(rows)
    rects = []
    for r, row in enumerate(rows):
        y0 = (n_rows - 1 - r) * cell_m
        for run in re.finditer(r"#+", row):
            rects.append((run.start() * cell_m, y0, run.end() * cell_m, y0 + cell_m))
    return tuple(rects)


def _distances_to(maze: Maze, target: Cell) -> np.ndarray:
    """4-connected BFS distance in cells from every cell to target (-1: none)."""
    dist = np.full((maze.n_rows, maze.n_cols), -1, dtype=np.int64)
    dist[target] = 0
    frontier = [target]
    while frontier:
        nxt = []
        for r, c in frontier:
            for dr, dc in MOVES:
                cell = (r + dr, c + dc)
                if maze.is_free(cell) and dist[cell] < 0:
                    dist[cell] = dist[r, c] + 1
                    nxt.append(cell)
        frontier = nxt
    return dist


def _turns(d_from: int, d_to: int) -> int:
    """Quarter turns between two move directions (0, 1 or 2)."""
    diff = (d_to - d_from) % 4
    return 2 if diff == 2 else (0 if diff == 0 else 1)


def path_cells(maze: Maze) -> list[Cell]:
    """The planned path's cells from S to G (the tie rule of the module doc)."""
    return list(_path_cells(maze))


@functools.lru_cache(maxsize=64)
def _path_cells(maze: Maze) -> tuple[Cell, ...]:
    """path_cells, planned once per maze (a maze is frozen; a sweep runs it thousands of times)."""
    dist = _distances_to(maze, maze.goal_cell)
    # remaining[r, c, d]: fewest turns from cell (r, c), arrived moving in d,
    # to G along a shortest path; filled in order of increasing distance.
    big = 1 << 30
    remaining = np.full((maze.n_rows, maze.n_cols, 4), big, dtype=np.int64)
    remaining[maze.goal_cell] = 0
    order = sorted((int(dist[r, c]), r, c) for r in range(maze.n_rows) for c in range(maze.n_cols)
                   if dist[r, c] > 0)

    def downhill(cell: Cell):
        r, c = cell
        for d, (dr, dc) in enumerate(MOVES):
            nxt = (r + dr, c + dc)
            if maze.is_free(nxt) and dist[nxt] == dist[cell] - 1:
                yield d, nxt

    for _, r, c in order:
        for d_in in range(4):
            remaining[r, c, d_in] = min(_turns(d_in, d) + remaining[nxt][d] for d, nxt in downhill((r, c)))

    cells = [maze.start_cell]
    heading = EAST
    while cells[-1] != maze.goal_cell:
        # min() keeps the first of equal costs, and downhill() yields in the tie order.
        d, nxt = min(downhill(cells[-1]), key=lambda m: _turns(heading, m[0]) + remaining[m[1]][m[0]])
        cells.append(nxt)
        heading = d
    return tuple(cells)


def plan_path(maze: Maze) -> list[tuple[float, float]]:
    """Waypoints (x_m, y_m): the centres of the turning cells and of G."""
    cells = path_cells(maze)
    waypoints = []
    for prev, cell, nxt in zip(cells, cells[1:], cells[2:]):
        if (cell[0] - prev[0], cell[1] - prev[1]) != (nxt[0] - cell[0], nxt[1] - cell[1]):
            waypoints.append(maze.cell_center(cell))
    waypoints.append(maze.cell_center(maze.goal_cell))
    return waypoints


def planned_polyline(maze: Maze) -> np.ndarray:
    """The planned path as an (n, 2) array: the centre of S, then the waypoints."""
    return np.array([maze.cell_center(maze.start_cell), *plan_path(maze)], dtype=float)


def distance_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance of each point (m, 2) to the nearest segment of a polyline (n, 2):
    the cross-track error of a driven path against the planned one."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    poly = np.asarray(polyline, dtype=float).reshape(-1, 2)
    if len(poly) == 1:
        return np.hypot(*(p - poly[0]).T)
    a, b = poly[:-1], poly[1:]
    d = b - a
    len2 = np.einsum("ij,ij->i", d, d)
    rel = p[:, None, :] - a[None, :, :]
    t = np.clip(np.einsum("mij,ij->mi", rel, d) / np.where(len2 > 0, len2, 1.0), 0.0, 1.0)
    closest = a[None, :, :] + t[..., None] * d[None, :, :]
    return np.min(np.hypot(*(p[:, None, :] - closest).transpose(2, 0, 1)), axis=1)


def resolve_world_path(name_or_path: str | os.PathLike[str]) -> Path:
    """A shipped maze's name, or the path of a maze file."""
    text = str(name_or_path)
    if text in shipped_worlds():
        return Path(str(resources.files("botlab") / "worlds" / f"{text}.txt"))
    path = Path(text)
    if path.is_file():
        return path
    raise ValueError(f"unknown world {text!r}; valid: {', '.join(shipped_worlds())} or a path to a maze file")


def load_maze(name_or_path: str | os.PathLike[str]) -> Maze:
    """Loads a shipped maze by name or a maze file by path; refuses malformed ones."""
    path = resolve_world_path(name_or_path)
    name = path.stem if str(name_or_path) in shipped_worlds() else str(path)
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        line, column = byte_position(raw, error.start)
        raise MazeError(name, line, column, f"not UTF-8 text (byte 0x{raw[error.start]:02x}); "
                                            "is this a binary file?") from None
    return parse_maze(text, name)


__all__ = [
    "DEFAULT_CELL_M", "Maze", "MazeError", "distance_to_polyline", "load_maze", "parse_maze",
    "path_cells", "plan_path", "planned_polyline", "resolve_world_path", "shipped_worlds",
]
