"""Request bodies of REST API v1. Types only: the allowed ranges live with the domain objects
(gains, the core's commands, the environment), which check them and name what they refuse.

Every body is strict (``STRICT``): a JSON true is no number and "yes" no boolean (lax parsing
turned ``{"auto_depth": "yes"}`` into auto-depth on and ``{"depth_m": true}`` into a 1 m
set-point), an integer is still a number; and numbers must be finite, so no NaN or infinity
reaches a range check that could let it through or an answer that cannot render it."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from gcs.identify import manoeuvre as mv

#: The configuration of every request body and mission step: unknown fields, coercions and
#: non-finite numbers are refused, each naming its field.
STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class _Body(BaseModel):
    model_config = STRICT


class ModesIn(_Body):
    auto_depth: bool | None = None
    auto_heading: bool | None = None


class GainsIn(_Body):
    """One axis's gains in SI units on errors in m, m/s, rad, rad/s; d = null means infinity."""

    b_p: float = Field(description="proportional saturation level b_p, > 0")
    d_p: float | None = Field(description="linear region of the P term, > 0 or null (infinite)")
    mu_p: float = Field(description="exponent mu_p in [0, 1]")
    b_d: float = Field(description="derivative saturation level b_d, > 0")
    d_d: float | None = Field(description="linear region of the D term, > 0 or null (infinite)")
    mu_d: float = Field(description="exponent mu_d in [0, 1]")
    k_i: float = Field(0.0, description="integral gain (0: off), >= 0")
    i_limit: float = Field(0.0, description="clamp of the integral term, >= 0")


class PresetIn(_Body):
    name: str = Field(description="paper-case1 | paper-case2")


class SetpointIn(_Body):
    depth_m: float | None = Field(None, description="target depth, m, within [0, max depth]")
    yaw_deg: float | None = Field(None, description="target heading, deg, in [-360, 360]")


class TrajectoryIn(_Body):
    depth_m: list[list[float]] | None = Field(None, description="[[t_s, depth_m], ...], t from now")
    yaw_deg: list[list[float]] | None = Field(None, description="[[t_s, yaw_deg], ...], t from now")


class DisturbanceIn(_Body):
    buoyancy_n: float = Field(0.0, description="extra upward force, N (the paper's floats)")
    damping_scale: dict[str, float] = Field(default_factory=dict,
                                            description="per-axis damping factor, e.g. {'yaw': 1.9}")
    current_mps: list[float] = Field(default_factory=lambda: [0.0, 0.0, 0.0],
                                     description="water current in NED, m/s")


class IdentificationIn(_Body):
    """The identification manoeuvre (gcs.identify.manoeuvre): ``POST /api/v1/identification``."""

    axes: list[str] = Field(default_factory=lambda: list(mv.AXES), description="heave, yaw or both")
    depth_m: float | None = Field(None, description="working depth, m (default: the present depth)")
    yaw_deg: float | None = Field(None, description="working heading, deg (default: the present heading)")
    depth_amplitude_m: float = Field(0.2, description=f"depth excursion either side, m, "
                                                      f"{list(mv.DEPTH_AMPLITUDE_RANGE_M)}")
    yaw_amplitude_deg: float = Field(30.0, description=f"heading excursion either side, deg, "
                                                       f"{list(mv.YAW_AMPLITUDE_RANGE_DEG)}")
    duration_s: float = Field(180.0, description=f"s, {list(mv.DURATION_RANGE_S)}")
    seed: int = Field(0, description="the pseudo-random moves' seed")


class GuidedIn(_Body):
    """A guided Case 2 tuning session on one axis (gcs.tuning.guided): ``POST /api/v1/tuning/guided``."""

    axis: Literal["depth", "yaw"]
    setpoint: float | None = Field(None, description="the safe set-point (m or deg); default: the present one")
    step: float | None = Field(None, description="set-point step of each experiment (m or deg)")
    d_p: float | None = Field(None, description="the linear region of the P term (m or rad)")
    d_d: float | None = Field(None, description="the linear region of the D term, > d_p")
    b_p_start: float | None = None
    b_p_max: float | None = None
    mu_d: float | None = None
    observe_s: float | None = Field(None, description="vehicle seconds watched after each step")
    threshold: float | None = Field(None, description="smallest half-amplitude counted (m or deg)")


class GuidedActionIn(_Body):
    action: Literal["accept", "undo", "abort", "finish"]
    value: float | None = Field(None, description="accept: the pilot's value for the field the step varies")


class ModelIn(_Body):
    overlay: dict = Field(description="a vehicle overlay (gcs identify --out, as JSON): "
                                      "{'overlay': {'base': ...}, 'heave': {'inertia': {'value': ...}}, ...}")
