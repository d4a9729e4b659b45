"""Generic checks of TOML-shaped tables, shared by the closed and the open scenario validation: unknown keys,
bounded numbers, sub-tables, dataclasses built with one-line errors, a law built from its parameters."""

from __future__ import annotations

import dataclasses
from typing import Any, Iterable, Mapping

from controllers import registry
from controllers.policies import SHAPES
from controllers.validate import check_limit
from sumo_vring.core.errors import ScenarioError
from sumo_vring.scenario.parts import BODY_KEYS, ENTRY_KEYS


def reject_unknown(where: str, table: Mapping[str, Any], allowed: Iterable[str]) -> None:
    allowed = tuple(allowed)
    for key in table:
        if key not in allowed:
            raise ScenarioError(f"{where}: unknown key {key!r}: allowed keys are {', '.join(allowed)}")


def checked_number(where: str, value: Any, *, hi: float | None = None) -> float:
    """A top-level number checked against its LIMITS entry (``where`` = "scenario.<key>"), ``hi`` a lower
    upper bound where the mode sets one (the open mode's duration)."""
    owner, name = where.rsplit(".", 1)
    try:
        check_limit(owner, name, value, hi=hi)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    return float(value)


#: SUMO's time resolution [s]: its clock counts milliseconds, so a step must be a whole number of them
SUMO_TIME_RESOLUTION = 0.001


def checked_step(where: str, value: Any) -> float:
    """The simulation step [s]: its LIMITS bound, and a whole number of milliseconds (SUMO rounds a finer
    step-length to its 1 ms clock, and a run's own times would then drift from SUMO's)."""
    step = checked_number(where, value)
    ms = step / SUMO_TIME_RESOLUTION
    if abs(ms - round(ms)) > 1e-9 * ms:
        raise ScenarioError(f"{where} = {value!r}: must be a whole number of milliseconds (SUMO's clock counts "
                            f"ms), in (0, 1] s")
    return step


def checked_string(where: str, value: Any) -> str:
    """A key documented as a string: a number or a table is refused, not turned into text."""
    if not isinstance(value, str):
        raise ScenarioError(f"{where} = {value!r}: must be a string (in quotes)")
    return value


#: range-policy keys that only some shapes use: given for another shape they would do nothing
SHAPE_KEYS = {"kappa": ("idm",), "h_go": tuple(shape for shape in SHAPES if shape != "idm")}


def check_shape_keys(where: str, law: Any, given: Mapping[str, str]) -> None:
    """A range-policy key given (``given``: key -> where it was written) for a shape that does not use it."""
    shape = getattr(getattr(law, "policy", None), "shape", None)
    for key, written in given.items():
        if shape is not None and shape not in SHAPE_KEYS[key]:
            raise ScenarioError(f"{written} = {getattr(law.policy, key)!r}: only used with shape = "
                                f"{' or '.join(map(repr, SHAPE_KEYS[key]))}, but {where} has shape = {shape!r}: "
                                f"remove it or set the shape")


def sub_table(raw: Mapping[str, Any], key: str) -> dict[str, Any]:
    table = raw.get(key, {})
    if not isinstance(table, dict):
        raise ScenarioError(f"{key}: must be a table, got {table!r}")
    return dict(table)


def make_checked(cls, where: str, kwargs: dict[str, Any]):
    fields = {f.name for f in dataclasses.fields(cls)}
    reject_unknown(where, kwargs, sorted(fields))
    try:
        return cls(**kwargs)
    except ScenarioError:
        raise
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def build_law(where: str, role: str, params: dict[str, Any], group: str = "", group_keys: Iterable[str] = ()):
    """Build the law of one vehicle from its merged parameters (law fields + policy fields); a key that
    came from the ``[human]`` / ``[automated]`` table (``group_keys``) is reported there."""
    name = params.pop("law", registry.default_for(role))
    allowed_laws = registry.laws_for(role)
    if name not in allowed_laws:
        raise ScenarioError(f"{where}.law = {name!r}: a {role} may use {', '.join(allowed_laws)}")
    law = registry.get(name)
    policy_keys = law.policy_keys()
    policy_kw = {k: params.pop(k) for k in list(params) if k in policy_keys}
    allowed = list(law.parameters) + list(policy_keys) + list(BODY_KEYS) + list(ENTRY_KEYS)
    from_group = {k: v for k, v in params.items() if k in set(group_keys)}
    reject_unknown(f"{group} (law {name} of {where})", from_group, allowed)
    reject_unknown(f"{where} ({name})", params, allowed)
    try:
        return registry.build(name, {k: params[k] for k in law.parameters if k in params}, policy_kw)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{where}: {exc}") from None
