"""Field types and the base model shared by every part of the scenario schema."""

from __future__ import annotations

import math
import typing
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
)

Num = Annotated[float, Field(strict=True, allow_inf_nan=False)]


def _whole(value: Any) -> Any:
    """`2e3` is a float in YAML; accept it where a whole number is wanted."""
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        return int(value)
    return value


Int = Annotated[int, BeforeValidator(_whole), Field(strict=True)]
Positive = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)]
NonNegative = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
Vec2 = tuple[Num, Num]
Outcome = Literal["reached", "collision", "stuck", "timeout"]
OUTCOMES: tuple[str, ...] = typing.get_args(Outcome)


def registered_planners() -> tuple[str, ...]:
    """The planner registry's names (`planners.registry`, the one list of planners). The
    registry sits above the schema, so it is imported when a scenario is validated or the
    JSON Schema generated, never when this module loads."""
    from ..planners.registry import planner_names

    return planner_names()


def _known_planner(name: str) -> str:
    from ..planners.registry import unknown_planner

    problem = unknown_planner(name, variants=False)
    if problem is not None:
        raise ValueError(problem)
    return name


def _planner_enum(schema: dict[str, Any]) -> None:
    schema.update(enum=list(registered_planners()), type="string")


#: A registered planner's name: validated against the registry, its JSON Schema an enum of it.
PlannerName = Annotated[str, AfterValidator(_known_planner),
                        Field(json_schema_extra=_planner_enum)]


class Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
