"""GIF rendering: blitted frames (only the moving artists redrawn) against redrawing the
whole figure for every frame, on the paper's Fig. 6 run (573 frames), in the same process.

    python benchmarks/gif_bench.py [--stride N]

Prints both times and the ratio (goal: at least 3x), and how many pixels of the sampled
frames differ between the two GIFs (the moving artists are drawn above the static legend).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from PIL import Image

from fuzzapf_cli.engine import simulate
from fuzzapf_cli.plot.gif import animate_runs
from fuzzapf_cli.scenario import load_scenario, resolve_scenario


def _frames(path: Path, picks: list[int]) -> list[np.ndarray]:
    im = Image.open(path)
    out = []
    for i in picks:
        im.seek(i)
        out.append(np.asarray(im.convert("RGB")))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--stride", type=int, default=1)
    args = ap.parse_args()
    run = simulate(load_scenario(resolve_scenario("fig6_moving")), "fuzzy")
    with tempfile.TemporaryDirectory() as d:
        times = {}
        for blit in (False, True):
            out = Path(d) / f"blit{blit}.gif"
            t = time.perf_counter()
            animate_runs([run], out, stride=args.stride, blit=blit)
            times[blit] = time.perf_counter() - t
        n = Image.open(Path(d) / "blitTrue.gif").n_frames
        picks = [0, n // 3, 2 * n // 3, n - 1]
        full, blitted = (_frames(Path(d) / f"blit{b}.gif", picks) for b in (False, True))
        differ = np.mean([np.any(a != b, axis=-1).mean() for a, b in zip(full, blitted,
                                                                          strict=True)])
    print(f"frames: {n}")
    print(f"full redraw per frame: {times[False]:.2f} s")
    print(f"blitted frames:        {times[True]:.2f} s")
    print(f"ratio (full / blitted): {times[False] / times[True]:.2f}x  (goal >= 3x)")
    print(f"pixels differing in sampled frames: {100 * differ:.3f} %")


if __name__ == "__main__":
    main()
