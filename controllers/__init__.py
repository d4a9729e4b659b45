"""Pure longitudinal control laws of the paper (no SUMO, no matplotlib).

Every law is a frozen dataclass following :class:`controllers.base.Law`; ``LAWS`` maps the names used in
scenario files to the classes.
"""

from controllers.base import Law, speed_feedback
from controllers.cruise import ACC, CC, CCC
from controllers.human import OVM
from controllers.idm import IDM
from controllers.policies import AV_POLICY, HUMAN_POLICY, RangePolicy, speed_policy
from controllers.traffic import ATC, CTC, TC

LAWS: dict[str, type] = {"ovm": OVM, "idm": IDM, "cc": CC, "acc": ACC, "ccc": CCC, "tc": TC, "atc": ATC, "ctc": CTC}

__all__ = ["LAWS", "Law", "RangePolicy", "speed_policy", "speed_feedback", "HUMAN_POLICY", "AV_POLICY",
           "OVM", "IDM", "CC", "ACC", "CCC", "TC", "ATC", "CTC"]
