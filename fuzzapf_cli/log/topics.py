"""The log's layout: format version, topics, channels and the shipped schemas.

Every Record field lives in exactly one flat topic (`FIELD_TOPICS`), so the reader can
rebuild the engine's arrays exactly.
"""

from __future__ import annotations

import json
import math
from functools import cache
from importlib import resources
from typing import Literal

from .. import __version__
from ..errors import FuzzapfError

FORMAT = "fuzzapf-log/1"  # bump when the layout changes incompatibly
LIBRARY = f"fuzzapf {__version__}"  # the mcap default would embed mcap's own version
FRAME = "world"  # fixed frame of every scene entity and pose
ROBOT_FRAME = "robot"  # child frame published on /tf, for the 3D panel's follow mode
MCAP_MAGIC = b"\x89MCAP0\r\n"

PATH_MESSAGES = 50  # aim for about this many /robot/path messages per run
PATH_MIN_EVERY = 10  # ... but never more often than every 10th step
PATH_MAX_POSES = 500  # the trail in one path message keeps at most this many poses
BLOCK = 1024  # steps converted to text at a time (bounds memory on long runs)

Kind = Literal["scalar", "vec", "vecs", "list"]  # (N,), (N, 2), (N, k, 2), (N, k)

# Record field -> (topic, JSON key, kind). Every field of Record.FIELDS must be here, and the
# schema file of its topic (schemas/fuzzapf/*.json) must list the key; tests check both.
FIELD_TOPICS: dict[str, tuple[str, str, Kind]] = {
    "t": ("/state", "t", "scalar"),
    "robot": ("/state", "robot", "vec"),
    "robot_vel": ("/state", "robot_vel", "vec"),
    "goal": ("/state", "goal", "vec"),
    "goal_vel": ("/state", "goal_vel", "vec"),
    "obstacles": ("/state", "obstacles", "vecs"),
    "obstacle_vel": ("/state", "obstacle_vel", "vecs"),
    "clearance": ("/state", "clearance", "list"),
    "heading": ("/state", "heading", "scalar"),
    "f_att": ("/forces", "att", "vec"),
    "f_rep": ("/forces", "rep", "vecs"),
    "f_total": ("/forces", "total", "vec"),
    "eta": ("/fuzzy", "eta", "list"),
    "k_v_rep": ("/fuzzy", "k_v_rep", "list"),
    "d": ("/fuzzy", "d", "list"),
    "theta": ("/fuzzy", "theta", "list"),
    "dv": ("/fuzzy", "dv", "list"),
    "u_att": ("/forces", "u_att", "scalar"),
    "u_rep": ("/forces", "u_rep_sum", "scalar"),
}
FLAT_TOPICS = ("/state", "/forces", "/fuzzy")
#: a planner's own channels (`Planner.channels` beyond the Record fields) go to their topic;
#: registered only in the logs of planners that have such channels
PLANNER_TOPIC = "/planner"

# topic -> (schema name, schema file under schemas/), in channel registration order.
CHANNELS: dict[str, tuple[str, str]] = {
    "/scene": ("foxglove.SceneUpdate", "foxglove/SceneUpdate.json"),
    "/tf": ("foxglove.FrameTransform", "foxglove/FrameTransform.json"),
    "/robot/pose": ("foxglove.PoseInFrame", "foxglove/PoseInFrame.json"),
    "/robot/path": ("foxglove.PosesInFrame", "foxglove/PosesInFrame.json"),
    "/state": ("fuzzapf.State", "fuzzapf/State.json"),
    "/forces": ("fuzzapf.Forces", "fuzzapf/Forces.json"),
    "/fuzzy": ("fuzzapf.Fuzzy", "fuzzapf/Fuzzy.json"),
    "/planner": ("fuzzapf.Planner", "fuzzapf/Planner.json"),
    "/summary": ("fuzzapf.Summary", "fuzzapf/Summary.json"),
}

#: registered only in logs of scenarios with an occupancy-grid map (one message each at
#: t = 0): the map, and the boundary of its influence region
MAP_CHANNEL: dict[str, tuple[str, str]] = {
    "/map": ("foxglove.Grid", "foxglove/Grid.json"),
    "/map/influence": ("foxglove.SceneUpdate", "foxglove/SceneUpdate.json"),
}


class LogError(FuzzapfError, ValueError):
    """A log that cannot be read: missing, not MCAP, truncated, corrupt, or not ours."""


@cache
def schema_bytes(topic: str) -> bytes:
    """The jsonschema file shipped for `topic`, read from the package (never fetched)."""
    _, rel = {**CHANNELS, **MAP_CHANNEL}[topic]
    return resources.files("fuzzapf_cli").joinpath("schemas", *rel.split("/")).read_bytes()


@cache
def schema_record(topic: str) -> bytes:
    """The schema as registered: the same JSON without indentation (each log stores it
    twice, in the data and in the summary; SceneUpdate's text alone is 50 kB indented)."""
    return json.dumps(json.loads(schema_bytes(topic)), separators=(",", ":"),
                      ensure_ascii=False).encode()


def path_steps(n: int) -> tuple[list[int], int]:
    """(steps that get a /robot/path message, stride of the trail's poses) for n rows."""
    every = max(PATH_MIN_EVERY, math.ceil(n / PATH_MESSAGES))
    stride = max(1, math.ceil(n / PATH_MAX_POSES))
    steps = list(range(0, n, every))
    if steps[-1] != n - 1:
        steps.append(n - 1)
    return steps, stride
