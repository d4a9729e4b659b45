"""``connected.pick = "cav-ahead"`` (issue 16 §2; sumo_vring/open/partners.py): each CAV's connected vehicle is
the nearest CAV *ahead* of it (any lane), checked in SUMO on the shipped highway (3 lanes, an on-ramp, lane
changes) against SUMO's router distance (``simulation.getDistanceRoad``, test_open_partners.reference_distance)
with the roles swapped: the CAV is behind its partner by [0, range] m, rear to rear."""

from __future__ import annotations

import numpy as np
import pytest

from sumo_vring.core.errors import ScenarioError
from sumo_vring.open.command import sumo_command
from sumo_vring.open.loop import OpenLoop
from sumo_vring.scenario.open import load_open
from test_open_partners import (RANGE, Recorded, assert_dropped_only_when_gone, assert_held_within_range,
                                reference_distance)


class Ahead(Recorded):
    """:class:`test_open_partners.Recorded` with the roles swapped: the distance is the CAV's behind its
    partner, and only CAVs are candidates."""

    def gap(self, cav: str, x: str) -> float | None:
        return reference_distance(self.api, x, cav)

    def candidate(self, x: str) -> bool:
        return self._is_cav(x)


@pytest.fixture(scope="module")
def ahead_run():
    sc = load_open("highway-onramp-10", ["duration=240", "cav.connected.pick=cav-ahead",
                                         "cav.connected.behind=1", f"cav.connected.range={RANGE}"])
    loop = Ahead(sc, record=True)
    res = loop.run(sumo_command(sc, None))
    return loop, res


def test_partner_is_a_cav_ahead_within_range(ahead_run) -> None:
    loop, res = ahead_run
    assert res.status == "ok"
    held = [(k, c, p, d) for k, c, p, d, _ in loop.log if p]
    assert len(held) > 500
    assert all(loop._is_cav(p) or p not in loop.index for _, _, p, _ in held)
    assert_held_within_range([d for *_, d in held])      # the loop's distance, roles swapped


def test_partner_is_the_nearest_cav_ahead_when_acquired_and_dropped_only_when_it_leaves(ahead_run) -> None:
    loop, res = ahead_run
    assert_dropped_only_when_gone(loop)
    ok = 0
    for k, c, p, near in loop.acquired:
        if any(not np.isfinite(d) for d, _ in near):
            continue
        assert near, (k, c, p)
        assert p in [x for d, x in near if abs(d - near[0][0]) < 1e-3], (k, c, p, near[:3])
        ok += 1
    assert ok >= 5
    share = res.connected_live_share()
    expected = 1.0 - sum(res.feedback_missing_s.values()) / sum(res.connected_time_s.values())
    assert share == pytest.approx(expected, abs=1e-12) and 0.0 < share < 1.0


def test_cav_ahead_is_an_allowed_pick() -> None:
    assert load_open("highway-onramp-10", ["cav.connected.pick=cav-ahead"]).types[1].connected.pick == "cav-ahead"
    with pytest.raises(ScenarioError, match=r"connected\.pick = 'ahead': must be one of lane, edge, distance, cav, "
                                            r"cav-ahead$"):
        load_open("highway-onramp-10", ["cav.connected.pick=ahead"])


class Both(OpenLoop):
    """Records per step each CAV's two terms with SUMO's distance: term 0 behind the CAV, term 1 ahead of it."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.log: list[tuple[str, str, float | None, str, float | None]] = []
        inner = self.partners.of

        def of(k, vid, c, look):
            got = inner(k, vid, c, look)
            b, a = got
            self.log.append((vid, b, reference_distance(self.api, vid, b) if b else None,
                             a, reference_distance(self.api, a, vid) if a else None))
            return got
        self.partners.of = of


def test_per_term_picks_read_the_cav_behind_and_the_cav_ahead() -> None:
    """``pick = ["cav", "cav-ahead"]``, ``behind = [1, 1]``: one gain of ATC_multi's beta_b list each."""
    sc = load_open("highway-onramp-10", ["duration=240", 'cav.connected.pick=["cav", "cav-ahead"]',
                                         "cav.connected.behind=[1, 1]", "cav.beta_b=[0.2, 0.2]",
                                         f"cav.connected.range={RANGE}"])
    assert sc.types[1].connected.picks == ("cav", "cav-ahead")
    loop = Both(sc, record=False)
    res = loop.run(sumo_command(sc, None))
    assert res.status == "ok"
    for j in (2, 4):         # term 0: rear-to-rear distance of the partner behind; term 1: of the CAV behind it
        d = [x[j] for x in loop.log if x[j - 1] and x[j] is not None and np.isfinite(x[j])]
        assert len(d) > 300 and min(d) >= -1e-6 and max(d) <= RANGE + 1e-6, j
    assert all(loop._is_cav(p) for x in loop.log for p in (x[1], x[3]) if p and p in loop.index)
    with pytest.raises(ScenarioError, match=r"names a position twice with the same pick"):
        load_open("highway-onramp-10", ['cav.connected.pick=["cav", "cav"]', "cav.connected.behind=[1, 1]"])
    with pytest.raises(ScenarioError, match=r"a list needs one of lane, .* per position of behind \(2\)"):
        load_open("highway-onramp-10", ['cav.connected.pick=["cav"]', "cav.connected.behind=[1, 1]"])
