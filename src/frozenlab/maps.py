"""Lake maps: rows of ``S F H G`` as in Gymnasium's ``desc``.

A :class:`LakeMap` is an immutable, validated grid. ``S`` is the start, ``G`` the goal (the
frisbee), ``H`` a hole and ``F`` frozen ice. The built-in maps are ``"4x4"`` (the report's Figure 1)
and ``"10x10"`` (shipped as ``data/10x10.txt``; see :data:`BUILTIN_10X10_RECIPE`).
"""

from __future__ import annotations

import os
from collections import deque
from collections.abc import Iterable, Sequence
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["LakeMap", "MapError", "BUILTIN_10X10_RECIPE"]

TILES = "SFHG"

#: How the shipped 10x10 map was made; ``LakeMap.builtin("10x10")`` equals
#: ``LakeMap.random(10, hole_fraction=0.25, seed=BUILTIN_10X10_SEED)`` and a test checks it.
BUILTIN_10X10_RECIPE = (
    "LakeMap.random(10, hole_fraction=0.25, seed=s) for s = 0, 1, 2, ... ; the first seed whose "
    "shortest path is 18 moves (the Manhattan distance, so no detour is forced) and whose start "
    "and goal each have two open neighbours"
)
BUILTIN_10X10_SEED = 2


class MapError(ValueError):
    """A lake map that cannot be used, with the row/column of the problem where there is one."""


def _neighbours(r: int, c: int, nrows: int, ncols: int):
    if c > 0:
        yield r, c - 1
    if r < nrows - 1:
        yield r + 1, c
    if c < ncols - 1:
        yield r, c + 1
    if r > 0:
        yield r - 1, c


class LakeMap:
    """A validated, immutable frozen-lake grid.

    Build one with :meth:`parse`, :meth:`load`, :meth:`builtin` or :meth:`random`.
    Equal maps compare equal and hash alike; ``str(lake)`` gives the rows, one per line.
    """

    __slots__ = ("_rows", "_grid")

    def __init__(self, rows: Sequence[str]):
        rows = tuple(rows)
        _validate(rows)
        self._rows = rows
        self._grid = np.array([list(r) for r in rows], dtype="<U1")

    # ----------------------------------------------------------------- constructors
    @classmethod
    def parse(cls, source: str | Sequence[str] | LakeMap) -> LakeMap:
        """Parse a map from a list of row strings or one string with a row per line.

        Blank lines and surrounding whitespace are ignored; letters are case-insensitive.
        """
        if isinstance(source, LakeMap):
            return source
        if isinstance(source, bytes):
            source = source.decode()
        if isinstance(source, str):
            lines = source.splitlines()
        elif isinstance(source, Iterable):
            lines = list(source)
            for i, line in enumerate(lines):
                if not isinstance(line, str | bytes):
                    raise MapError(f"map row {i}: expected a string of S/F/H/G, got {line!r}")
            lines = [ln.decode() if isinstance(ln, bytes) else ln for ln in lines]
        else:
            raise MapError(f"map: expected rows of S/F/H/G, got {type(source).__name__}")
        rows = [ln.strip().upper() for ln in lines if ln.strip()]
        return cls(rows)

    @classmethod
    def load(cls, path: str | os.PathLike) -> LakeMap:
        """Read a map from a text file with one row per line."""
        p = Path(path)
        try:
            text = p.read_text()
        except FileNotFoundError:
            raise MapError(f"map file {str(p)!r}: no such file") from None
        except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
            why = exc.__class__.__name__
            raise MapError(f"map file {str(p)!r}: cannot read it ({why})") from None
        try:
            return cls.parse(text)
        except MapError as exc:
            raise MapError(f"map file {str(p)!r}: {exc}") from None

    @classmethod
    def builtin(cls, name: str) -> LakeMap:
        """The built-in maps: ``"4x4"`` (the report's Figure 1), ``"8x8"`` (Gymnasium's
        ``FrozenLake-v1`` with ``map_name="8x8"``) and ``"10x10"``."""
        if name == "4x4":
            return cls(("SFFF", "FHFH", "FFFH", "HFFG"))
        if name == "8x8":
            return cls(GYMNASIUM_8X8)
        if name == "10x10":
            text = resources.files("frozenlab").joinpath("data/10x10.txt").read_text()
            return cls.parse(text)
        raise MapError(f"map {name!r}: unknown built-in map, expected one of {BUILTIN_NAMES}")

    @classmethod
    def resolve(cls, spec: str | Sequence[str] | LakeMap) -> LakeMap:
        """A map from a built-in name, a file path, rows, a :class:`LakeMap`, or its
        :attr:`spelling` (rows joined by ``/``, ``"SFF/FHF/FFG"``)."""
        if isinstance(spec, LakeMap):
            return spec
        if isinstance(spec, str) and "\n" not in spec:
            if spec in BUILTIN_NAMES:
                return cls.builtin(spec)
            if os.path.exists(spec):
                return cls.load(spec)
            if "/" in spec and set(spec.upper()) <= set(TILES + "/"):
                return cls.parse(spec.split("/"))
            raise MapError(
                f"map {spec!r}: not a built-in map ({', '.join(BUILTIN_NAMES)}), an "
                "existing file nor rows joined by '/' (e.g. SFF/FHF/FFG)"
            )
        return cls.parse(spec)

    @classmethod
    def random(
        cls,
        size: int | tuple[int, int],
        hole_fraction: float = 0.25,
        seed: int | np.random.SeedSequence | None = None,
        *,
        max_tries: int = 10_000,
        shortest: int | None = None,
        open_corners: bool = False,
    ) -> LakeMap:
        """A random lake with exactly ``round(hole_fraction * cells)`` holes and a path S→G.

        ``S`` is top-left and ``G`` bottom-right; holes are never placed on either. The map is a
        pure function of ``(size, hole_fraction, seed)`` (its own ``SeedSequence``, independent of
        any episode seed): holes are drawn uniformly without replacement and the draw is repeated
        (rejection sampling) until the goal is reachable, and, when asked, until the shortest
        path is ``shortest`` moves and (``open_corners``) the start and the goal each have two
        open neighbours: ``LakeMap.random(10, 0.25, seed, shortest=18, open_corners=True)`` is
        a lake like the report's 10x10 one (:data:`BUILTIN_10X10_RECIPE` without its seed).
        Without them the draws are those of before, so the same seed gives the same map.
        """
        nrows, ncols = _shape_arg(size)
        if shortest is not None and (isinstance(shortest, bool) or not isinstance(shortest, int)
                                     or shortest < 1):
            raise MapError(f"shortest: expected a number of moves >= 1, got {shortest!r}")
        if isinstance(hole_fraction, bool) or not isinstance(hole_fraction, int | float):
            raise MapError(f"hole_fraction: expected a number in [0, 1), got {hole_fraction!r}")
        if not 0.0 <= float(hole_fraction) < 1.0:
            raise MapError(f"hole_fraction: expected a number in [0, 1), got {hole_fraction!r}")
        cells = nrows * ncols
        n_holes = int(round(hole_fraction * cells))
        # A monotone staircase path from S to G needs nrows + ncols - 1 open cells.
        max_holes = cells - (nrows + ncols - 1)
        if n_holes > max_holes:
            raise MapError(
                f"hole_fraction: {hole_fraction} gives {n_holes} holes on a {nrows}x{ncols} lake, "
                f"but at most {max_holes} leave room for a path from S to G"
            )
        rng = np.random.default_rng(seed)
        free = np.arange(1, cells - 1)  # every cell but S (0) and G (cells - 1)
        for _ in range(max_tries):
            grid = np.full(cells, "F", dtype="<U1")
            grid[0], grid[-1] = "S", "G"
            grid[rng.choice(free, size=n_holes, replace=False)] = "H"
            grid = grid.reshape(nrows, ncols)
            moves = _bfs_distance(grid)
            if moves is None or (shortest is not None and moves != shortest):
                continue
            if open_corners and not (_open_neighbours(grid, 0, 0) == 2
                                     and _open_neighbours(grid, nrows - 1, ncols - 1) == 2):
                continue
            return cls(["".join(row) for row in grid])
        wanted = (f" of {shortest} moves" if shortest is not None else "") + (
            " and two open neighbours of S and of G" if open_corners else "")
        raise MapError(
            f"hole_fraction: no map with a path from S to G{wanted} found in {max_tries} draws "
            f"({n_holes} holes on {nrows}x{ncols}); use fewer holes"
            + (" or other conditions" if wanted else "")
        )

    # ----------------------------------------------------------------- properties
    @property
    def spelling(self) -> str:
        """The map as one word that :meth:`resolve` (and ``frozenlab train --map``) reads back:
        its built-in name if it is a built-in map, else its rows joined by ``/``."""
        for name in BUILTIN_NAMES:
            if self == LakeMap.builtin(name):
                return name
        return "/".join(self.rows)

    @property
    def rows(self) -> tuple[str, ...]:
        return self._rows

    @property
    def grid(self) -> np.ndarray:
        """The tiles as a (nrows, ncols) array of one-letter strings (a copy)."""
        return self._grid.copy()

    @property
    def shape(self) -> tuple[int, int]:
        return len(self._rows), len(self._rows[0])

    @property
    def nrows(self) -> int:
        return len(self._rows)

    @property
    def ncols(self) -> int:
        return len(self._rows[0])

    @property
    def n_states(self) -> int:
        return self.nrows * self.ncols

    @property
    def n_holes(self) -> int:
        return int((self._grid == "H").sum())

    @property
    def start(self) -> tuple[int, int]:
        r, c = np.argwhere(self._grid == "S")[0]
        return int(r), int(c)

    @property
    def goal(self) -> tuple[int, int]:
        r, c = np.argwhere(self._grid == "G")[0]
        return int(r), int(c)

    def state(self, row: int, col: int) -> int:
        """The state index ``row * ncols + col``."""
        return row * self.ncols + col

    def shortest_path_length(self) -> int:
        """Moves on the shortest hole-free path from S to G (breadth-first search)."""
        d = _bfs_distance(self._grid)
        assert d is not None  # validated at construction
        return d

    # ----------------------------------------------------------------- dunder
    def __eq__(self, other: object) -> bool:
        return isinstance(other, LakeMap) and self._rows == other._rows

    def __hash__(self) -> int:
        return hash(self._rows)

    def __str__(self) -> str:
        return "\n".join(self._rows)

    def __repr__(self) -> str:
        return f"LakeMap({list(self._rows)!r})"

    def __reduce__(self):
        return (LakeMap, (self._rows,))


BUILTIN_NAMES = ("4x4", "8x8", "10x10")
#: Gymnasium's 8x8 map (``FrozenLake-v1``, ``map_name="8x8"``), as users know it.
GYMNASIUM_8X8 = ("SFFFFFFF", "FFFFFFFF", "FFFHFFFF", "FFFFFHFF", "FFFHFFFF", "FHHFFFHF",
                 "FHFFHFHF", "FFFHFFFG")


def _shape_arg(size) -> tuple[int, int]:
    if isinstance(size, bool):
        raise MapError(f"size: expected an int >= 2 or (rows, cols), got {size!r}")
    if isinstance(size, int | np.integer):
        shape = (int(size), int(size))
    elif isinstance(size, Sequence) and len(size) == 2 and all(
        isinstance(v, int | np.integer) and not isinstance(v, bool) for v in size
    ):
        shape = (int(size[0]), int(size[1]))
    else:
        raise MapError(f"size: expected an int >= 2 or (rows, cols), got {size!r}")
    if min(shape) < 2:
        raise MapError(f"size: each side must be at least 2, got {shape[0]}x{shape[1]}")
    return shape


def _validate(rows: tuple[str, ...]) -> None:
    if not rows:
        raise MapError("map is empty: expected rows of S/F/H/G")
    width = len(rows[0])
    for i, row in enumerate(rows):
        if not isinstance(row, str):
            raise MapError(f"map row {i}: expected a string, got {row!r}")
        if len(row) != width:
            raise MapError(f"map row {i}: has {len(row)} columns, row 0 has {width} (ragged map)")
        for j, ch in enumerate(row):
            if ch not in TILES:
                raise MapError(
                    f"map row {i}, column {j}: unknown tile {ch!r}, expected S, F, H or G")
    if len(rows) < 2 or width < 2:
        raise MapError(f"map is {len(rows)}x{width}: each side must be at least 2")
    for tile, name in (("S", "start"), ("G", "goal")):
        where = [(i, j) for i, row in enumerate(rows) for j, ch in enumerate(row) if ch == tile]
        if not where:
            raise MapError(f"map has no {tile} ({name}) tile")
        if len(where) > 1:
            cells = ", ".join(f"row {i} column {j}" for i, j in where)
            raise MapError(f"map has {len(where)} {tile} ({name}) tiles, expected one: {cells}")
    grid = np.array([list(r) for r in rows], dtype="<U1")
    if _bfs_distance(grid) is None:
        gr, gc = (int(v) for v in np.argwhere(grid == "G")[0])
        raise MapError(f"map: goal at row {gr}, column {gc} is unreachable from the start")


def _open_neighbours(grid: np.ndarray, r: int, c: int) -> int:
    """How many of the cell's 4-neighbours on the grid are not holes."""
    nrows, ncols = grid.shape
    return sum(grid[nr, nc] != "H" for nr, nc in _neighbours(r, c, nrows, ncols))


def _bfs_distance(grid: np.ndarray) -> int | None:
    """Moves on the shortest path from S to G avoiding holes, or None. Iterative (no recursion)."""
    nrows, ncols = grid.shape
    (sr, sc), (gr, gc) = np.argwhere(grid == "S")[0], np.argwhere(grid == "G")[0]
    blocked = grid == "H"
    dist = np.full((nrows, ncols), -1, dtype=np.int64)
    dist[sr, sc] = 0
    queue = deque([(int(sr), int(sc))])
    while queue:
        r, c = queue.popleft()
        if r == gr and c == gc:
            return int(dist[r, c])
        for nr, nc in _neighbours(r, c, nrows, ncols):
            if dist[nr, nc] < 0 and not blocked[nr, nc]:
                dist[nr, nc] = dist[r, c] + 1
                queue.append((nr, nc))
    return None
