"""Mixed-traffic composition generator: a ``[composition]`` table expanded into ``[[vehicles]]`` entries.

::

    [composition]
    count = 30                 # vehicles (a straight road puts a prescribed lead "lead" in front of them)
    seed = 7                   # seeds every draw below
    av = 0.1                   # penetration rates: fractions of count, rounded to whole vehicles;
    cav = 0.1                  #   the rest are HV
    chv = 0.2
    # or, instead of rates, explicit places (1 = first vehicle behind the lead / first on the ring):
    # positions = { cav = [1], chv = [11, 21], av = [5] }
    human = { tau = [0.6, 1.0], alpha = [0.08, 0.12], beta = [0.5, 0.7] }   # per-driver parameters:
                               #   [lo, hi] drawn uniformly, a number fixed (any key of the human law)
    cav_law = "atc"            # optional: the law of the CAVs / AVs (default: [automated] law)
    av_law = "acc"
    link = { max_behind = 10, range = 300.0 }   # for CAVs whose law reads vehicles behind (connected = "auto")

Vehicles are named ``v1`` .. ``v<count>`` from the front; the law of each role comes from the ``[human]`` and
``[automated]`` tables as usual. The draws, in this order and all from one ``numpy.random.default_rng(seed)``:
a permutation of the places (the first round(cav count) get CAV, the next AV, the next CHV), then, for
every human driver from the front, each ``human`` range in the order written.

The expanded list replaces ``composition`` in the scenario's source, so ``Scenario.source`` reruns exactly
the drawn traffic, and ``Scenario.composition`` keeps the table and the drawn vehicles for the summary.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from controllers import registry
from sumo_vring.core.errors import ScenarioError

KEYS = ("count", "seed", "av", "cav", "chv", "positions", "human", "link", "av_law", "cav_law")
RATE_ROLES = (("cav", "CAV"), ("av", "AV"), ("chv", "CHV"))


def _int(where: str, value: Any, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise ScenarioError(f"{where} = {value!r}: must be an integer >= {lo}")
    return value


def _rate(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
        raise ScenarioError(f"{where} = {value!r}: must be a penetration rate in [0, 1]")
    return float(value)


def expand(table: Mapping[str, Any], *, ring: bool, automated_law: str) -> tuple[list[dict], dict]:
    """(vehicle entries, record) for a composition table; ``record`` goes to ``Scenario.composition``."""
    for key in table:
        if key not in KEYS:
            raise ScenarioError(f"composition: unknown key {key!r}: allowed keys are {', '.join(KEYS)}")
    count = _int("composition.count", table.get("count"), 1) if "count" in table else None
    if count is None:
        raise ScenarioError("composition.count: missing: give the number of vehicles")
    seed = _int("composition.seed", table.get("seed", 0), 0)
    rng = np.random.default_rng(seed)
    roles = ["HV"] * count
    rates = {k: _rate(f"composition.{k}", table[k]) for k, _ in RATE_ROLES if k in table}
    if "positions" in table:
        if rates:
            raise ScenarioError(f"composition: give either rates ({', '.join(rates)}) or positions, not both")
        positions = table["positions"]
        if not isinstance(positions, dict):
            raise ScenarioError(f"composition.positions = {positions!r}: must be a table like {{ cav = [1] }}")
        for key, places in positions.items():
            role = dict(RATE_ROLES).get(key)
            if role is None:
                raise ScenarioError(f"composition.positions: unknown role {key!r}: must be cav, av or chv")
            if not isinstance(places, list):
                raise ScenarioError(f"composition.positions.{key} = {places!r}: must be a list of places")
            for p in places:
                if isinstance(p, bool) or not isinstance(p, int) or not 1 <= p <= count:
                    raise ScenarioError(f"composition.positions.{key}: place {p!r} must be an integer in "
                                        f"1..{count}")
                if roles[p - 1] != "HV":
                    raise ScenarioError(f"composition.positions.{key}: place {p} is already {roles[p - 1]}")
                roles[p - 1] = role
    else:
        numbers = {k: int(round(r * count)) for k, r in rates.items()}
        if sum(numbers.values()) > count:
            raise ScenarioError(f"composition: rates {rates} make {sum(numbers.values())} vehicles: more than "
                                f"count = {count}")
        order = rng.permutation(count)
        start = 0
        for key, role in RATE_ROLES:
            for p in order[start:start + numbers.get(key, 0)]:
                roles[int(p)] = role
            start += numbers.get(key, 0)

    human = table.get("human", {})
    if not isinstance(human, dict):
        raise ScenarioError(f"composition.human = {human!r}: must be a table of parameter = [lo, hi] or number")
    for key, spec in human.items():
        ok = (isinstance(spec, (int, float)) and not isinstance(spec, bool)) or (
            isinstance(spec, list) and len(spec) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                              for x in spec) and spec[0] <= spec[1])
        if not ok:
            raise ScenarioError(f"composition.human.{key} = {spec!r}: must be a number or a range [lo, hi] with "
                                f"lo <= hi")
    link = table.get("link")
    if link is not None and not isinstance(link, dict):
        raise ScenarioError(f"composition.link = {link!r}: must be a table of link parameters")
    laws = {role: table[key] for key, role in (("cav_law", "CAV"), ("av_law", "AV")) if key in table}
    for role, law in laws.items():
        if not isinstance(law, str):
            raise ScenarioError(f"composition.{role.lower()}_law = {law!r}: must be a law name")
    cav_law = laws.get("CAV", automated_law)
    needs_behind = cav_law in registry.laws() and registry.get(cav_law).reads_behind

    entries: list[dict] = [] if ring else [{"id": "lead", "role": "lead"}]
    for place, role in enumerate(roles, start=1):
        entry: dict[str, Any] = {"id": f"v{place}", "role": role}
        if role in laws:
            entry["law"] = laws[role]
        if role in ("HV", "CHV"):
            for key, spec in human.items():
                entry[key] = float(rng.uniform(spec[0], spec[1])) if isinstance(spec, list) else spec
        if role == "CAV" and needs_behind:
            if link is None or "max_behind" not in link:
                raise ScenarioError(f"composition.link.max_behind: missing: CAVs with law {laws.get('CAV', automated_law)!r} "
                                    f"read a connected vehicle behind, chosen among the max_behind vehicles behind")
            entry["connected"] = "auto"
            entry["link"] = dict(link)
        entries.append(entry)
    record = {"input": dict(table), "seed": seed, "roles": roles,
              "vehicles": [dict(e) for e in entries]}
    return entries, record
