"""A grid point built from the once-validated base (sumo_vring.sweep.points) is the scenario, or the refusal, that
Scenario.from_dict of the point's raw dict gives: compared field by field (and the raw source) over grids that
take the incremental path (law gains, policy keys, a counted group, law names) and grids that do not."""

from __future__ import annotations

import pytest

from sumo_vring import sweep
from sumo_vring.core.errors import ScenarioError
from sumo_vring.sweep.points import PointBuilder

GRIDS = [
    ("fig5-atc", ["cav.beta=0:1:0.25", "cav.beta_b=0:0.3:0.1"]),           # the Fig. 6 axes
    ("fig5-atc", ["cav.beta=-0.5:0.5:0.5", "cav.sigma=0:1:0.5"]),          # refusals: a negative gain, sigma < dt
    ("fig5-atc", ["hv.alpha=0:2:1", "cav.h_st=1:10:4.5"]),                 # a counted group, a policy key
    ("fig5-atc", ["cav.v_max=10:40:10"]),                                  # v_star above v_max: refused by the checks
    ("fig5-acc", ["av.beta=0:1:0.5", "duration=10:30:10"]),                # a top-level key: the whole build
    ("ring-acc", ["hv.alpha=0.1:1:0.3"]),
    ("fig5-atc", ["cav.nonsense=1:2:1"]),                                  # an unknown key
    ("fig5-atc", ["hv.length=4:6:1"]),                                     # a body key: the whole build
]


def _outcome(build, point):
    try:
        return build(point)
    except ScenarioError as exc:
        return ("refused", str(exc))


@pytest.mark.parametrize("preset,grid", GRIDS)
def test_points_equal_the_full_build(preset, grid):
    raw, base_dir = sweep.read_base(preset)
    builder = PointBuilder(raw, base_dir)
    for point in sweep.grid_points(sweep.parse_grid(grid)):
        fast = _outcome(builder.build, point)
        full = _outcome(lambda p: sweep.build_point(raw, base_dir, p), point)
        assert fast == full, point
        if not isinstance(full, tuple):
            assert fast.source == full.source, point


def test_a_law_switch_is_rebuilt_and_checked():
    raw, base_dir = sweep.read_base("fig5-atc")
    builder = PointBuilder(raw, base_dir)
    for point in ({"cav.law": "ctc"}, {"cav.law": "acc"}, {"cav.law": "ovm"}):
        assert _outcome(builder.build, point) == _outcome(lambda p: sweep.build_point(raw, base_dir, p), point)


def test_prepare_refuses_as_before():
    """The sweep's one line names the axis value and carries the full build's own message."""
    raw, base_dir = sweep.read_base("fig5-atc")
    with pytest.raises(ScenarioError) as full:
        sweep.build_point(raw, base_dir, {"cav.sigma": 0.0})
    with pytest.raises(sweep.SweepError) as got:
        sweep.prepare("fig5-atc", ["cav.sigma=0:1:0.5"])
    assert str(got.value) == f"--grid cav.sigma=0.0: {full.value}"


def test_equal_views_place_alike_and_other_laws_differ():
    """Scenarios that differ only in gains share a view, and prepare_run places them identically (what the
    batch engine's memo relies on); a change of range policy or of delay is another view."""
    from sumo_vring.engines.prepare import prepare_run
    from sumo_vring.scenario.views import scenario_view
    raw, base_dir = sweep.read_base("fig5-atc")
    builder = PointBuilder(raw, base_dir)
    a, b = builder.build({"cav.beta": 0.1, "cav.beta_b": 0.0}), builder.build({"cav.beta": 0.9, "cav.beta_b": 0.3})
    assert scenario_view(a) == scenario_view(b)
    ra, rb = prepare_run(a), prepare_run(b)
    assert (ra.s0 == rb.s0).all() and (ra.v0 == rb.v0).all() and ra.v_star == rb.v_star
    assert ra.road.length == rb.road.length
    for other in ({"cav.h_st": 6.0}, {"cav.v_max": 35.0}, {"cav.sigma": 0.5}):
        assert scenario_view(builder.build(other)) != scenario_view(a), other
