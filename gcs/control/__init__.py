"""The paper's controllers: saturation term, gains, NLPD/NLPD+ laws, allocation, references."""

from gcs.control.allocation import Allocation, Allocator
from gcs.control.gains import PAPER_CASE1, PAPER_CASE2, PRESETS, AxisGains, GainError, GainSet
from gcs.control.laws import feedback, nlpd, nlpd_plus, tracking_error
from gcs.control.reference import MinJerkTrajectory, RefSample, Setpoint
from gcs.control.saturation import kd_gain, kp_gain, nl_gain, nl_potential, nl_term

__all__ = [
    "Allocation",
    "Allocator",
    "AxisGains",
    "GainError",
    "GainSet",
    "MinJerkTrajectory",
    "PAPER_CASE1",
    "PAPER_CASE2",
    "PRESETS",
    "RefSample",
    "Setpoint",
    "feedback",
    "kd_gain",
    "kp_gain",
    "nl_gain",
    "nl_potential",
    "nl_term",
    "nlpd",
    "nlpd_plus",
    "tracking_error",
]
