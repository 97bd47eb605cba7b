"""ROS `map_server` occupancy-grid maps: a `map.yaml` beside a PGM or PNG image.

`load_map(path)` reads the YAML (located errors, as for scenarios), the image (PGM P2/P5 by
our own reader; PNG and other formats through Pillow, the `maps` extra) and classifies every
pixel exactly as ROS 1 `map_server` does (image_loader.cpp, docs/model.md "Maps"):

* colour average over the channels (alpha included in `trinary` mode, excluded otherwise);
  `negate: 1` replaces it by 255 − average;
* `raw`: the value itself is the cell (0–100 occupancy in percent; ≥ 101 unknown, as
  nav2_map_server reads it);
* otherwise occ = (255 − average) / 255: occ > occupied_thresh → occupied (100),
  occ < free_thresh → free (0), else unknown (−1) in `trinary` mode or for a transparent
  pixel, else 99·(occ − free_thresh)/(occupied_thresh − free_thresh) in `scale` mode.

The channels are the ones map_server's SDL_image gives: grey + alpha is expanded to RGBA
(the grey counted three times), 16-bit samples keep their high byte, a PGM maxval below 255
is scaled up in integers. Two deviations (docs/model.md): a palette image is read by its
colours (SDL_image hands map_server the palette indices), and an image without alpha has
alpha 255 (map_server reads its last colour channel as alpha).

Rows are stored bottom-up (row 0 is the image's last line), so cell (i, j) covers
[origin + i·res, origin + (i+1)·res] in x (and j in y), as in a ROS OccupancyGrid.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import BeforeValidator, Field, ValidationError, field_validator, model_validator

from .base import Model, Num, Positive
from .problems import Located, Problem, ScenarioError
from .yaml12 import Marked, compose

Fraction = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=1.0)]


def _zero_or_one(value: Any) -> bool:
    """`negate`: 0 or 1 as map_server writes it, or false/true (nav2 reads either)."""
    if isinstance(value, bool) or (isinstance(value, int) and value in (0, 1)):
        return bool(value)
    raise ValueError(f"must be 0 or 1 (or false, true), got {value!r}")


Flag = Annotated[bool, BeforeValidator(_zero_or_one)]

OCCUPIED, FREE, UNKNOWN = 100, 0, -1


class MapYaml(Model):
    """The keys of a ROS map_server `map.yaml`."""

    image: str = Field(description="Image file, absolute or relative to the map.yaml.")
    resolution: Positive = Field(description="Metres per pixel.")
    origin: tuple[Num, Num, Num] = Field(
        description="Pose [x, y, yaw] of the lower-left corner of the lower-left pixel, "
        "metres and radians (counter-clockwise).")
    negate: Flag = Field(False, description="1: white is occupied, black free.")
    occupied_thresh: Fraction = Field(description="occ above this: occupied.")
    free_thresh: Fraction = Field(description="occ below this: free.")
    mode: Literal["trinary", "scale", "raw"] = Field("trinary")

    @field_validator("image")
    @classmethod
    def _not_empty(cls, v: str) -> str:
        if not v.strip():
            raise ValueError("must name an image file")
        return v

    @model_validator(mode="after")
    def _ordered(self) -> MapYaml:
        if self.free_thresh > self.occupied_thresh:
            raise Located([(("free_thresh",), f"must be <= occupied_thresh = "
                            f"{self.occupied_thresh:g}, got {self.free_thresh:g}")])
        return self


@dataclass(frozen=True)
class MapFiles:
    """A map's files as `load_map` found and read them: the log copies these bytes
    (`log.maps`), so it carries exactly what the run's map was built from."""

    yaml_path: Path
    yaml_text: str
    image_path: Path
    image_data: bytes = field(repr=False)


@dataclass(frozen=True)
class OccupancyMap:
    """A loaded map: `cells` (H, W) int8 in ROS OccupancyGrid values (100 occupied, 0 free,
    −1 unknown, 1–99 graded in `scale` mode), row 0 at the bottom; lengths in metres."""

    cells: NDArray[np.int8]
    resolution: float
    origin: tuple[float, float, float]
    files: MapFiles
    mode: str

    @property
    def yaml_path(self) -> Path:
        return self.files.yaml_path

    @property
    def image_path(self) -> Path:
        return self.files.image_path

    @property
    def shape(self) -> tuple[int, int]:
        return self.cells.shape  # type: ignore[return-value]


def _problem(path: Path, marked: Marked, key: str, message: str) -> Problem:
    mark = marked.values.get((key,)) or marked.keys.get((key,))
    return Problem(str(path), mark.line + 1 if mark else None,
                   mark.column + 1 if mark else None, key, message)


def read_pgm(data: bytes) -> NDArray[np.float64]:
    """Pixels of a binary (P5) or ASCII (P2) PGM as floats on 0–255 (rows top-down).

    Raises ValueError with what is wrong. A maxval below 255 is scaled up as map_server's
    image loader (SDL_image) does, in integers: ⌊v·255/maxval⌋; a maxval above 255 (which
    map_server cannot read; 16-bit P5 samples are big-endian, the Netpbm definition) is
    read as nav2's loader does, v·255/maxval: the shade v/maxval kept exactly."""
    magic = data[:2]
    if magic not in (b"P5", b"P2"):
        raise ValueError(f"not a PGM image (starts with {data[:2]!r}, expected P5 or P2)")
    # header: magic, width, height, maxval, separated by whitespace, '#' comments to EOL
    fields: list[int] = []
    pos = 2
    token = re.compile(rb"\s*(?:#[^\n]*\n\s*)*(\d+)")
    for _ in range(3):
        m = token.match(data, pos)
        if not m:
            raise ValueError("PGM header is incomplete (width, height and maxval expected)")
        fields.append(int(m.group(1)))
        pos = m.end()
    width, height, maxval = fields
    if width == 0 or height == 0 or not 0 < maxval < 65536:
        raise ValueError(f"PGM header has width {width}, height {height}, maxval {maxval}")
    if magic == b"P5":
        pos += 1  # exactly one whitespace byte before the raster
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype(np.uint8)
        n = width * height
        raw = data[pos:pos + n * dtype.itemsize]
        if len(raw) < n * dtype.itemsize:
            raise ValueError(f"PGM raster is truncated: {len(raw)} of {n * dtype.itemsize} bytes")
        px = np.frombuffer(raw, dtype=dtype).astype(np.float64)
    else:
        text = re.sub(rb"#[^\n]*", b" ", data[pos:])
        px = np.array(text.split()[: width * height], dtype=np.float64)
        if px.size < width * height:
            raise ValueError(f"PGM raster is truncated: {px.size} of {width * height} values")
    if (px > maxval).any():
        raise ValueError(f"PGM has samples above its maxval {maxval}")
    px = px.reshape(height, width)
    if maxval < 255:
        return np.floor_divide(px * 255.0, maxval)  # exact: integers far below 2^53
    return px if maxval == 255 else px * (255.0 / maxval)


def _decode_image(data: bytes) -> tuple[NDArray[np.float64], bool]:
    """(pixels (H, W, C) on 0–255 top-down, has_alpha) of an image file's bytes."""
    if data[:2] in (b"P5", b"P2"):
        return read_pgm(data)[..., None], False
    try:
        from PIL import Image
    except ImportError:
        raise ValueError("reading this image needs Pillow: pip install 'fuzzapf[maps]' "
                         "(PGM images need nothing)") from None
    import io

    try:
        with Image.open(io.BytesIO(data)) as img:
            img.load()
            if img.mode == "P":
                img = img.convert("RGBA" if "transparency" in img.info else "RGB")
            elif img.mode == "1":
                img = img.convert("L")
            elif img.mode == "LA":
                # SDL_image expands grey + alpha to RGBA (png_set_gray_to_rgb): the grey
                # counts three times in trinary mode's average with the alpha
                img = img.convert("RGBA")
            if img.mode in ("I;16", "I;16B", "I;16L", "I"):
                px = np.asarray(img, dtype=np.float64)
                if px.size and (px.min() < 0 or px.max() > 65535):
                    raise ValueError(f"{img.mode} samples outside 0–65535; map images have "
                                     "8 or 16 bits per sample")
                # 16 bits to 8 as SDL_image has libpng do it (png_set_strip_16): the high byte
                return np.floor_divide(px, 256.0)[..., None], False
            if img.mode not in ("L", "RGB", "RGBA"):
                img = img.convert("RGBA" if "A" in img.mode else "RGB")
            px = np.asarray(img, dtype=np.float64)
            alpha = img.mode == "RGBA"
    except OSError as exc:
        raise ValueError(f"not an image Pillow can read ({exc})") from None
    return (px[..., None] if px.ndim == 2 else px), alpha


def classify(pixels: NDArray[np.float64], has_alpha: bool, spec: MapYaml) -> NDArray[np.int8]:
    """ROS map_server's pixel rule (module docstring), vectorized; rows flipped bottom-up."""
    n = pixels.shape[-1]
    colour = pixels if (spec.mode == "trinary" or not has_alpha) else pixels[..., : n - 1]
    avg = colour.sum(axis=-1) / colour.shape[-1]
    alpha = pixels[..., -1] if has_alpha else np.full(avg.shape, 255.0)
    if spec.negate:
        avg = 255.0 - avg
    if spec.mode == "raw":
        v = avg.astype(np.int64)  # map_server assigns the double to an int8 cell: truncation
        cells = np.where(v <= 100, v, UNKNOWN)
    else:
        occ = (255.0 - avg) / 255.0
        graded = UNKNOWN
        if spec.mode == "scale":
            span = spec.occupied_thresh - spec.free_thresh
            ratio = (occ - spec.free_thresh) / span if span > 0 else np.zeros_like(occ)
            graded = np.where(alpha < 1.0, UNKNOWN, (99.0 * ratio).astype(np.int64))
        cells = np.where(occ > spec.occupied_thresh, OCCUPIED,
                         np.where(occ < spec.free_thresh, FREE, graded))
    return np.ascontiguousarray(cells[::-1].astype(np.int8))


def load_map(path: str | Path) -> OccupancyMap:
    """Read a map.yaml and its image. Raises ScenarioError located in the map.yaml."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError([Problem(str(p), None, None, "", "no such map file")]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError([Problem(str(p), None, None, "", f"cannot read: {exc}")]) from None
    marked = compose(text, str(p))
    if not isinstance(marked.data, dict):
        raise ScenarioError([Problem(str(p), 1, 1, "", "a map.yaml must be a mapping of keys "
                                     "(image, resolution, origin, negate, occupied_thresh, "
                                     "free_thresh)")])
    try:
        spec = MapYaml.model_validate(marked.data)
    except ValidationError as exc:
        from .translate import problems_from

        raise ScenarioError(problems_from(exc, marked, str(p))) from None
    # the one rule for the image's path (no `~` expansion, as map_server): the log's copy
    # of the map comes from these bytes, not from reading the files again
    image = Path(spec.image)
    if not image.is_absolute():
        image = p.parent / image
    try:
        data = image.read_bytes()
        pixels, alpha = _decode_image(data)
    except FileNotFoundError:
        raise ScenarioError([_problem(p, marked, "image", f"no such image file {str(image)!r}")]
                            ) from None
    except (OSError, ValueError) as exc:
        raise ScenarioError([_problem(p, marked, "image", f"{image.name}: {exc}")]) from None
    cells = classify(pixels, alpha, spec)
    return OccupancyMap(cells, spec.resolution, spec.origin, MapFiles(p, text, image, data),
                        spec.mode)
