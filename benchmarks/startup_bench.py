"""Start-up cost of the command line, against baselines measured in the same run.

    python benchmarks/startup_bench.py [--repeats N]

* `fuzzapf --help` against the `--help` of a minimal typer app with two trivial commands
  (written to a temporary folder by this script). Goal: <= 1.3x.
* `fuzzapf run --help` against that app's `hello --help` (a command's help screen; not a
  goal, shown: both parse their root options first).
* `fuzzapf run fig6_moving` with and without its MCAP log against
  `python -c "import numpy, pydantic"` (the floor of any run: the libraries it needs).

Every command is a fresh interpreter; the figures are medians over the repeats (`--best`:
the fastest of them, best-of-N: on a shared machine the least disturbed), run
interleaved so a busy machine slows all sides alike, after one warm-up round (disk cache,
bytecode caches).
Exit status 1 when the help ratio is above the goal.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

GOAL = 1.3

MINIMAL_APP = textwrap.dedent('''
    import typer

    app = typer.Typer(add_completion=False)


    @app.command()
    def hello(name: str = "world") -> None:
        """Say hello."""
        print(f"hello {name}")


    @app.command()
    def bye() -> None:
        """Say goodbye."""
        print("bye")


    if __name__ == "__main__":
        app()
''')


def _fuzzapf() -> list[str]:
    """The installed console script next to this interpreter, else `python -m`."""
    script = Path(sys.executable).with_name("fuzzapf")
    if script.exists():
        return [str(script)]
    found = shutil.which("fuzzapf")
    return [found] if found else [sys.executable, "-m", "fuzzapf_cli.cli"]


# As an installed package runs: bytecode caches allowed (the warm-up round writes them), so
# neither side pays for compiling its sources on every start.
_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"} | {
    "COLUMNS": "100"}


def _wall(cmd: list[str], cwd: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   check=True, env=_ENV)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--best", action="store_true", help="the fastest repeat, not the median")
    args = ap.parse_args(argv)

    fz = _fuzzapf()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "mini.py").write_text(MINIMAL_APP)
        cases = {
            "fuzzapf --help": [*fz, "--help"],
            "minimal typer --help": [sys.executable, str(work / "mini.py"), "--help"],
            "fuzzapf run --help": [*fz, "run", "--help"],
            "minimal typer hello --help": [sys.executable, str(work / "mini.py"), "hello",
                                           "--help"],
            "fuzzapf run fig6_moving --no-log": [*fz, "run", "fig6_moving", "--no-log"],
            "fuzzapf run fig6_moving (log)": [*fz, "run", "fig6_moving", "-o",
                                              str(work / "fig6.mcap")],
            "import numpy, pydantic": [sys.executable, "-c", "import numpy, pydantic"],
        }
        times: dict[str, list[float]] = {k: [] for k in cases}
        for cmd in cases.values():  # warm-up
            _wall(cmd, work)
        for _ in range(args.repeats):
            for name, cmd in cases.items():
                times[name].append(_wall(cmd, work))
    stat = min if args.best else statistics.median
    med = {k: stat(v) for k, v in times.items()}
    width = max(map(len, med))
    for name, t in med.items():
        print(f"{name:<{width}}  {t * 1e3:8.1f} ms")
    ratio = med["fuzzapf --help"] / med["minimal typer --help"]
    floor = med["import numpy, pydantic"]
    print(f"\nfuzzapf --help / minimal typer --help: {ratio:.2f}x (goal <= {GOAL}x)")
    print(f"fuzzapf run --help / minimal typer hello --help: "
          f"{med['fuzzapf run --help'] / med['minimal typer hello --help']:.2f}x")
    print(f"run fig6_moving --no-log / import numpy, pydantic: "
          f"{med['fuzzapf run fig6_moving --no-log'] / floor:.2f}x")
    print(f"run fig6_moving with log / import numpy, pydantic: "
          f"{med['fuzzapf run fig6_moving (log)'] / floor:.2f}x")
    return 0 if ratio <= GOAL else 1


if __name__ == "__main__":
    sys.exit(main())
