"""What the scenario checks and the placement read of a scenario, as a memo key: two scenarios with equal
views pass or fail :func:`sumo_vring.scenario.validate.check` alike, with the same message, and
:func:`sumo_vring.engines.prepare.prepare_run` places them alike (a grid over control gains is one view).

Of a law they read its type, range policy, delay, the vehicles it reads ahead and behind, whether it feeds
back the acceleration ahead, and its equilibrium headway h*(v): the range policy's where the law's class
takes it from there (``return self.policy.headway(v)``: the automated laws and the OVM), else the law
itself, every field. Everything else of the scenario is read as it is.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from controllers.base import AutomatedLaw, reads_accel_ahead
from controllers.human import OVM

#: equilibrium headways that are the range policy's h*(v)
_POLICY_EQUILIBRIUM = (AutomatedLaw.equilibrium_headway, OVM.equilibrium_headway)
#: scenario fields that are not read (the source dicts), or read apart (the vehicles)
_APART = ("vehicles", "source", "composition")


def value_view(value: Any) -> Any:
    """A value as a key: itself where hashable, else its identity (valid while the value lives)."""
    try:
        hash(value)
    except TypeError:
        return ("id", id(value))
    return value


def law_view(law) -> Any:
    """What the checks and the placement read of a law (see the module docstring); None for no law."""
    if law is None:
        return None
    own = getattr(type(law), "equilibrium_headway", None)
    eq = "policy" if own in _POLICY_EQUILIBRIUM else value_view(law)
    return (type(law), value_view(law.policy), float(law.delay), law.n_ahead, law.n_connected,
            reads_accel_ahead(law), eq)


#: vehicle -> its view, by identity (the vehicle is kept, so that its id is not reused): the scenarios of a
#: sweep share every vehicle object but the swept ones (sweep/points.py), whose views are then worked out once
_VEHICLE_VIEWS: dict[int, tuple[Any, Any]] = {}


def vehicle_view(v) -> Any:
    """A vehicle's fields but its law (values, or identities where unhashable), and its law's view."""
    got = _VEHICLE_VIEWS.get(id(v))
    if got is not None and got[0] is v:
        return got[1]
    view = (tuple(value_view(getattr(v, f.name)) for f in dataclasses.fields(v) if f.name != "law"), law_view(v.law))
    if len(_VEHICLE_VIEWS) > 100_000:
        _VEHICLE_VIEWS.clear()
    _VEHICLE_VIEWS[id(v)] = (v, view)
    return view


def scenario_view(sc) -> Any:
    """The view of a whole scenario: its fields (values, or identities where unhashable), each vehicle's
    view (:func:`vehicle_view`)."""
    top = tuple((f.name, value_view(getattr(sc, f.name))) for f in dataclasses.fields(sc) if f.name not in _APART)
    return top, tuple(map(vehicle_view, sc.vehicles))
