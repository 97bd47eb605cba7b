"""The one registry every extension point uses (`fuzzapf_cli.registry`)."""

from __future__ import annotations

from pathlib import Path

import pytest

from fuzzapf_cli import escapes, geometry, kinematics
from fuzzapf_cli.errors import FuzzapfError, exit_code
from fuzzapf_cli.fuzzy import defuzzify, formats, membership
from fuzzapf_cli.planners import registry as planners
from fuzzapf_cli.registry import Registry, UnknownName


def test_every_extension_point_is_one_registry():
    for reg in (planners.PLANNERS, geometry.SHAPES, escapes.ESCAPES, kinematics.MODELS,
                membership.SHAPES, defuzzify.DEFUZZIFIERS, formats.FORMATS):
        assert isinstance(reg, Registry)
        assert reg.names() and all(isinstance(n, str) for n in reg.names())
        with pytest.raises(UnknownName, match=f"^unknown {reg.what} 'nope'; known: "):
            reg["nope"]
    assert planners.planner_names() == planners.PLANNERS.names()
    assert escapes.escape_names() == ("wall_follow", "virtual_goal", "random_walk")
    assert kinematics.MODELS["diff_drive"].name == "diff_drive"
    assert geometry.SHAPES["polygon"].kind == "polygon"


def test_register_names_the_item_and_keeps_the_order():
    reg: Registry[type] = Registry("widget", attr="label")

    @reg.register("b")
    class B:
        pass

    @reg.register("a")
    class A:
        pass

    assert reg.names() == ("b", "a") and A.label == "a" and reg["b"] is B
    assert reg.add("c", int) is int and list(reg) == ["b", "a", "c"]


def test_an_unknown_name_is_a_key_error_and_bad_user_input():
    reg: Registry[int] = Registry("colour")
    reg.add("red", 1)
    with pytest.raises(KeyError) as info:
        reg["blue"]
    assert str(info.value) == "unknown colour 'blue'; known: red"
    assert isinstance(info.value, FuzzapfError) and exit_code(info.value) == 2
    assert reg.get("blue") is None and "blue" not in reg


def test_entry_points_are_discovered_once_on_a_miss_and_checked(tmp_path: Path,
                                                                monkeypatch):
    site = tmp_path / "site"
    info = site / "demo-0.1.dist-info"
    info.mkdir(parents=True)
    (site / "demo_items.py").write_text("GOOD = 7\nBAD = 'x'\n", encoding="utf-8")
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: demo\nVersion: 0.1\n",
                                   encoding="utf-8")
    (info / "entry_points.txt").write_text("[fuzzapf.test_items]\ngood = demo_items:GOOD\n",
                                           encoding="utf-8")
    monkeypatch.syspath_prepend(str(site))

    def whole(where: str, item: object) -> int:
        if not isinstance(item, int):
            raise TypeError(f"{where} is not an int")
        return item

    reg: Registry[int] = Registry("item", group="fuzzapf.test_items", check=whole)
    reg.add("builtin", 1)
    assert dict.get(reg, "good") is None  # nothing looked up yet
    assert reg["good"] == 7 and reg.names() == ("builtin", "good")

    (info / "entry_points.txt").write_text("[fuzzapf.test_items]\nbad = demo_items:BAD\n",
                                           encoding="utf-8")
    with pytest.raises(UnknownName):  # discovered once: a later entry point is not seen
        reg["bad"]
    with pytest.raises(TypeError, match=r"entry point bad = demo_items:BAD .* not an int"):
        reg.discover(again=True)


def test_a_runs_planner_is_looked_up_once_for_what_it_declares():
    """`planners.declared` is the lookup of the log writer, report and plot: a run's planner
    label (a reading, an escape variant) names its class; an unregistered one declares
    nothing. Whether the forces are shown follows from the channels a planner records."""
    from fuzzapf_cli.planners import Planner, declared, planner_class

    fuzzy = planner_class("fuzzy")
    assert declared("fuzzy") is declared("fuzzy@robust") is declared("fuzzy+wall_follow") \
        is fuzzy
    assert declared("not_installed_here") is Planner
    assert Planner.channels == () and not Planner.records_forces()
    for name in planners.planner_names():
        cls = planner_class(name)
        # the APF planners sum forces and record them; the baselines command a velocity
        assert cls.records_forces() == (cls.commands == "direction"), name
