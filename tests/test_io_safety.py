"""Safe outputs and interrupts: every output is atomic (a full disk keeps the previous file and
the error names the file), SIGINT/SIGTERM end a command with one line and exit 130/143.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import select
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from fuzzapf_cli import io_safety
from fuzzapf_cli.errors import exit_code
from fuzzapf_cli.io_safety import Interrupted, OutputError, atomic_output, write_atomic

FAST = "fig4_goal_near_obstacle"
PREVIOUS = b"the previous file, which must survive\n"


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


@pytest.fixture
def full_disk(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every atomic temporary file is a link to /dev/full: writes fail with ENOSPC, as on a
    full disk, whichever library (mcap, matplotlib, pillow, json) does the writing."""
    if not os.path.exists("/dev/full"):
        pytest.skip("needs /dev/full")

    def to_dev_full(target: Path) -> Path:
        p = target.with_name(f".{target.name}.{os.getpid()}.0.tmp{target.suffix}")
        p.symlink_to("/dev/full")
        return p

    monkeypatch.setattr(io_safety, "temp_path", to_dev_full)


@pytest.fixture(scope="module")
def log_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from fuzzapf_cli.engine import simulate
    from fuzzapf_cli.log import write_log
    from fuzzapf_cli.scenario import load_scenario, resolve_scenario

    path = tmp_path_factory.mktemp("logs") / "r.mcap"
    return write_log(simulate(load_scenario(resolve_scenario(FAST)), "fuzzy"), path)


OUTPUTS: dict[str, Callable[[Path, Path], list[str]]] = {
    "schema": lambda out, log: ["schema", "-o", str(out)],
    "run log": lambda out, log: ["run", FAST, "-o", str(out)],
    "plot png": lambda out, log: ["plot", str(log), "-o", str(out)],
    "plot gif": lambda out, log: ["plot", str(log), "-o", str(out), "--stride", "20"],
    "fuzzy surface": lambda out, log: ["fuzzy", "surface", "-o", str(out)],
}
SUFFIX = {"schema": ".json", "run log": ".mcap", "plot png": ".png", "plot gif": ".gif",
          "fuzzy surface": ".png"}


@pytest.mark.parametrize("kind", list(OUTPUTS))
def test_a_full_disk_keeps_the_previous_file_and_names_the_target(
    kind: str, cli: Callable, tmp_path: Path, log_file: Path, full_disk: None
) -> None:
    out = tmp_path / f"out{SUFFIX[kind]}"
    out.write_bytes(PREVIOUS)
    result = cli(*OUTPUTS[kind](out, log_file))
    assert result.exit_code == 2, result.output
    assert f"cannot write {out}: No space left on device" in result.stderr
    assert out.read_bytes() == PREVIOUS
    assert _leftovers(tmp_path) == []


def test_atomic_output_replaces_only_when_complete(tmp_path: Path) -> None:
    out = tmp_path / "sub" / "t.txt"
    write_atomic(out, "one")
    assert out.read_text() == "one"
    with pytest.raises(RuntimeError), atomic_output(out, "w") as f:
        f.write("two, half")
        raise RuntimeError
    with pytest.raises(Interrupted), atomic_output(out) as f:
        f.write(b"three")
        raise Interrupted(signal.SIGTERM)
    assert out.read_text() == "one"
    assert _leftovers(out.parent) == []


def test_an_unwritable_folder_is_an_output_error_naming_the_file(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match=f"cannot write {blocker}/t.txt"):
        write_atomic(blocker / "t.txt", "x")


def test_interrupt_exit_codes_are_128_plus_the_signal() -> None:
    assert exit_code(Interrupted(signal.SIGINT)) == 130
    assert exit_code(Interrupted(signal.SIGTERM)) == 143
    assert exit_code(KeyboardInterrupt()) == 130
    assert Interrupted(signal.SIGTERM, "t = 3 s").message() == "interrupted at t = 3 s (SIGTERM)"


def test_an_interrupt_while_writing_the_log_keeps_the_previous_log(
    cli: Callable, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from fuzzapf_cli.log import writer

    real = writer._write

    def cut(run: object, out: object, *rest: object) -> None:
        out.write(b"partial bytes")  # type: ignore[attr-defined]
        raise Interrupted(signal.SIGTERM)

    monkeypatch.setattr(writer, "_write", cut)
    out = tmp_path / "r.mcap"
    out.write_bytes(PREVIOUS)
    result = cli("run", FAST, "-o", out)
    monkeypatch.setattr(writer, "_write", real)
    assert result.exit_code == 143
    assert result.stderr.strip() == f"interrupted at writing the log {out} (SIGTERM)"
    assert out.read_bytes() == PREVIOUS
    assert _leftovers(tmp_path) == []


def _swallowing_converter(send: Callable[[], None]) -> None:
    """What a C extension does when Python code it calls raises: matplotlib's Agg reads a
    bounding box through `Bbox.__array__`, drops the exception and raises its own."""
    try:
        send()
    except BaseException:
        raise ValueError("Invalid bounding box") from None


def test_an_error_a_library_makes_of_an_interrupt_is_still_the_interrupt() -> None:
    def sigint() -> None:
        os.kill(os.getpid(), signal.SIGINT)  # the handler raises before this returns

    with pytest.raises(Interrupted) as info, io_safety.interrupts():
        _swallowing_converter(sigint)
    assert info.value.exit_code == 130
    assert isinstance(info.value.__cause__, ValueError)
    # an error with no signal behind it stays what it is
    with pytest.raises(ValueError), io_safety.interrupts():
        raise ValueError("a bug")


def test_an_interrupt_swallowed_without_trace_is_raised_at_the_next_checkpoint() -> None:
    with pytest.raises(Interrupted) as info, io_safety.interrupts():
        with contextlib.suppress(KeyboardInterrupt):  # a C extension clearing the error
            os.kill(os.getpid(), signal.SIGTERM)
        io_safety.checkpoint()
    assert info.value.exit_code == 143
    io_safety.checkpoint()  # outside the block: nothing recorded, nothing raised


@pytest.mark.parametrize(("armed_at", "where"), [("set-up", "setting up a.gif"),
                                                  ("frames", "frame 1 of ")])
def test_sigint_inside_matplotlibs_bbox_conversion_is_a_clean_interrupt(
    cli: Callable, tmp_path: Path, log_file: Path, monkeypatch: pytest.MonkeyPatch,
    armed_at: str, where: str
) -> None:
    """The flaky failure made deterministic: the signal lands in `Bbox.__array__` while Agg
    converts a clip box (it came out as `internal error: ValueError: Invalid bounding box`,
    exit 1), during the figure's set-up or while drawing the frames."""
    pytest.importorskip("matplotlib")
    pytest.importorskip("PIL")
    from matplotlib.transforms import BboxBase

    from fuzzapf_cli.plot import gif

    armed = [armed_at == "set-up"]
    real_array, real_palette = BboxBase.__array__, gif._gif_palette

    def array(self: BboxBase, *args: object, **kwargs: object) -> object:
        if armed[0]:
            armed[0] = False
            os.kill(os.getpid(), signal.SIGINT)
        return real_array(self, *args, **kwargs)

    def palette(colours: object) -> object:  # called after the set-up, before frame 1
        armed[0] = True
        return real_palette(colours)  # type: ignore[arg-type]

    monkeypatch.setattr(BboxBase, "__array__", array)
    if armed_at == "frames":
        monkeypatch.setattr(gif, "_gif_palette", palette)
    out = tmp_path / "a.gif"
    out.write_bytes(PREVIOUS)
    result = cli("plot", log_file, "-o", out)
    assert result.exit_code == 130, result.output
    assert result.stderr.startswith(f"interrupted at {where}"), result.stderr
    assert result.stderr.strip().endswith("(SIGINT)") and "internal error" not in result.stderr
    assert out.read_bytes() == PREVIOUS
    assert _leftovers(tmp_path) == []


# ------------------------------------------------------------ real signals to a subprocess


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@contextmanager
def _fuzzapf(*args: str, cwd: Path) -> Iterator[subprocess.Popen[str]]:
    proc = subprocess.Popen([sys.executable, "-m", "fuzzapf_cli.cli", *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate()


def _wait_for(cond: Callable[[], bool], proc: subprocess.Popen[str] | None,
              limit: float = 90) -> None:
    end = time.monotonic() + limit
    while not cond():
        assert proc is None or proc.poll() is None, \
            "the command ended before it could be interrupted"
        assert time.monotonic() < end, "timed out waiting"
        time.sleep(0.01)


LONG = """\
sim: {{dt: 0.1, max_steps: {steps}}}
robot: {{start: [0, 0], velocity: [1, 0], max_speed: 1.0}}
goal: {{position: [1000000, 0]}}
obstacles:
  - {{position: [50, 30], radius: 1, influence: 2}}
planner: {{kind: fuzzy}}
"""

needs_proc = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")


@needs_proc
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_mid_run_says_where_and_keeps_the_previous_log(
    tmp_path: Path, sig: int, code: int
) -> None:
    scn = tmp_path / "long.yaml"
    scn.write_text(LONG.format(steps=10_000_000))
    out = tmp_path / "logs" / "long.mcap"
    out.parent.mkdir()
    out.write_bytes(PREVIOUS)
    with _fuzzapf("run", str(scn), "-o", str(out), cwd=tmp_path) as proc:
        # past the imports (about a CPU second) and well into the simulation
        _wait_for(lambda: _cpu_seconds(proc.pid) > 2.5, proc)
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == code, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("interrupted at t = "), stderr
    assert lines[0].endswith(f"of 10000000) ({signal.Signals(sig).name})")
    assert out.read_bytes() == PREVIOUS
    assert _leftovers(out.parent) == []


@needs_proc
@pytest.mark.parametrize("no_log", [False, True])
def test_keep_partial_writes_the_run_so_far_as_a_valid_log(tmp_path: Path,
                                                            no_log: bool) -> None:
    """`run --keep-partial P`: SIGTERM mid-run writes the steps so far as a log at P, its
    outcome `interrupted`, that `inspect` reads; the log at --out keeps its old bytes and
    nothing else is left (the spool is an anonymous file)."""
    scn = tmp_path / "long.yaml"
    scn.write_text(LONG.format(steps=10_000_000))
    out = tmp_path / "logs" / "long.mcap"
    out.parent.mkdir()
    out.write_bytes(PREVIOUS)
    partial = tmp_path / "partial" / "so_far.mcap"
    args = ["--no-log"] if no_log else ["-o", str(out)]
    with _fuzzapf("run", str(scn), *args, "--keep-partial", str(partial),
                  cwd=tmp_path) as proc:
        _wait_for(lambda: _cpu_seconds(proc.pid) > 2.5, proc)
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 143, stderr
    first, last = stderr.strip().splitlines()
    steps = int(last.split("(step ")[1].split(" of")[0])
    assert first == f"partial run ({steps} steps, outcome interrupted): {partial}"
    assert out.read_bytes() == PREVIOUS
    assert _leftovers(out.parent) == [] and _leftovers(tmp_path) == []
    assert [p.name for p in partial.parent.iterdir()] == ["so_far.mcap"]
    info = subprocess.run([sys.executable, "-m", "fuzzapf_cli.cli", "inspect", str(partial),
                           "--json"], capture_output=True, text=True, check=True)
    summary = json.loads(info.stdout)
    assert summary["outcome"] == "interrupted" and summary["metrics"]["steps"] == steps
    assert summary["topics"]["/state"]["messages"] == steps + 1 > 100


def test_keep_partial_must_not_be_the_log(cli: Callable, tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    result = cli("run", FAST, "-o", out, "--keep-partial", out)
    assert result.exit_code == 2
    assert "the same file as the log" in result.stderr


@needs_proc
def test_sigterm_during_the_log_write_leaves_no_temporary_file(tmp_path: Path) -> None:
    """SIGTERM once the temporary log exists. On a loaded machine the write can finish
    before the signal lands (exit 0, nothing to test): then again with a longer run."""
    scn = tmp_path / "long.yaml"
    out = tmp_path / "long.mcap"
    for steps in (40_000, 80_000, 160_000):
        scn.write_text(LONG.format(steps=steps))
        out.write_bytes(PREVIOUS)
        with _fuzzapf("run", str(scn), "-o", str(out), cwd=tmp_path) as proc:
            # the temporary log exists (or the run is over already)
            _wait_for(lambda: bool(_leftovers(tmp_path)) or proc.poll() is not None, None)
            proc.send_signal(signal.SIGTERM)
            _, stderr = proc.communicate(timeout=60)
        if proc.returncode != 0:
            break
    assert proc.returncode == 143, stderr
    assert stderr.strip() == f"interrupted at writing the log {out} (SIGTERM)"
    assert out.read_bytes() == PREVIOUS
    assert _leftovers(tmp_path) == []


@needs_proc
def test_sigint_during_a_gif_keeps_the_previous_gif(tmp_path: Path) -> None:
    """Real SIGINT once the frames are being drawn: stderr is a terminal (a pty), so the
    command draws its progress bar, and the bar's label is the sign that drawing has begun
    (not CPU seconds, which a loaded machine stretches into the figure set-up)."""
    pty = pytest.importorskip("pty")  # POSIX
    from fuzzapf_cli.engine import simulate
    from fuzzapf_cli.log import write_log
    from fuzzapf_cli.scenario import parse_scenario

    # 20,000 frames: minutes of drawing, so the signal lands mid-animation
    log = write_log(simulate(parse_scenario(LONG.format(steps=20_000)), "fuzzy"),
                    tmp_path / "long.mcap")
    out = tmp_path / "a.gif"
    out.write_bytes(PREVIOUS)
    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "fuzzapf_cli.cli", "plot", str(log), "-o",
                             str(out)], cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=slave,
                            env={**os.environ, "TERM": "xterm", "COLUMNS": "120"})
    os.close(slave)
    seen = b""
    try:
        end = time.monotonic() + 90
        while b"a.gif frames" not in seen:
            assert proc.poll() is None, seen.decode(errors="replace")
            assert time.monotonic() < end, "timed out waiting for the progress bar"
            if select.select([master], [], [], 0.1)[0]:
                seen += os.read(master, 65536)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        while True:  # the rest of the output; EIO once it is all read
            try:
                chunk = os.read(master, 65536)
            except OSError:
                break
            if not chunk:
                break
            seen += chunk
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(master)
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", seen.decode(errors="replace"))
    lines = [ln.strip() for ln in re.split(r"[\r\n]+", text) if ln.strip()]
    assert proc.returncode == 130, text
    assert re.fullmatch(r"interrupted at frame \d+ of \d+ \(SIGINT\)", lines[-1]), text
    assert "internal error" not in text
    assert out.read_bytes() == PREVIOUS
    assert _leftovers(tmp_path) == []


def test_the_interrupt_message_names_the_partial_runs_last_step() -> None:
    """A signal between a step's record and its progress call leaves the run one step past
    the last step reported: `at_step` restates the message for the steps actually kept."""
    from fuzzapf_cli.cli.common import Where

    where = Where()
    where.at_step(3)
    assert where.at is None  # nothing reported yet: nothing to restate
    track = where.steps(0.1, label="fuzzy")
    track(16136, 10_000_000)
    assert where.at == "t = 1613.6 s (step 16136 of 10000000, fuzzy)"
    where.at_step(16137)
    assert where.at == "t = 1613.7 s (step 16137 of 10000000, fuzzy)"
