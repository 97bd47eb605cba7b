"""ROS map_server maps: map.yaml keys, PGM/PNG images, the pixel rule, located errors."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from fuzzapf_cli.scenario import ScenarioError
from fuzzapf_cli.scenario.rosmap import MapYaml, classify, load_map, read_pgm

REPO = Path(__file__).resolve().parents[1]
TB3 = REPO / "scenarios" / "maps" / "turtlebot3_world" / "map.yaml"


def _write_map(tmp: Path, pixels: np.ndarray, extra: str = "", name: str = "m.pgm") -> Path:
    h, w = pixels.shape
    (tmp / name).write_bytes(b"P5\n# a comment\n%d %d\n255\n" % (w, h)
                             + pixels.astype(np.uint8).tobytes())
    y = tmp / "m.yaml"
    y.write_text(f"image: {name}\nresolution: 0.5\norigin: [-1.0, -2.0, 0.0]\nnegate: 0\n"
                 f"occupied_thresh: 0.65\nfree_thresh: 0.196\n{extra}")
    return y


def test_turtlebot3_world_loads() -> None:
    m = load_map(TB3)
    assert m.shape == (384, 384)
    assert m.resolution == 0.05 and m.origin == (-10.0, -10.0, 0.0)
    values, counts = np.unique(m.cells, return_counts=True)
    assert dict(zip(values.tolist(), counts.tolist(), strict=True)) == {
        -1: 138722, 0: 7939, 100: 795}


def test_trinary_rule_rows_bottom_up_and_negate(tmp_path: Path) -> None:
    # top row: black (occupied), mid grey 128 → occ 0.498: unknown; bottom: white free,
    # and 205 → occ 0.196: not < 0.196 → unknown (the thresholds are strict)
    px = np.array([[0, 128], [255, 205]])
    m = load_map(_write_map(tmp_path, px))
    assert m.cells.tolist() == [[0, -1], [100, -1]]
    y = tmp_path / "m.yaml"
    y.write_text(y.read_text().replace("negate: 0", "negate: 1"))
    # negated: 255 − value, so 205 reads as 50 (occ 0.80, occupied) and 128 as 127
    assert load_map(y).cells.tolist() == [[100, 100], [0, -1]]


def test_scale_and_raw_modes() -> None:
    px = np.array([[[0.0], [100.0], [200.0], [255.0]]])
    spec = dict(image="x", resolution=1.0, origin=(0, 0, 0), occupied_thresh=0.65,
                free_thresh=0.196)
    scale = classify(px, False, MapYaml(**spec, mode="scale"))
    occ = (255 - 100) / 255
    graded = [int(99 * (o - 0.196) / (0.65 - 0.196)) for o in (occ, 55 / 255)]
    assert scale.tolist() == [[100, *graded, 0]]
    raw = classify(px, False, MapYaml(**spec, mode="raw"))
    assert raw.tolist() == [[0, 100, -1, -1]]
    # a transparent pixel in scale mode is unknown; in trinary mode alpha is averaged in
    rgba = np.array([[[100.0, 100.0, 100.0, 0.0]]])
    assert classify(rgba, True, MapYaml(**spec, mode="scale")).tolist() == [[-1]]
    assert classify(rgba, True, MapYaml(**spec)).tolist() == [[100]]


def test_ascii_pgm_and_16_bit() -> None:
    assert read_pgm(b"P2\n2 1\n# c\n15\n0 15\n").tolist() == [[0.0, 255.0]]
    px = np.array([0, 65535], dtype=">u2").tobytes()
    assert read_pgm(b"P5 2 1 65535\n" + px).tolist() == [[0.0, 255.0]]
    with pytest.raises(ValueError, match="truncated"):
        read_pgm(b"P5 4 4 255\n" + b"\0" * 3)


def test_png_through_pillow(tmp_path: Path) -> None:
    from PIL import Image

    Image.fromarray(np.array([[0, 255]], dtype=np.uint8)).save(tmp_path / "m.png")
    y = _write_map(tmp_path, np.zeros((1, 1)))
    y.write_text(y.read_text().replace("m.pgm", "m.png"))
    assert load_map(y).cells.tolist() == [[100, 0]]


@pytest.mark.parametrize(("text", "where", "match"), [
    ("resolution: -1", (2, 13), "resolution: must be > 0"),
    ("free_thresh: 0.9", (6, 14), "free_thresh: must be <= occupied_thresh"),
    ("mode: binary", (7, 7), "mode: must be one of"),
    ("image: nothere.pgm", (1, 8), "image: no such image file"),
])
def test_bad_map_yaml_is_located(tmp_path: Path, text: str, where: tuple[int, int],
                                 match: str) -> None:
    y = _write_map(tmp_path, np.zeros((2, 2)), "mode: trinary\n")
    key = text.split(":")[0]
    lines = [text if ln.startswith(key + ":") else ln for ln in y.read_text().splitlines()]
    y.write_text("\n".join(lines) + "\n")
    with pytest.raises(ScenarioError, match=match) as err:
        load_map(y)
    assert (err.value.line, err.value.column) == where
    assert err.value.path == str(y)


def test_not_an_image_is_located(tmp_path: Path) -> None:
    y = _write_map(tmp_path, np.zeros((2, 2)))
    (tmp_path / "m.pgm").write_bytes(b"hello")
    with pytest.raises(ScenarioError, match=r"image: m\.pgm: not an image") as err:
        load_map(y)
    assert err.value.line == 1


def test_large_map_loads_and_transforms_quickly(tmp_path: Path) -> None:
    """Smoke-level bound (the benchmark measures it): 2000 × 2000 well under 5 s."""
    from fuzzapf_cli.geometry.grid import signed_distance

    px = np.full((2000, 2000), 254, dtype=np.uint8)
    px[::100, :] = 0
    y = _write_map(tmp_path, px)
    t0 = time.perf_counter()
    m = load_map(y)
    signed_distance(m.cells == 100, m.resolution)
    assert time.perf_counter() - t0 < 5.0


def _map_scenario(map_yaml: Path) -> str:
    return (f"robot: {{start: [1, 1]}}\ngoal: {{position: [2, 1]}}\n"
            f"map: {{yaml: {map_yaml.name}, unknown: free}}\n")


def test_log_carries_the_map_bytes_the_loader_read(tmp_path: Path) -> None:
    """The log's copy of a map is what the run's map was built from: the bytes the loader
    read, found by its path rule (an image `~/m.pgm` is relative to the map.yaml, as
    map_server reads it, not the home folder), even when the files change after loading."""
    from fuzzapf_cli.log.maps import map_attachments
    from fuzzapf_cli.scenario import parse_scenario

    (tmp_path / "~").mkdir()
    px = np.full((4, 6), 255)
    px[0, 5] = 0  # one wall, far from the robot (a map with none is refused)
    y = _write_map(tmp_path, px, name="~/m.pgm")
    scn_file = tmp_path / "s.yaml"
    scn_file.write_text(_map_scenario(y))
    scn = parse_scenario(scn_file.read_text(), str(scn_file))
    image = (tmp_path / "~" / "m.pgm").read_bytes()
    (tmp_path / "~" / "m.pgm").write_bytes(b"P5\n1 1\n255\n\x00")  # edited after the run
    y.write_text(y.read_text().replace("resolution: 0.5", "resolution: 0.25"))
    att = dict(map_attachments(scn))
    assert att["maps/0/m.pgm"] == image
    assert b"resolution: 0.5" in att["maps/0/map.yaml"]
    assert b"image: m.pgm" in att["maps/0/map.yaml"]
