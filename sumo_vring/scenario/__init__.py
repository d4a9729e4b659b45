"""Scenarios: frozen dataclasses (:mod:`.parts`, :mod:`.model`), TOML loading and ``--set`` overrides
(:mod:`.load`), validation (:mod:`.validate`) and the shipped presets.

A scenario file (TOML) lists the vehicles from the lead backwards::

    name = "fig5-atc"
    duration = 60.0        # s
    step = 0.01            # s
    v_star = 20.0          # equilibrium speed, m/s
    n_behind = 10          # optional: resize the chain between the CAV and its connected vehicle

    [network]
    kind = "straight"      # or "ring"
    length = 6000.0        # straight: road length, m;  ring: circumference = number | "auto"

    [lead]                 # prescribed acceleration of the lead vehicle (no delay, no saturation)
    accel = [[0.0, -1.0], [10.0, 0.5], [30.0, 0.0]]   # [t_start s, a m/s^2] pieces
    sine_amplitude = 0.0   # optional speed sinusoid on top, m/s
    sine_omega = 0.0       # its angular frequency, rad/s

    [human]                # defaults for every HV/CHV entry
    law = "ovm"
    tau = 0.8

    [automated]            # defaults for every AV/CAV entry
    law = "acc"

    [[vehicles]]
    id = "lead"
    role = "lead"
    [[vehicles]]
    id = "cav"
    role = "CAV"
    law = "atc"
    connected = ["chv"]
    [[vehicles]]
    id = "hv"              # with ``count`` the ids are hv1, hv2, ...
    role = "HV"
    count = 9
    [[vehicles]]
    id = "chv"
    role = "CHV"

Each vehicle entry takes its law's parameters (e.g. alpha, beta, beta_b, sigma or tau), the range-policy
parameters (h_st, h_go, v_max, shape) and the vehicle parameters (length, a_min, a_max). Unknown keys,
values out of range and inconsistent references are :class:`ScenarioError` with a one-line message.
"""

from sumo_vring.core.errors import ScenarioError
from sumo_vring.scenario.load import apply_override, load_scenario, parse_value, preset_names, read_raw, set_path
from sumo_vring.scenario.model import Scenario
from sumo_vring.scenario.parts import (AUTO, AUTOMATED_ROLES, HUMAN_ROLES, LANE_SPEED_MAX, PRESET_PACKAGE,
                                       RING_LENGTH_MAX, ROLES, TABLE_KEYS, TOP_KEYS, Body, LeadProfile, Network,
                                       Perturbation, Role, VehicleSpec)

__all__ = ["ScenarioError", "Scenario", "VehicleSpec", "Body", "LeadProfile", "Network", "Perturbation", "Role",
           "load_scenario", "read_raw", "parse_value", "apply_override", "set_path", "preset_names", "ROLES",
           "HUMAN_ROLES", "AUTOMATED_ROLES", "AUTO", "PRESET_PACKAGE", "TOP_KEYS", "TABLE_KEYS",
           "LANE_SPEED_MAX", "RING_LENGTH_MAX"]
