"""The one registry of longitudinal laws: every law declares itself here, everything else asks.

A law is a frozen dataclass (see :mod:`controllers.base`) decorated with :func:`register`::

    @register("atc", roles=("CAV",), fallback="acc", equation="ATC")
    @dataclass(frozen=True)
    class ATC(AutomatedLaw): ...

which declares

* ``name``: the name scenario files use (``law = "atc"``), in summaries, trajectories and sweeps;
* ``roles``: which vehicle roles may drive it (traffic control reads connected vehicles behind: CAV only);
* ``default_for``: the roles whose default law it is;
* ``fallback``: the registered law it reduces to when every V2X term from behind is missing (the mode
  recorded in ``trajectories.csv``); the law itself says how terms are dropped (``mask_behind(live)``);
* ``equation``: the paper's equation label (or the source of a law from elsewhere).

A law with memory implements ``init_state`` and ``update`` (see :class:`controllers.base.StatefulLaw`); the
engines carry its state. Scenario loading, the engines, the V2X fallback, export and the linearisation
take everything from here, so a new law is one new module in ``controllers/`` plus a preset: the package
imports every module in it (:func:`load_all`).
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

ROLES: tuple[str, ...] = ("lead", "HV", "CHV", "AV", "CAV")


@dataclass(frozen=True)
class LawInfo:
    """What a registered law declares (see the module docstring)."""

    name: str
    cls: type
    roles: tuple[str, ...]
    default_for: tuple[str, ...] = ()
    fallback: str | None = None
    equation: str = ""

    @property
    def reads_behind(self) -> bool:
        """Whether the law reads connected vehicles behind (such a law declares the fallback it reduces to
        when their V2X terms are missing)."""
        return self.fallback is not None

    @property
    def stateful(self) -> bool:
        return hasattr(self.cls, "init_state") and hasattr(self.cls, "update")

    @property
    def parameters(self) -> tuple[str, ...]:
        """The law's own fields (its range policy's keys come separately: :meth:`policy_keys`)."""
        return tuple(f.name for f in dataclasses.fields(self.cls) if f.name != "policy")

    def policy_keys(self) -> tuple[str, ...]:
        """Range-policy keys a scenario may set for this law (a law may restrict them, e.g. IDM: v_max)."""
        from controllers.policies import RangePolicy
        default = tuple(f.name for f in dataclasses.fields(RangePolicy))
        return tuple(getattr(self.cls, "POLICY_KEYS", default))

    def default_policy(self):
        return next(f.default for f in dataclasses.fields(self.cls) if f.name == "policy")

    def tuple_fields(self) -> tuple[str, ...]:
        """Fields whose type admits a tuple: a TOML list given for them becomes a tuple (hashable)."""
        hints = typing.get_type_hints(self.cls)
        return tuple(name for name in self.parameters if "tuple" in str(hints.get(name, "")))


_REGISTRY: dict[str, LawInfo] = {}


def register(name: str, *, roles: tuple[str, ...], default_for: tuple[str, ...] = (), fallback: str | None = None,
             equation: str = "") -> Callable[[type], type]:
    """Class decorator declaring a law (see the module docstring)."""
    bad = [r for r in roles + default_for if r not in ROLES[1:]]
    if bad:
        raise ValueError(f"register({name!r}): unknown role {bad[0]!r}: roles are {', '.join(ROLES[1:])}")

    def decorate(cls: type) -> type:
        if name in _REGISTRY and _REGISTRY[name].cls.__qualname__ != cls.__qualname__:
            raise ValueError(f"register({name!r}): the name is taken by {_REGISTRY[name].cls.__name__}")
        _REGISTRY[name] = LawInfo(name, cls, tuple(roles), tuple(default_for), fallback, equation)
        cls.law_name = name
        return cls
    return decorate


_LOADED = False


def load_all() -> None:
    """Import every module of the ``controllers`` package (this file's folder), so that each registers
    its laws (once per process)."""
    global _LOADED
    if _LOADED:
        return
    for module in pkgutil.iter_modules([str(Path(__file__).resolve().parent)]):
        if not module.name.startswith("_"):
            importlib.import_module(f"{__package__}.{module.name}")
    _LOADED = True


def laws() -> dict[str, LawInfo]:
    """Every registered law by name, in registration order."""
    load_all()
    return dict(_REGISTRY)


def get(name: str) -> LawInfo:
    """The LawInfo of a registered name (KeyError naming the known laws)."""
    table = laws()
    if name not in table:
        raise KeyError(f"unknown law {name!r}: known laws are {', '.join(table)}")
    return table[name]


def info(law: Any) -> LawInfo:
    """The LawInfo of a law object or class."""
    cls = law if isinstance(law, type) else type(law)
    return get(getattr(cls, "law_name", cls.__name__.lower()))


def name_of(law: Any) -> str:
    """The registered name of a law object or class ("atc", ...)."""
    return info(law).name


def laws_for(role: str) -> tuple[str, ...]:
    """Names of the laws a role may drive."""
    return tuple(name for name, i in laws().items() if role in i.roles)


def default_for(role: str) -> str:
    """The default law of a role."""
    return next(name for name, i in laws().items() if role in i.default_for)


def mask_behind(law: Any, live: tuple[bool, ...]) -> Any:
    """The law with the terms of its connected vehicles that are not ``live`` dropped (its gains at 0);
    with none live it equals its registered ``fallback``."""
    return law.mask_behind(tuple(live))


def build(name: str, params: dict[str, Any], policy_overrides: dict[str, Any]) -> Any:
    """An instance of law ``name`` from its own parameters and range-policy overrides (lists -> tuples)."""
    i = get(name)
    kwargs = {k: (tuple(v) if isinstance(v, list) else v) for k, v in params.items()}
    policy = i.default_policy()
    if policy_overrides:
        policy = dataclasses.replace(policy, **policy_overrides)
    return i.cls(policy=policy, **kwargs)
