"""Offline stability analysis of vehicle chains, rings and virtual rings (paper Secs. 4-5, Appendix).

One door: :func:`law_chain` (a registered law as the ego among human drivers) gives the system,
:func:`analyse` (a point), :func:`curves` (its roots and |G|) and :func:`classify` (a chart) analyse it;
:func:`scenario_chain` is the same for a scenario's own vehicles. Pure numpy/scipy; importing this package
imports neither libsumo nor matplotlib.
"""

from sumo_vring.analysis.chain import LinearChain, chain_dde, chain_from_laws
from sumo_vring.analysis.charts import ChartGrid, classify, grid_values
from sumo_vring.analysis.closed_forms import (chain_parts, gamma, head_to_tail, human_link, link_from_gains, t_acc,
                                              t_atc, t_h)
from sumo_vring.analysis.ego_chain import EgoChain
from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.laws import PAPER_CHART, law_chain, paper_chart, parameters, symbols
from sumo_vring.analysis.linearise import LinearLink, linearise, unchecked
from sumo_vring.analysis.scenario_link import scenario_chain, scenario_ego_chain
from sumo_vring.analysis.stability import PointCurves, PointResult, analyse, analyse_chain, curves
from sumo_vring.analysis.transfer import amplification, chain_tf, link_tf, predecessor_tfs

__all__ = ["AnalysisError", "ChartGrid", "EgoChain", "LinearChain", "LinearLink", "PAPER_CHART", "PointCurves",
           "PointResult", "amplification", "analyse", "analyse_chain", "chain_dde", "chain_from_laws",
           "chain_parts", "chain_tf", "classify", "curves", "gamma", "grid_values", "head_to_tail", "human_link",
           "law_chain", "link_from_gains", "link_tf", "linearise", "paper_chart", "parameters",
           "predecessor_tfs", "scenario_chain", "scenario_ego_chain", "symbols", "t_acc", "t_atc", "t_h",
           "unchecked"]
