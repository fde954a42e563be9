"""Per-axis least squares: inertia, damping, buoyancy and thruster lag from a dive's signals.

The heave and yaw rows of the model (docs/paper.md §1, §13; the body is near level, surge and
sway speeds are not measured and taken as zero, as in the controller, docs/paper.md §8):

    heave   (m - Z_w') w' + Z_w w + Z_|w|w |w| w + (B - W) cos(theta) cos(phi) = tau_z,eff
    yaw     (I_z - N_r') r' + N_r r + N_|r|r |r| r                             = tau_N,eff

``tau_eff`` is the commanded wrench (recorded after saturation, held over each period) through
a first-order thruster lag of time constant T: T tau_eff' + tau_eff = u.

Rows by modulating functions (:class:`Window`, docs/identification.md): each row is the
equation, and the lag's, multiplied by a smooth window centred on one sample and integrated, so
that every derivative falls on the window, known exactly, and every term sees the same
smoothing. The depth is the station's filter output inverted back to its readings
(:func:`gcs.identify.data.raw_depth`); the heading rate is the gyro's. A row then reads
y = X theta + T X' theta, with y the windowed command, X the windowed terms of the equation and
X' their windowed time derivatives: the lag is put on the model's side, never applied to the
noisy command (whose variance a trial lag would lower, biasing T upward).

For a given T the parameters enter linearly (``scipy.linalg.solve`` on the normal equations,
summed per block as polynomials in T); T is found on a log grid and refined by
``scipy.optimize.minimize_scalar``. The rows are strongly correlated in time (overlapping
windows, the closed loop), so textbook least-squares intervals would be far too narrow: the
95 % intervals come from a delete-one-block jackknife over :data:`FOLDS` contiguous blocks
(each refit includes T), with Student's t on FOLDS - 1 degrees of freedom, combined with a small
allowance for what the single-axis model leaves out (:data:`STRUCTURE_ALLOWANCE`). The same
folds give the held-out fit: each block's speed is predicted by the model fitted without it,
driven by the recorded command from the measured initial speed (``scipy.signal.lsim``), and
the normalised RMSE of that prediction is reported.

If the quadratic damping's interval contains zero, the data cannot tell it from zero: it is
reported as such and the axis is re-fitted without it (a negative damping would be flown on).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import Polynomial
from scipy import integrate, linalg, optimize, signal, stats

from gcs.identify.data import DiveData, IdentificationError, raw_depth
from gcs.identify.manoeuvre import SURFACE_MARGIN_M

FOLDS = 10
#: width of the modulating window per axis, s: the depth readings (2 mm of noise, 0.2 mbar steps)
#: need a wide one for the jerk the lag shows in; the gyro's heading rate a narrow one
WINDOW_S = {"heave": 3.0, "yaw": 1.0}
#: phi = (1 - (s/h)^2)^POWER: its third derivative still vanishes smoothly at the ends, so the
#: sums over samples stay accurate for the jerk column
POWER = 7
LAG_BOUNDS_S = (0.002, 1.0)
#: how far (a factor) from the full fit's lag a fit with one block left out may look (Regression.fit)
LAG_FOLD_FACTOR = 2.0
#: least usable data per axis
MIN_USABLE_S = 30.0
#: above this fraction of saturated ticks the data describe the thrusters' limits, not the vehicle
MAX_SATURATED = 0.5
#: Relative allowance for what the single-axis model leaves out (the couplings through the
#: products of inertia and the Coriolis terms, the body's small roll and pitch), combined with
#: the statistical half-width: on the simulator, where the truth is known, the noise-free
#: estimates of inertia and lag sit within 1 % of it (docs/identification.md)
STRUCTURE_ALLOWANCE = {"inertia": 0.015, "linear_damping": 0.01, "quadratic_damping": 0.0,
                       "net_buoyancy": 0.0, "time_constant": 0.015}
#: held-out prediction windows per block, s
PREDICT_S = 20.0
MANOEUVRE_HINT = ("fly the identification manoeuvre (dashboard Model tab, or POST /api/v1/identification) "
                  "for at least {s:.0f} s")

#: per axis: (parameter names in regressor order, their units)
AXIS_PARAMETERS = {
    "heave": ("inertia", "linear_damping", "quadratic_damping", "net_buoyancy"),
    "yaw": ("inertia", "linear_damping", "quadratic_damping"),
}
MODE = {"heave": "auto_depth", "yaw": "auto_heading"}
HINTS = {
    "inertia": "needs quicker changes of speed: a larger amplitude or a longer manoeuvre",
    "linear_damping": "needs sustained speed: a larger amplitude",
    "quadratic_damping": "needs a range of speeds including fast ones: a larger amplitude",
    "net_buoyancy": "needs time at depth with auto-depth on",
    "time_constant": "needs quick changes of thrust (the manoeuvre's multi-sine)",
}


@dataclass
class AxisSignals:
    """The regression of one axis. Row k is the equation of motion, and the lag's
    T tau_eff' + tau_eff = u, integrated against the window phi centred on sample k:

        y = X theta + T X' theta

    with y the windowed command, X the windowed terms of the equation and X' their windowed
    time derivatives (phi's next derivative: int phi x' = -int phi' x)."""

    axis: str
    t: np.ndarray
    runs: list[slice]  # gap-free stretches the rows were taken from (indices into t)
    u: np.ndarray  # commanded force after saturation (every sample)
    y: np.ndarray  # windowed command of each row
    X: np.ndarray  # windowed terms of each row, in ``names`` order
    Xd: np.ndarray  # their windowed time derivatives
    rows: np.ndarray  # the sample each row is centred on
    speed: np.ndarray  # windowed body speed at every sample (NaN near the ends of the runs)
    gravity: np.ndarray  # cos(theta) cos(phi) at every sample (heave; ones for yaw)
    names: tuple[str, ...]
    saturated_fraction: float
    usable_s: float


def _runs(t: np.ndarray, dt: float) -> list[slice]:
    """Gap-free stretches (consecutive ticks no further apart than 1.5 periods)."""
    cut = np.flatnonzero(np.diff(t) > 1.5 * dt) + 1
    bounds = np.concatenate([[0], cut, [len(t)]])
    return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]


class Window:
    """The modulating function phi(s) = (1 - (s/h)^2)^4 on |s| <= h, scaled to unit integral,
    sampled every dt for point signals (phi and its first three derivatives) and integrated
    over each control period for the zero-order-held command. phi and its first three
    derivatives vanish at +-h, so integration by parts leaves no boundary terms."""

    def __init__(self, dt: float, half_width_s: float):
        n = max(2, int(round(half_width_s / dt)))
        self.n = n
        h = (n + 1) * dt
        P = Polynomial([1.0, 0.0, -1.0 / h**2]) ** POWER
        P = P / (P.integ()(h) - P.integ()(-h))
        s = np.arange(-n, n + 1) * dt
        self.point = [P.deriv(k)(s) * dt if k else P(s) * dt for k in range(4)]
        edges = np.arange(-n - 1, n + 2) * dt
        I = P.integ()(edges)
        self.zoh = np.diff(I)  # int of phi over [j dt, (j + 1) dt], j = -n-1 .. n

    def point_rows(self, x: np.ndarray, k: int) -> np.ndarray:
        """int phi^(k) x over every window that fits, centred on samples n .. len - n - 1."""
        return signal.correlate(x, self.point[k], mode="valid", method="direct")

    def zoh_rows(self, u: np.ndarray) -> np.ndarray:
        """int phi u for u held over each period, centred on samples n + 1 .. len - n - 1."""
        return signal.correlate(u, self.zoh, mode="valid", method="direct")


def axis_signals(d: DiveData, axis: str, window_s: float | None = None,
                 coupling: tuple[float, float] | None = None) -> AxisSignals:
    t = d["t"]
    dt = d.period_s
    armed = d["armed"]
    if not armed.any():
        raise IdentificationError(f"{d.path.name}: the vehicle was never armed; "
                                  + MANOEUVRE_HINT.format(s=2 * MIN_USABLE_S))
    w = Window(dt, (window_s or WINDOW_S[axis]) / 2.0)
    n_ = w.n
    mode = MODE[axis]
    cc = np.cos(d["roll"]) * np.cos(d["pitch"])
    if axis == "heave":
        z, _ = raw_depth(t, d["depth_m"], d["depth_rate_mps"])
        u = d["tau_heave_n"]
    else:
        z = d["yaw_rate"]
        u = d["tau_yaw_nm"]
    n = len(t)
    ncol = 4 if axis == "heave" else 3
    X = np.full((n, ncol), np.nan)
    Xd = np.full((n, ncol), np.nan)
    y = np.full(n, np.nan)
    speed = np.full(n, np.nan)
    keep = np.zeros(n, bool)
    runs = []
    usable = armed & np.isfinite(z) & np.isfinite(u) & np.isfinite(cc)
    for r in _runs(t, dt):
        ok = np.concatenate([[0], usable[r].astype(np.int8), [0]])
        edges = np.flatnonzero(np.diff(ok))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            sub = np.arange(r.start + a, r.start + b)
            if len(sub) < 4 * n_ + 4:
                continue
            runs.append(slice(sub[0], sub[-1] + 1))
            zz, c = z[sub], cc[sub]
            P = [w.point_rows(zz, k)[1:] for k in range(4)]  # centres n+1 .. len-n-1
            centre = sub[n_ + 1: len(sub) - n_]
            cm = c[n_ + 1: len(sub) - n_]
            if axis == "heave":
                v_pt = signal.savgol_filter(zz, 2 * n_ + 1, 3, deriv=1, delta=dt) / c
                acc, vel, jerk = P[2] / cm, -P[1] / cm, -P[3] / cm
            else:
                v_pt = zz
                acc, vel, jerk = -P[1], P[0], P[2]
            q = np.abs(v_pt) * v_pt
            cols = [acc, vel, w.point_rows(q, 0)[1:]]
            dcols = [jerk, acc, -w.point_rows(q, 1)[1:]]
            if axis == "heave":
                cols.append(w.point_rows(c, 0)[1:])
                dcols.append(-w.point_rows(c, 1)[1:])
            X[centre] = np.column_stack(cols)
            Xd[centre] = np.column_stack(dcols)
            y[centre] = w.zoh_rows(u[sub])
            if coupling is not None:
                # the products of inertia couple the roll and pitch accelerations into yaw:
                # known from the vehicle file (rigid body), so moved to the known side
                y[centre] -= coupling[0] * w.point_rows(d["roll"][sub], 2)[1:] \
                    + coupling[1] * w.point_rows(d["pitch"][sub], 2)[1:]
            speed[centre] = vel
            keep[centre] = True
    candidates = keep.copy()
    keep &= d[mode]
    if axis == "heave":
        keep &= d["depth_m"] > SURFACE_MARGIN_M
    if not (candidates & d[mode]).any():
        raise IdentificationError(
            f"{d.path.name}: no {axis} data with {mode.replace('_', '-')} on: identification needs the loop "
            f"closed on that axis (its reference known, its thrust commanded by the controller); "
            + MANOEUVRE_HINT.format(s=2 * MIN_USABLE_S))
    sat = float(d["saturated"][candidates & d[mode]].mean())
    if sat > MAX_SATURATED:
        raise IdentificationError(
            f"{d.path.name}: the thrusters were saturated {100 * sat:.0f} % of the usable {axis} time: the "
            f"estimate would describe their limits, not the vehicle; fly the identification manoeuvre with a "
            f"smaller amplitude, or slower moves")
    usable_s = keep.sum() * dt
    if usable_s < MIN_USABLE_S:
        where = " below the surface margin" if axis == "heave" else ""
        raise IdentificationError(
            f"{d.path.name}: the dive is too short for {axis}: {usable_s:.1f} s of usable data "
            f"({mode.replace('_', '-')} on, armed{where}), at least {MIN_USABLE_S:.0f} s needed; "
            + MANOEUVRE_HINT.format(s=2 * MIN_USABLE_S))
    rows = np.flatnonzero(keep)
    return AxisSignals(axis, t, runs, u, y[rows], X[rows], Xd[rows], rows, speed,
                       cc if axis == "heave" else np.ones(n), AXIS_PARAMETERS[axis], sat, usable_s)


@dataclass
class Fit:
    theta: np.ndarray  # parameters in AxisSignals.names order (of the columns used)
    T: float
    sse: float


class Regression:
    """Block sums of one axis's normal equations in T: with X(T) = X + T X', every product
    is a polynomial in T of known coefficients, so a fit with any block left out, at any T,
    costs a few small matrix operations."""

    def __init__(self, s: AxisSignals, cols: list[int], folds: int):
        self.s = s
        self.cols = cols
        self.dt = float(np.median(np.diff(s.t)))
        X, Xd, y = s.X[:, cols], s.Xd[:, cols], s.y
        self.X, self.Xd = X, Xd
        self.blocks = np.array_split(np.arange(len(y)), folds)
        self.sums = tuple(np.array([f(b) for b in self.blocks]) for f in (
            lambda b: X[b].T @ X[b], lambda b: X[b].T @ Xd[b] + Xd[b].T @ X[b], lambda b: Xd[b].T @ Xd[b],
            lambda b: X[b].T @ y[b], lambda b: Xd[b].T @ y[b], lambda b: y[b] @ y[b]))
        self.totals = tuple(a.sum(0) for a in self.sums)

    def solve(self, T: float, leave_out: int | None = None) -> Fit:
        if leave_out is None:
            XX, XXd, XdXd, Xy, Xdy, yy = self.totals
        else:
            XX, XXd, XdXd, Xy, Xdy, yy = (t - a[leave_out] for t, a in zip(self.totals, self.sums, strict=True))
        A = XX + T * XXd + T * T * XdXd
        b = Xy + T * Xdy
        theta = linalg.solve(A, b, assume_a="pos")
        return Fit(theta, T, float(yy - 2.0 * theta @ b + theta @ A @ theta))

    def vehicle_time_constant(self, f: Fit) -> float:
        """The axis's own time constant, inertia over linear damping (s)."""
        names = [self.s.names[c] for c in self.cols]
        d = f.theta[names.index("linear_damping")]
        return math.inf if d <= 0.0 else max(0.0, f.theta[names.index("inertia")]) / d

    def _refine(self, a: float, b: float, leave_out: int | None) -> Fit:
        res = optimize.minimize_scalar(lambda lt: self.solve(math.exp(lt), leave_out).sse,
                                       bounds=(math.log(a), math.log(b)), method="bounded",
                                       options={"xatol": 1e-5})
        return self.solve(math.exp(res.x), leave_out)

    def fit(self, leave_out: int | None = None, near: Fit | None = None) -> Fit:
        """The least-squares fit, lag included (docs/identification.md, "Estimation").

        The residual is smooth in log T. A thruster lag in series with the axis's own first-order
        response (time constant inertia over damping) gives the same command-to-speed response
        with the two time constants swapped, so the residual has a second basin, where the lag
        is M/D and the inertia T D, often within a few per cent of the first. The thruster is
        the faster of the two: of the grid's basins, the lowest one whose lag is below the
        vehicle's time constant is taken.

        ``near`` (the full fit) searches only between half and twice its lag, and never past the
        midpoint (in log) between it and its swapped partner (lag M/D of that fit): a fit with one block left out
        is a small change of the full fit and must stay in its basin, or the spread of such fits
        would measure the jump between basins instead of the estimate's uncertainty. It is also
        what makes the ten of them cheap: no grid each."""
        lo, hi = LAG_BOUNDS_S
        if near is not None:
            T, tau = near.T, self.vehicle_time_constant(near)
            mid = math.sqrt(T * tau)  # never past it, on whichever side the partner (lag tau) is
            return self._refine(max(lo, T / LAG_FOLD_FACTOR, mid if tau < T else lo),
                                min(hi, T * LAG_FOLD_FACTOR, mid if tau > T else hi), leave_out)
        grid = np.geomspace(lo, hi, 41)
        sse = np.array([self.solve(T, leave_out).sse for T in grid])
        basins = [k for k in range(len(grid))
                  if (k == 0 or sse[k] <= sse[k - 1]) and (k == len(grid) - 1 or sse[k] <= sse[k + 1])]
        fits = [self._refine(grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)], leave_out) for k in basins]
        physical = [f for f in fits if f.T < self.vehicle_time_constant(f)]
        return min(physical or fits, key=lambda f: f.sse)

    def residual(self, f: Fit) -> np.ndarray:
        return self.s.y - (self.X + f.T * self.Xd) @ f.theta


@dataclass
class AxisResult:
    axis: str
    names: tuple[str, ...]
    values: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    dropped: dict[str, dict] = field(default_factory=dict)  # parameters found not significant
    condition_number: float = math.nan
    nrmse: float = math.nan
    samples: int = 0
    usable_s: float = 0.0
    saturated_fraction: float = 0.0
    prediction: dict = field(default_factory=dict)  # t, measured, predicted (held-out windows)
    residual: dict = field(default_factory=dict)  # t, residual force of the full fit


def _jackknife(reg: Regression, full: Fit, folds: int) -> tuple[np.ndarray, list[Fit]]:
    fits = [reg.fit(leave_out=k, near=full) for k in range(folds)]
    P = np.array([np.concatenate([f.theta, [f.T]]) for f in fits])
    var = (folds - 1) / folds * ((P - P.mean(0)) ** 2).sum(0)
    return np.sqrt(var), fits


def _simulate(s: AxisSignals, theta: dict, T: float, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Predicted body speed over the samples ``rows`` (contiguous), driven by the recorded
    command through the lag, from the measured speed at the first one (the lag's force starts
    where the model says the vehicle's motion needs it). With no quadratic damping the model is
    linear and ``scipy.signal.lsim`` simulates it exactly for the zero-order-held command;
    otherwise ``scipy.integrate.solve_ivp`` (LSODA)."""
    t = s.t[rows]
    u, g = s.u[rows], s.gravity[rows]
    M = theta["inertia"]
    D, Dq, fb = theta["linear_damping"], theta.get("quadratic_damping", 0.0), theta.get("net_buoyancy", 0.0)
    v0 = s.speed[rows[0]]
    x0 = [D * v0 + fb * g[0], v0]  # a steady start: the thrust that holds the measured speed
    if Dq == 0.0:
        sys = signal.StateSpace([[-1.0 / T, 0.0], [1.0 / M, -D / M]], [[1.0 / T, 0.0], [0.0, -fb / M]],
                                [[0.0, 1.0]], [[0.0, 0.0]])
        _, pred, _ = signal.lsim(sys, np.column_stack([u, g]), t - t[0], X0=x0, interp=False)
        return t, s.speed[rows], np.asarray(pred)

    def rhs(tt, x):
        i = min(max(int(np.searchsorted(t, tt, side="right")) - 1, 0), len(t) - 1)
        return [(u[i] - x[0]) / T, (x[0] - D * x[1] - Dq * abs(x[1]) * x[1] - fb * g[i]) / M]

    # LSODA: a light, strongly damped axis (small M/D) is stiff at the control period
    sol = integrate.solve_ivp(rhs, (t[0], t[-1]), x0, t_eval=t, method="LSODA", rtol=1e-5, atol=1e-8)
    return t, s.speed[rows], sol.y[1]


def _heldout(s: AxisSignals, reg: Regression, fits: list[Fit], cols: list[int]) -> tuple[float, dict]:
    names = [s.names[c] for c in cols]
    dt = reg.dt
    n_pred = int(PREDICT_S / dt)
    err2 = var = 0.0
    count = 0
    pts = {"t": [], "measured": [], "predicted": []}
    for k, b in enumerate(reg.blocks):
        rows = s.rows[b]
        # the first contiguous stretch of the block, at most PREDICT_S long
        breaks = np.flatnonzero(np.diff(rows) != 1)
        stop = breaks[0] + 1 if len(breaks) else len(rows)
        rows = rows[: min(stop, n_pred)]
        if len(rows) < 10:
            continue
        th = dict(zip(names, fits[k].theta, strict=True))
        t, meas, pred = _simulate(s, th, fits[k].T, rows)
        err2 += float(((meas - pred) ** 2).sum())
        var += float(((meas - meas.mean()) ** 2).sum())
        count += len(rows)
        pts["t"] += t.tolist()
        pts["measured"] += meas.tolist()
        pts["predicted"] += pred.tolist()
    nrmse = math.sqrt(err2 / var) if var > 0 else math.nan
    return nrmse, pts


def identify_axis(d: DiveData, axis: str, folds: int = FOLDS,
                  coupling: tuple[float, float] | None = None) -> AxisResult:
    """Estimate one axis; IdentificationError when the dive cannot tell (see axis_signals)."""
    s = axis_signals(d, axis, coupling=coupling if axis == "yaw" else None)
    cols = list(range(len(s.names)))
    dropped = {}
    tq = stats.t.ppf(0.975, folds - 1)
    q = "quadratic_damping"
    while True:
        reg = Regression(s, cols, folds)
        full = reg.fit()
        sd, fits = _jackknife(reg, full, folds)
        names = [*(s.names[c] for c in cols), "time_constant"]
        est = np.concatenate([full.theta, [full.T]])
        half = {n: math.hypot(tq * w, STRUCTURE_ALLOWANCE.get(n, 0.0) * abs(e))
                for n, e, w in zip(names, est, sd, strict=True)}
        ci = {n: (float(e - half[n]), float(e + half[n])) for n, e in zip(names, est, strict=True)}
        if q in names and (ci[q][0] <= 0.0 or est[names.index(q)] < 0.0):
            dropped[q] = {"value": float(est[names.index(q)]), "ci95": list(ci[q]),
                          "why": "not distinguishable from zero" if ci[q][0] <= 0.0 <= ci[q][1]
                          else "negative (not physical)"}
            cols = [c for c in cols if s.names[c] != q]
            continue
        break
    # sensitivity of the prediction to each parameter (T included), columns scaled to unit
    # length: a large condition number means some combination is barely seen in the data
    J = np.column_stack([reg.X + full.T * reg.Xd, reg.Xd @ full.theta])
    cond = float(np.linalg.cond(J / np.linalg.norm(J, axis=0)))
    values = {n: float(v) for n, v in zip(names, est, strict=True)}
    if q in dropped:
        values[q] = 0.0
        ci[q] = tuple(dropped[q]["ci95"])
    nrmse, pts = _heldout(s, reg, fits, cols)
    resid = reg.residual(full)
    step = max(1, len(resid) // 4000)
    return AxisResult(
        axis=axis, names=(*AXIS_PARAMETERS[axis], "time_constant"), values=values, ci95=ci, dropped=dropped,
        condition_number=cond, nrmse=nrmse, samples=len(s.rows), usable_s=s.usable_s,
        saturated_fraction=s.saturated_fraction, prediction=pts,
        residual={"t": s.t[s.rows][::step].tolist(), "residual": resid[::step].tolist()})
