"""One kind of registry for every extension point: names to things, found in one place.

Planners, obstacle shapes, escape strategies, kinematic models, membership functions,
defuzzifiers and fuzzy file formats are each a `Registry`: a name→item mapping (a `dict`, so
lookups cost what a dict's do) with a `register(name)` decorator, `add(name, item)` for
instances, `names()`, and a lookup that fails with one message for all of them,
``unknown planner 'x'; known: a, b``. A registry may also name an entry-point group: the
items other distributions declare there are loaded the first time a name is missing or the
names are listed (`importlib.metadata` is imported only then, so `fuzzapf --help` stays cheap).

This module sits at the bottom with `errors`: it imports nothing else of fuzzapf.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar

from .errors import FuzzapfError

T = TypeVar("T")
C = TypeVar("C")


class UnknownName(FuzzapfError, KeyError):
    """A name no registry entry has: ``unknown WHAT 'name'; known: ...`` (a KeyError, so
    `except KeyError` keeps working, and bad user input for the command line)."""

    def __init__(self, what: str, name: str, known: tuple[str, ...]) -> None:
        self.what, self.name, self.known = what, name, known
        super().__init__(f"unknown {what} {name!r}; known: {', '.join(known)}")

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class Registry(dict[str, T], Generic[T]):
    """Items of one kind by name, in registration order.

    `what` names the kind in messages ("planner"); `attr`, when given, is set on each item
    registered through the decorator to its name (`cls.name`, `cls.kind`); `group` is an
    entry-point group to discover items from; `check(name, item)` validates a discovered item
    (raising TypeError) before it is registered.
    """

    def __init__(self, what: str, *, attr: str | None = None, group: str | None = None,
                 check: Callable[[str, Any], T] | None = None) -> None:
        super().__init__()
        self.what, self.attr, self.group, self.check = what, attr, group, check
        self.discovered = group is None

    def register(self, name: str) -> Callable[[C], C]:
        """Decorator: register the decorated class (or function) as `name`."""

        def deco(item: C) -> C:
            if self.attr is not None:
                setattr(item, self.attr, name)
            self[name] = item  # type: ignore[assignment]
            return item

        return deco

    def add(self, name: str, item: T) -> T:
        """Register an instance as `name`; returns it."""
        self[name] = item
        return item

    def names(self) -> tuple[str, ...]:
        """Every registered name: the built-in ones first, then the discovered ones."""
        self.discover()
        return tuple(self)

    def __missing__(self, name: str) -> T:
        """`registry[name]` for a name not (yet) there: discover, then fail with the names."""
        if not self.discovered:
            self.discover()
            if name in self:
                return dict.__getitem__(self, name)
        raise UnknownName(self.what, name, tuple(self))

    def discover(self, *, again: bool = False) -> None:
        """Register the items other distributions declare in the entry-point group (once;
        `again` looks again, e.g. after a distribution was added to sys.path). A name that
        is already registered keeps its item."""
        if self.group is None or (self.discovered and not again):
            return
        self.discovered = True
        from importlib.metadata import entry_points

        for ep in entry_points(group=self.group):
            if ep.name in self:
                continue
            item = ep.load()
            if self.check is not None:
                item = self.check(f"entry point {ep.name} = {ep.value} ({self.group})", item)
            self.register(ep.name)(item)
