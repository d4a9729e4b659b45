"""sumo_vring.model.netxml against sumolib's readNet, the independent reader it replaces, on SUMO's own networks:
the shipped ones, and every network of the eclipse-sumo wheel's tools/game folder (OSM motorways, a city,
rail, pedestrian crossings, gzip-compressed ones). Equal means: the same edges in the same order with the same
lanes, lane lengths to the bit (both read the same decimal text), the same connections in file order with the
same via lanes, the same incoming edges, and the same answer to "is there a path from a to b"."""

from __future__ import annotations

import gzip
import itertools
import random
from pathlib import Path

import pytest

import sumo
from sumo_vring.model import netxml
from sumo_vring.model.networks import ring_geometry, straight_geometry
from sumo_vring.core.errors import NetworkError

REPO = Path(__file__).resolve().parents[1]
GAME = Path(sumo.SUMO_HOME) / "tools" / "game"
NETS = sorted([*REPO.glob("networks/**/*.net.xml"), *GAME.glob("**/*.net.xml"), *GAME.glob("**/*.net.xml.gz")])


def _sumolib(path: Path, with_internal: bool):
    import sumolib
    return sumolib.net.readNet(str(path), withInternal=with_internal)


def test_there_are_networks_to_compare():
    assert len(NETS) >= 10, NETS   # 3 shipped here + the wheel's game networks


@pytest.mark.parametrize("with_internal", [False, True])
@pytest.mark.parametrize("path", NETS, ids=lambda p: p.name)
def test_graph_equals_sumolib(path, with_internal):
    ref = _sumolib(path, with_internal)
    net = netxml.read_net(path, with_internal=with_internal)
    assert list(net.edges) == [e.getID() for e in ref.getEdges()]
    assert [e.id for e in net.normal_edges()] == [e.getID() for e in ref.getEdges(withInternal=False)]
    for e in ref.getEdges():
        mine = net.edges[e.getID()]
        assert mine.function == e.getFunction()
        assert mine.lanes == [lane.getID() for lane in e.getLanes()]
        assert [net.lane_length[x] for x in mine.lanes] == [lane.getLength() for lane in e.getLanes()]
        assert sorted(mine.outgoing) == sorted(x.getID() for x in e.getOutgoing())
        assert sorted(mine.incoming) == sorted(x.getID() for x in e.getIncoming())
        if e.getLanes():
            assert net.edge_length(e.getID()) == e.getLength()
        for lane in e.getLanes():
            assert [(c.to_lane, c.via) for c in net.lane_outgoing[lane.getID()]] == \
                   [(c.getToLane().getID(), c.getViaLaneID() or "") for c in lane.getOutgoing()]


@pytest.mark.parametrize("path", NETS, ids=lambda p: p.name)
def test_reachability_equals_sumolib_shortest_path(path):
    """200 random pairs of normal edges (all pairs on small networks): a path exists for netxml exactly when
    sumolib's getShortestPath finds one."""
    ref = _sumolib(path, False)
    net = netxml.read_net(path, with_internal=False)
    ids = [e.getID() for e in ref.getEdges(withInternal=False)]
    pairs = list(itertools.product(ids, ids))
    pairs = random.Random(1).sample(pairs, 200) if len(pairs) > 200 else pairs
    got = [net.reachable(a, b) for a, b in pairs]
    want = [ref.getShortestPath(ref.getEdge(a), ref.getEdge(b))[0] is not None for a, b in pairs]
    assert got == want


def test_gzip_compressed_network_reads_as_the_plain_one(tmp_path):
    plain = REPO / "networks" / "straight.net.xml"
    packed = tmp_path / "straight.net.xml.gz"
    packed.write_bytes(gzip.compress(plain.read_bytes()))
    assert straight_geometry(packed) == straight_geometry(plain)


def _ring_with(tmp_path: Path, old: str, new: str) -> Path:
    """The shipped ring's network with the first ``old`` replaced by ``new``."""
    text = (REPO / "networks" / "ring.net.xml").read_text()
    assert old in text
    bad = tmp_path / "bad.net.xml"
    bad.write_text(text.replace(old, new, 1))
    return bad


def test_connection_to_a_missing_edge_or_lane_is_a_value_error(tmp_path):
    with pytest.raises(ValueError, match="no edge 'E9'"):
        netxml.read_net(_ring_with(tmp_path, '<connection from="E0" to="E1"', '<connection from="E0" to="E9"'),
                        with_internal=True)
    with pytest.raises(ValueError, match="has no lane '3'"):
        netxml.read_net(_ring_with(tmp_path, 'fromLane="0"', 'fromLane="3"'), with_internal=True)


def test_a_lane_path_into_nowhere_is_a_network_error(tmp_path):
    with pytest.raises(NetworkError, match="does not have"):
        ring_geometry(_ring_with(tmp_path, 'via=":', 'via=":missing'))
