"""Figures and GIFs draw every body through its shape (geometry `Shape.draw`): a shape
registered here, in the test, is drawn and moved without any plot code naming it; a moving
polygon's drawing in a GIF frame is where the log says it is."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from PIL import Image

from fuzzapf_cli import geometry
from fuzzapf_cli.engine import simulate
from fuzzapf_cli.plot import animate_runs, path_figure
from fuzzapf_cli.plot import gif as plot_gif
from fuzzapf_cli.plot.style import OBSTACLE_PALETTE
from fuzzapf_cli.scenario import parse_scenario

GID = "test-hexagon"


class Hexagon(geometry.Disc):
    """A disc's geometry drawn as a hexagon: a shape kind only this test knows."""

    def draw(self, ax, i, centre, influence, colour, *, alpha=1.0, zorder=2.0):  # type: ignore[no-untyped-def]
        from matplotlib.patches import RegularPolygon

        r = float(np.ravel(self.radius)[i])
        patch = RegularPolygon(centre, 6, radius=r, facecolor=colour, alpha=alpha,
                               zorder=zorder, gid=GID)
        ax.add_patch(patch)
        return [patch]


@pytest.fixture
def hexagon_world() -> Iterator[type]:
    from pydantic import Field

    from fuzzapf_cli.scenario import Obstacle, Positive, Scenario

    geometry.register_shape("test_hexagon")(Hexagon)

    class HexObstacle(Obstacle):
        hexagon: Positive | None = Field(None, description="Circumradius of a hexagon.")

        def shape(self) -> geometry.Shape:
            return super().shape() if self.hexagon is None else Hexagon(self.hexagon)

    class HexScenario(Scenario):
        obstacles: list[HexObstacle] = Field(default_factory=list)

    yield HexScenario
    geometry.SHAPES.pop("test_hexagon")


@pytest.fixture
def captured(monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """The GIF's figure and frame-update function, kept after the GIF is written."""
    seen: dict[str, Any] = {}
    real = plot_gif._write_gif

    def spy(fig, update, frames, *args, **kwargs):  # type: ignore[no-untyped-def]
        seen.update(fig=fig, update=update, frames=frames)
        return real(fig, update, frames, *args, **kwargs)

    monkeypatch.setattr(plot_gif, "_write_gif", spy)
    return seen


def _hexagons(ax: Any) -> list[Any]:
    return [p for p in ax.patches if p.get_gid() == GID]


def _centre(patch: Any, ax: Any) -> np.ndarray:
    """The centre of a patch's outline in data coordinates, as drawn (with whatever
    transform it has)."""
    disp = patch.get_transform().transform(patch.get_path().vertices)
    v = ax.transData.inverted().transform(disp)
    return (v.min(axis=0) + v.max(axis=0)) / 2


def test_a_shape_registered_in_a_test_is_drawn_and_moved(hexagon_world, captured,
                                                         tmp_path: Path) -> None:
    scn = hexagon_world.model_validate({
        "robot": {"start": [0, 0], "velocity": [0.5, 0.0]},
        "goal": {"position": [20, 0]},
        "obstacles": [{"hexagon": 1.5, "position": [10, -6], "velocity": [0.0, 0.4],
                       "influence": 3}],
        "planner": {"kind": "fuzzy"},
    })
    run = simulate(scn)
    rec = run.record
    fig = path_figure([run], panels=())
    drawn = _hexagons(fig.axes[0])
    assert drawn, "the figure does not draw the test shape"
    start = _centre(drawn[0], fig.axes[0])
    np.testing.assert_allclose(start, rec.obstacles[0, 0], atol=1e-6)

    animate_runs([run], tmp_path / "hex.gif", stride=10)
    gfig, update = captured["fig"], captured["update"]
    ax = gfig.axes[0]
    (body,) = _hexagons(ax)
    for i in (0, len(rec) // 2, len(rec) - 1):
        update(i)
        np.testing.assert_allclose(_centre(body, ax), rec.obstacles[i, 0],
                                   atol=1e-6)


MOVING_RECTANGLE = """
robot: {start: [0, 0], velocity: [0.5, 0.0]}
goal: {position: [30, 0]}
obstacles:
  - {name: cart, rectangle: {center: [15, -10], size: [4, 2], angle: 0.3},
     velocity: [0.0, 0.3], influence: 2}
planner: {kind: fuzzy}
"""


def test_a_moving_polygon_is_where_the_log_says_in_each_gif_frame(captured,
                                                                  tmp_path: Path) -> None:
    run = simulate(parse_scenario(MOVING_RECTANGLE))
    rec = run.record
    out = animate_runs([run], tmp_path / "cart.gif", stride=5)
    fig, frames = captured["fig"], captured["frames"]
    ax = fig.axes[0]
    height = int(fig.bbox.height)
    im = Image.open(out)
    assert im.n_frames == len(frames)
    colour = np.array(to_rgb(OBSTACLE_PALETTE[0]))  # the only obstacle of a single run
    outline = run.scenario.obstacles[0].shape().vertices(0)
    checked = 0
    bb = ax.bbox
    for k, i in enumerate(frames):
        expect = ax.transData.transform(rec.obstacles[i, 0] + outline)
        if not ((expect[:, 0] > bb.x0 + 3).all() and (expect[:, 0] < bb.x1 - 3).all()
                and (expect[:, 1] > bb.y0 + 3).all() and (expect[:, 1] < bb.y1 - 3).all()):
            continue  # it has left the view (the view fits the start, not the tracks)
        expect[:, 1] = height - expect[:, 1]
        im.seek(k)
        px = np.asarray(im.convert("RGB")) / 255
        hit = np.argwhere(np.abs(px - colour).max(axis=-1) < 0.06)  # the solid outline
        assert len(hit) > 20, f"frame {k}: no outline of the polygon"
        lo, hi = expect.min(axis=0) - 3, expect.max(axis=0) + 3
        xy = hit[:, ::-1]  # (row, col) -> (x, y)
        inside = ((xy >= lo) & (xy <= hi)).all(axis=1)
        # the drawn outline lies on the logged one (the dot marks its reference point)
        assert inside.mean() > 0.97, f"frame {k} (t = {rec.t[i]:g} s): polygon elsewhere"
        centre = expect.mean(axis=0)
        assert np.abs(xy[inside].mean(axis=0) - centre).max() < 3.0, (k, centre)
        checked += 1
    assert checked >= 3  # frames in which it has moved by several units
