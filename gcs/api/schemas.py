"""Request bodies of REST API v1. Types only: the allowed ranges live with the domain objects
(gains, the core's commands, the environment), which check them and name what they refuse."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class _Body(BaseModel):
    model_config = ConfigDict(extra="forbid")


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
