"""Regenerate the golden per-step records in tests/golden/ (one .npz per scenario × planner).

    python tests/golden/regenerate.py            # rewrite what changed, delete stale files
    python tests/golden/regenerate.py --check    # only report; exit 1 if anything differs

Run it after an *intended* change of the model (force laws, fuzzy tables, engine, planner
gains, bundled scenarios), review the reported differences, and commit the files with that
change. Never run it to make a failing golden test pass without knowing why it failed.

Each file is a zip of `.npy` arrays, one per `Record` field, plus `meta.json` (scenario,
planner, outcome, steps, field list, a hash of the resolved scenario). Files are written
with fixed zip timestamps, and a file whose decoded content is unchanged is not rewritten,
so regenerating does not churn git.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import sys
import zipfile
from pathlib import Path

import numpy as np

from fuzzapf_cli.engine import Record, Run, simulate
from fuzzapf_cli.planners import planner_names
from fuzzapf_cli.scenario import Scenario, bundled_scenarios, load_scenario

HERE = Path(__file__).resolve().parent
COMMAND = "python tests/golden/regenerate.py"
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)  # the zip epoch: no wall clock in the files


def golden_path(scenario: str, planner: str) -> Path:
    return HERE / f"{scenario}-{planner}.npz"


def golden_planners(scn: Scenario) -> list[str]:
    """The planners with a golden file for `scn`: every registered planner that runs it
    (its expect is null where it refuses it: orca on a map), then the escape variants its
    expect: block names (fuzzy+wall_follow)."""
    outcomes = scn.expect.outcomes()
    return list(dict.fromkeys(p for p in [*planner_names(), *outcomes]
                              if outcomes.get(p) is not None))


def scenario_hash(scn: Scenario) -> str:
    """Hash of the resolved scenario, to tell "the scenario changed" from "the model did"."""
    text = json.dumps(scn.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def meta_of(run: Run) -> dict[str, object]:
    return {
        "scenario": run.scenario.name,
        "planner": run.planner,
        "outcome": run.metrics.outcome,
        "steps": run.metrics.steps,
        "fields": list(Record.FIELDS),
        "scenario_sha256": scenario_hash(run.scenario),
        "regenerate": COMMAND,
    }


def encode(run: Run) -> bytes:
    """The golden file's bytes: deterministic for a given numpy and zlib."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, arr in run.record.arrays().items():
            npy = io.BytesIO()
            np.lib.format.write_array(npy, np.ascontiguousarray(arr, dtype=np.float64),
                                      allow_pickle=False)
            _add(zf, f"{name}.npy", npy.getvalue())
        _add(zf, "meta.json", (json.dumps(meta_of(run), indent=1, sort_keys=True) + "\n").encode())
    return buf.getvalue()


def _add(zf: zipfile.ZipFile, name: str, data: bytes) -> None:
    info = zipfile.ZipInfo(name, date_time=_ZIP_TIME)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    zf.writestr(info, data, compresslevel=9)


def load(path: Path) -> tuple[dict[str, object], dict[str, np.ndarray]]:
    """(meta, arrays) of a golden file."""
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files if k != "meta.json"}
    with zipfile.ZipFile(path) as zf:
        meta = json.loads(zf.read("meta.json"))
    return meta, arrays


def same_content(path: Path, run: Run) -> bool:
    if not path.exists():
        return False
    try:
        meta, arrays = load(path)
    except (OSError, ValueError, KeyError, zipfile.BadZipFile):
        return False
    now = run.record.arrays()
    return meta == meta_of(run) and arrays.keys() == now.keys() and all(
        arrays[k].shape == now[k].shape and np.array_equal(arrays[k], now[k]) for k in now)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="report only; exit 1 on differences")
    args = ap.parse_args(argv)

    wanted: set[Path] = set()
    changed = 0
    for name, scn_path in bundled_scenarios().items():
        scn = load_scenario(scn_path)
        for planner in golden_planners(scn):
            run = simulate(scn, planner)
            path = golden_path(name, planner)
            wanted.add(path)
            if same_content(path, run):
                status = "unchanged"
            else:
                changed += 1
                status = "new" if not path.exists() else "updated"
                if not args.check:
                    path.write_bytes(encode(run))
            print(f"{status:9s} {path.name:45s} {run.metrics.outcome:9s} "
                  f"{run.metrics.steps:5d} steps")
    for stale in sorted(set(HERE.glob("*.npz")) - wanted):
        changed += 1
        print(f"{'stale':9s} {stale.name} (no such bundled scenario/planner)")
        if not args.check:
            stale.unlink()
    total = sum(p.stat().st_size for p in HERE.glob("*.npz"))
    print(f"{changed} file(s) {'differ' if args.check else 'written or removed'}; "
          f"golden total {total / 1024:.0f} KiB")
    return 1 if args.check and changed else 0


if __name__ == "__main__":
    sys.exit(main())
