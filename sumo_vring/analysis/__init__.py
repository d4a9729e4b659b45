"""Offline stability analysis of vehicle chains, rings and virtual rings (paper Secs. 4-5, Appendix).

Pure numpy/scipy; importing this package imports neither libsumo nor matplotlib.
"""

from sumo_vring.analysis.chain import Chain, chain_dde, chain_from_laws
from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.linearise import LinearLink, human_link, link_from_gains, linearise
from sumo_vring.analysis.params import ChainParams
from sumo_vring.analysis.transfer import (amplification, chain_parts, chain_tf, gamma, head_to_tail, link_tf,
                                          t_acc, t_atc, t_h)

__all__ = ["AnalysisError", "Chain", "ChainParams", "LinearLink", "amplification", "chain_dde",
           "chain_from_laws", "chain_parts", "chain_tf", "gamma", "head_to_tail", "human_link", "link_from_gains",
           "link_tf", "linearise", "t_acc", "t_atc", "t_h"]
