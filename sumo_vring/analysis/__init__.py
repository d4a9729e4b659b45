"""Offline stability analysis of vehicle chains, rings and virtual rings (paper Secs. 4-5, Appendix).

Pure numpy/scipy; importing this package imports neither libsumo nor matplotlib.
"""

from sumo_vring.analysis.chain import LinearChain, chain_dde, chain_from_laws
from sumo_vring.analysis.closed_forms import (chain_parts, gamma, head_to_tail, human_link, link_from_gains, t_acc,
                                              t_atc, t_h)
from sumo_vring.analysis.ego_chain import EgoChain
from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.linearise import LinearLink, linearise, unchecked
from sumo_vring.analysis.params import ChainParams
from sumo_vring.analysis.transfer import amplification, chain_tf, link_tf, predecessor_tfs

__all__ = ["AnalysisError", "EgoChain", "LinearChain", "ChainParams", "LinearLink", "amplification", "chain_dde",
           "chain_from_laws", "chain_parts", "chain_tf", "gamma", "head_to_tail", "human_link", "link_from_gains",
           "link_tf", "linearise", "predecessor_tfs", "t_acc", "t_atc", "t_h", "unchecked"]
