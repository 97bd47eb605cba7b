"""Start-up stays cheap: help and version screens import none of the heavy libraries."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from typing import Any

HEAVY = ("numpy", "pydantic", "mcap", "matplotlib")


def _command_screens(cmd: Any, prefix: str = "") -> list[str]:
    """`COMMAND --help` of every command and subcommand the app has, in help order."""
    out: list[str] = []
    for name in cmd.list_commands(None) if hasattr(cmd, "list_commands") else []:
        out.append(f"{prefix}{name} --help")
        out += _command_screens(cmd.get_command(None, name), f"{prefix}{name} ")
    return out


def _screens() -> list[str]:
    import typer.main

    from fuzzapf_cli.cli import app

    return ["--help", "--version", *_command_screens(typer.main.get_command(app))]


# The CLI modules themselves, the error base and io_safety (stdlib only: interrupts and
# atomic writes) are all a help screen may load of ours.
LIGHT_OURS = ("fuzzapf_cli", "fuzzapf_cli.cli", "fuzzapf_cli.errors", "fuzzapf_cli.io_safety",
              "fuzzapf_cli.cli.*")

# Shows every screen in one interpreter, in order; imports are never undone, so the first
# screen after which a module is loaded is the one that imported it.
PROBE = textwrap.dedent("""
    import json, sys
    from fuzzapf_cli.cli import main
    first = {}
    for screen in json.loads(sys.argv[1]):
        sys.argv = ["fuzzapf", *screen.split()]
        try:
            main()
        except SystemExit:
            pass
        for m in list(sys.modules):
            ours = m.startswith("fuzzapf_cli")
            light = m in LIGHT_OURS or m.startswith("fuzzapf_cli.cli.")
            if m.split(".")[0] in HEAVY or (ours and not light):
                first.setdefault(m.split(".")[0] if m.split(".")[0] in HEAVY else m, screen)
    print(json.dumps(first), file=sys.stderr)
""")

def _last_json(code: str, *args: str) -> object:
    proc = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          timeout=120, check=False)
    return json.loads(proc.stderr.strip().splitlines()[-1])


def test_help_screens_import_no_heavy_library() -> None:
    code = f"HEAVY = {HEAVY!r}\nLIGHT_OURS = {LIGHT_OURS!r}\n" + PROBE
    screens = _screens()
    assert {"run --help", "sweep run --help", "fuzzy convert --help"} <= set(screens)
    first = _last_json(code, json.dumps(screens))
    assert isinstance(first, dict)
    # pydantic too: typer >= 0.2x would import it for the unset help flag of the group
    # above every `COMMAND --help` (cli.common._help_option keeps it a bool)
    assert not first, "imported by a help screen (module: first screen): " + json.dumps(first)


def test_package_exports_the_public_api_lazily() -> None:
    code = textwrap.dedent("""
        import json, sys
        import fuzzapf_cli
        before = sorted(m for m in ("numpy", "pydantic", "mcap", "matplotlib") if m in sys.modules)
        print(json.dumps(before), file=sys.stderr)
    """)
    assert _last_json(code) == []

    import importlib

    import fuzzapf_cli

    for name in fuzzapf_cli.__all__:
        value = getattr(fuzzapf_cli, name)
        if name != "__version__":
            module = importlib.import_module(fuzzapf_cli._EXPORTS[name])
            assert value is getattr(module, name), name
    assert set(fuzzapf_cli.__all__) == {"__version__", *fuzzapf_cli._EXPORTS}
    assert set(fuzzapf_cli.__all__) <= set(dir(fuzzapf_cli))
