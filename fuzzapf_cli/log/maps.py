"""The map files of a run, inside its log: a moved log still re-reads its scenario.

A run's scenario refers to each map by the absolute path of its `map.yaml` (resolved at
load). The log carries a copy of every map's `map.yaml` and image as MCAP attachments
`maps/<obstacle index>/map.yaml` and `maps/<obstacle index>/<image name>` (the copied
`map.yaml` names its image by file name). Reading the log back, `with_logged_maps` points
the scenario at those copies — extracted once into a content-addressed folder under the
temporary directory, so the scenario is the one the run had even when the log was moved or
the original map edited or deleted since.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import yaml

from ..scenario import Scenario
from .serializer import yaml_text

PREFIX = "maps/"


def map_attachments(scn: Scenario) -> list[tuple[str, bytes]]:
    """(attachment name, bytes) of every map file `scn` reads, in obstacle order: the bytes
    the scenario loader read (`rosmap.MapFiles`), found by its path rule; read again through
    `rosmap.load_map` only for a map obstacle the loader did not attach them to."""
    from ..scenario.rosmap import MapFiles, load_map

    out = []
    for j, ob in enumerate(scn.obstacles):
        if ob.map is None:
            continue
        files: MapFiles = ob._map_files or load_map(ob.map.yaml).files
        meta = yaml.safe_load(files.yaml_text)
        meta["image"] = files.image_path.name
        text = yaml.safe_dump(meta, sort_keys=False, default_flow_style=None)
        out.append((f"{PREFIX}{j}/map.yaml", text.encode()))
        out.append((f"{PREFIX}{j}/{files.image_path.name}", files.image_data))
    return out


def _extracted(files: dict[str, bytes]) -> Path:
    """A folder holding `files` (name -> bytes), named by their content's hash; written
    once (each file renamed into place complete), reused by every later read."""
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    root = Path(tempfile.gettempdir()) / "fuzzapf-maps" / digest.hexdigest()[:24]
    for name, data in files.items():
        target = root / name
        if target.is_file() and target.read_bytes() == data:
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        part = target.with_name(f".{target.name}.{os.getpid()}.part")
        part.write_bytes(data)
        os.replace(part, target)
    return root


def with_logged_maps(scenario_yaml: str, attachments: dict[str, bytes]) -> str:
    """The logged scenario YAML with each map obstacle's `yaml` pointing at the log's copy
    of its map (unchanged when the log has none: logs written before maps were embedded)."""
    maps = {k: v for k, v in attachments.items() if k.startswith(PREFIX)}
    if not maps:
        return scenario_yaml
    data = yaml.safe_load(scenario_yaml)
    root = _extracted(maps)
    for j, ob in enumerate(data.get("obstacles") or []):
        copy = root / PREFIX / str(j) / "map.yaml"
        if isinstance(ob, dict) and isinstance(ob.get("map"), dict) and copy.is_file():
            ob["map"]["yaml"] = str(copy)
    return yaml_text(data)
