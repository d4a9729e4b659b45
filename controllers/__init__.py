"""Pure longitudinal control laws of the paper and the field experiments (no SUMO, no matplotlib).

Every law is a frozen dataclass following :class:`controllers.base.Law`, declared once in
:mod:`controllers.registry`; importing the package imports every module in it, so each law registers
itself. ``LAWS`` maps the names used in scenario files to the classes.
"""

from controllers import registry
from controllers.base import Law, StatefulLaw, speed_feedback
from controllers.cruise import ACC, CC, CCC
from controllers.human import OVM
from controllers.idm import IDM
from controllers.policies import AV_POLICY, HUMAN_POLICY, RangePolicy, speed_policy
from controllers.traffic import ATC, CTC, TC

LAWS: dict[str, type] = {name: law.cls for name, law in registry.laws().items()}

__all__ = ["LAWS", "Law", "StatefulLaw", "RangePolicy", "speed_policy", "speed_feedback", "HUMAN_POLICY",
           "AV_POLICY", "OVM", "IDM", "CC", "ACC", "CCC", "TC", "ATC", "CTC", "registry"]
