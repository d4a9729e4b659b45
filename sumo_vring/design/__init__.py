"""The CAV's design from the analysis, for a scenario (issue 16 section 3): ``python -m sumo_vring.design
SCENARIO`` linearises the scenario's human drivers (the ``[[types]]`` laws, or an ``identify`` fit) at the
speeds the scenario runs at and chooses the CAV's range policy, gains and connected vehicle with the largest
string-stability margin of the mixed traffic that removes no capacity; it prints its objective, the margin and
the predicted head-to-tail gain per speed, and writes the CAV's ``[[types]]`` table (docs/design.md).

Modules: ``model`` (the humans, the speeds, the CAV share), ``search`` (the objective, the design space and the
search), ``cli`` (the command).
"""

from sumo_vring.design.model import Human, followers, humans
from sumo_vring.design.search import Candidate, Design, SpeedResult, capacity_slack, design, evaluate

__all__ = ["Human", "Candidate", "Design", "SpeedResult", "capacity_slack", "design", "evaluate", "followers",
           "humans"]
