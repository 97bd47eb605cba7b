"""Loading a scenario: parse, validate, and report every problem with its location."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
from pydantic import (
    ValidationError,
)

from ..geometry import Grid
from .bundled import bundled_scenarios
from .limits import ENV, Limits, fmt_bytes
from .problems import Loc, Problem, ScenarioError, fmt_loc
from .rosmap import MapFiles, load_map
from .schema import (
    Obstacle,
    Scenario,
    body_problems,
)
from .translate import (
    problems_from,
)
from .yaml12 import (
    Marked,
    compose,
)


def parse_scenario(text: str, path: str = "<string>", *, stem: str | None = None,
                   limits: Limits | None = None) -> Scenario:
    """Validate scenario YAML text; raise ScenarioError with every located problem.

    `limits` (default: `Limits.from_env()`) bounds nesting, aliases, obstacles and memory."""
    lim = limits or Limits.from_env()
    marked = compose(text, path, lim)
    data = marked.data
    if data is None:
        raise ScenarioError(
            [Problem(path, 1, 1, "", "file is empty; a scenario needs at least robot and goal")]
        )
    if not isinstance(data, dict):
        m = marked.values[()]
        raise ScenarioError(
            [Problem(path, m.line + 1, m.column + 1, "",
                     f"a scenario must be a mapping of keys, got a {type(data).__name__}")]
        )
    obstacles = data.get("obstacles")
    if isinstance(obstacles, list) and len(obstacles) > lim.max_obstacles:
        raise ScenarioError([_at(marked, path, ("obstacles",), (
            f"{len(obstacles):,} obstacles, more than the limit of {lim.max_obstacles:,}; "
            f"raise it with --max-obstacles N or {ENV['max_obstacles']}"))])
    if data.get("name") is None and stem is not None:
        data = {**data, "name": stem}
    # files the scenario refers to (e.g. planner.fuzzy.eta.file) are relative to it
    base = Path(path).parent if path not in ("<string>", "-", "<stdin>") else Path.cwd()
    try:
        scn = Scenario.model_validate(data, context={"base_dir": str(base)})
    except ValidationError as exc:
        raise ScenarioError(problems_from(exc, marked, path)) from None
    if scn.map is not None or any(ob.map is not None for ob in scn.obstacles):
        scn = _with_maps(scn, marked, path, base)
    _check_memory(scn, marked, path, lim)
    return scn


def _with_maps(scn: Scenario, marked: Marked, path: str, base: Path) -> Scenario:
    """The scenario with its maps read (`_read_maps`), its problems located in the file."""
    out, problems = _read_maps(scn, base)
    if problems:
        raise ScenarioError([_at(marked, path, loc, msg) for loc, msg in problems])
    return out


def with_maps(scn: Scenario, base: Path | None = None) -> Scenario:
    """A scenario validated from data (a sweep's drawn world, say) with its maps read, as
    `load_scenario` reads them: relative map paths are taken from `base` (default: the
    working directory). Raises ScenarioError for a missing map file or a start or goal in
    a wall; unchanged when it has no map."""
    if scn.map is None and all(ob.map is None for ob in scn.obstacles):
        return scn
    out, problems = _read_maps(scn, base or Path.cwd())
    if problems:
        raise ScenarioError([Problem(scn.name or "<scenario>", None, None, fmt_loc(loc), msg)
                             for loc, msg in problems])
    return out


def _read_maps(scn: Scenario, base: Path) -> tuple[Scenario, list[tuple[Loc, str]]]:
    """The scenario with its maps read: a top-level `map` becomes the last obstacle (named
    'map'), each map obstacle gets its body (geometry.Grid) and an absolute `yaml` path (so
    the resolved scenario in a log reads back on its own); and the problems of start and goal
    against the walls (or of a missing map file)."""
    obstacles = list(scn.obstacles)
    sources: list[Loc] = [("obstacles", i, "map", "yaml") for i in range(len(obstacles))]
    if scn.map is not None:
        obstacles.append(Obstacle(name="map", map=scn.map, influence=scn.map.influence))
        sources.append(("map", "yaml"))
    for i, ob in enumerate(obstacles):
        if ob.map is None:
            continue
        ref = Path(ob.map.yaml).expanduser()
        where = (ref if ref.is_absolute() else base / ref).resolve()
        if not where.is_file():
            why = (f"{str(where)!r} is a folder, not a map.yaml file" if where.is_dir()
                   else f"no such map file {str(where)!r}")
            return scn, [(sources[i], why)]
        new = ob.model_copy(update={"map": ob.map.model_copy(update={"yaml": str(where)})})
        new._body, new._map_files = _grid(where, ob.map.unknown, scn.units.meters_per_unit)
        if not np.isfinite(new._body.sdf).all():  # no wall anywhere: ρ would be infinite
            return scn, [(sources[i], f"the map {where.name} has no cell to avoid (no "
                          "occupied cell, and unknown cells free): leave the map out, or "
                          "give it unknown: occupied")]
        obstacles[i] = new
    out = scn.model_copy(update={"obstacles": obstacles, "map": None})
    return out, body_problems(out, [i for i, ob in enumerate(obstacles) if ob.map is not None])


@functools.lru_cache(maxsize=8)
def _grid_cached(path: Path, mtime: int, size: int, unknown: str, mpu: float
                 ) -> tuple[Grid, MapFiles]:
    m = load_map(path)
    x, y, yaw = m.origin
    return Grid.from_cells(m.cells, m.resolution / mpu, (x / mpu, y / mpu), yaw,
                           unknown_occupied=unknown == "occupied"), m.files


def _grid(path: Path, unknown: str, mpu: float) -> tuple[Grid, MapFiles]:
    """A map's body in scenario units and the files it was read from, read once per file
    version (a compare or a sweep loads the same map for every run)."""
    st = path.stat()
    return _grid_cached(path, st.st_mtime_ns, st.st_size, unknown, mpu)


def _at(marked: Marked, path: str, loc: Loc, message: str) -> Problem:
    """A problem at the value of `loc`, or the nearest enclosing value the file has."""
    for n in range(len(loc), -1, -1):
        m = marked.values.get(loc[:n])
        if m is not None:
            return Problem(path, m.line + 1, m.column + 1, fmt_loc(loc), message)
    return Problem(path, None, None, fmt_loc(loc), message)


def _check_memory(scn: Scenario, marked: Marked, path: str, lim: Limits) -> None:
    """`max_steps` × bodies against the memory limit: refuse a run that cannot fit before it
    has simulated for an hour. A streamed run holds a fixed chunk of steps: not checked."""
    if lim.streamed:
        return
    need = (scn.sim.max_steps + 1) * lim.step_bytes(len(scn.obstacles))
    if need > lim.max_memory_bytes:
        raise ScenarioError([_at(marked, path, ("sim", "max_steps"), (
            f"{scn.sim.max_steps:,} steps × {len(scn.obstacles) + 1} "
            f"bod{'y' if not scn.obstacles else 'ies'} would hold about "
            f"{fmt_bytes(need)} in memory, more than the limit of "
            f"{fmt_bytes(lim.max_memory_bytes)}; lower max_steps, or raise the limit with "
            f"{ENV['max_memory_bytes']}=SIZE (e.g. 32G)"))])


def load_scenario(path: str | Path, *, limits: Limits | None = None) -> Scenario:
    """Load and validate a scenario file (`-`: standard input, named "stdin" unless it sets
    `name`). Raises ScenarioError (a ValueError) on any problem.

    `limits` (default: `Limits.from_env()`) also bounds the file's size."""
    p = Path(path)
    lim = limits or Limits.from_env()
    line = column = None
    stdin = str(path) == "-"
    if stdin:
        p = Path("<stdin>")
    try:
        if stdin:
            raw = sys.stdin.buffer.read(lim.max_file_bytes + 1)
        else:
            with p.open("rb") as f:  # never more than the limit into memory
                raw = f.read(lim.max_file_bytes + 1)
        if len(raw) > lim.max_file_bytes:
            raise ScenarioError([Problem(str(p), None, None, "", (
                f"larger than the limit of {fmt_bytes(lim.max_file_bytes)} for a scenario "
                f"file; raise it with {ENV['max_file_bytes']}=SIZE (e.g. 64M)"))])
        text = raw.decode("utf-8")
    except FileNotFoundError:
        why = "no such file"
        if p.suffix in (".yaml", ".yml") and p.stem in bundled_scenarios() and len(p.parts) == 1:
            why += (f"; {p.stem!r} (without {p.suffix}) is a bundled scenario: "
                    f"`fuzzapf run {p.stem}`")
    except IsADirectoryError:
        why = "is a directory, not a scenario file"
    except UnicodeDecodeError as exc:
        before = raw[: exc.start]
        line = before.count(b"\n") + 1
        # column in characters of the valid text before the bad byte on its line
        column = len(before[before.rfind(b"\n") + 1:].decode("utf-8", "replace")) + 1
        why = (f"not UTF-8 text (the byte 0x{raw[exc.start]:02x} here is not valid UTF-8);"
               " save the file as UTF-8")
    except OSError as exc:
        why = f"cannot read: {exc.strerror or exc}"
    else:
        return parse_scenario(text, str(p), stem="stdin" if stdin else p.stem, limits=lim)
    raise ScenarioError([Problem(str(p), line, column, "", why)])
