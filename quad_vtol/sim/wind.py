"""Wind as an air velocity: fields w(t), world frame (z up), m/s.

Each field is a small frozen dataclass of numbers with an elementwise ``__call__(t) -> (wx,
wy, wz)``, like the force disturbances of :mod:`quad_vtol.sim.disturbances`: its fields are
floats (or arrays) for one run, or arrays with the member axis LAST for a batch, stacked
field by field (:func:`quad_vtol.control.stacking.stack_fields`). The force the air makes is
:func:`quad_vtol.sim.aero.aero_force` of the air-relative velocity ``w(t) - v``.

- :class:`SteadyWind`: a constant air velocity.
- :class:`OneMinusCosine`: MIL-F-8785C's discrete gust, ``v = V_m / 2 (1 - cos(pi x / d_m))``
  for ``0 <= x <= 2 d_m`` (x: distance into the gust, crossed at airspeed V), else 0.
- :class:`Dryden`: MIL-F-8785C / MIL-HDBK-1797 low-altitude turbulence on a mean wind: the
  forming filters H_u (first order), H_v, H_w (second order) driven by seeded white noise,
  discretised exactly at the physics step and precomputed for the whole run, so that ``w(t)``
  is a lookup at step ``round(t / h)``.
- :class:`CsvWind`: a measured series (t, wx, wy, wz), interpolated linearly.

:func:`make_wind` builds the field of a scenario's ``[disturbance.wind]`` table (None for the
force kinds, which :func:`quad_vtol.sim.disturbances.make_disturbances` builds).
"""

from __future__ import annotations

import math
import os
import stat
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quad_vtol.control.elementwise import Value, ops
from quad_vtol.control.signals import Axes
from quad_vtol.errors import ScenarioError
from quad_vtol.scenario.params import MAX_MAGNITUDE, WindParams

#: One foot, m, and one knot, m/s (MIL-F-8785C gives h in ft and W20 in kt).
FOOT = 0.3048
KNOT = 1852.0 / 3600.0

#: W20, the wind speed at 20 ft that sets the low-altitude intensities, m/s (MIL-F-8785C,
#: fig. 11: light 15 kt, moderate 30 kt, severe 45 kt).
W20 = {"light": 15.0 * KNOT, "moderate": 30.0 * KNOT, "severe": 45.0 * KNOT}

#: Heights of the low-altitude model, m: it holds for h < 1000 ft; below 10 ft its length
#: scales shrink to nothing (L_w = h), so h is floored there (as MATLAB's Dryden blocks do).
MIN_ALTITUDE = 10.0 * FOOT
MAX_ALTITUDE = 1000.0 * FOOT

#: Least airspeed V of the forming filters, m/s. Taylor's hypothesis turns the spatial
#: spectra into time spectra at V; a vehicle hovering in calm air would have V = 0 and
#: frozen turbulence. At 1 m/s the longest correlation time is L_u / V ~ 23 s at 10 ft.
MIN_AIRSPEED = 1.0

#: The airspeed of a one_minus_cosine gust when the scenario gives none, m/s (assumption).
DEFAULT_GUST_AIRSPEED = 5.0

#: Stream key mixed with the run's seed (``default_rng([seed, WIND_STREAM])``), so the wind's
#: noise is independent of every other draw made from the same ``sim.seed`` (ASCII 'WIND').
WIND_STREAM = 0x57494E44

#: Largest CSV wind file read, bytes (64 MiB: a million rows).
MAX_CSV_BYTES = 64 << 20


# ----------------------------------------------------------------------------- steady
@dataclass(frozen=True)
class SteadyWind:
    """A constant air velocity.

    Args:
        velocity: (wx, wy, wz), m/s, world frame.
    """

    velocity: Axes

    def __call__(self, t: float) -> Axes:
        """The air velocity (m/s, world) at time t (s)."""
        return self.velocity


# ----------------------------------------------------------------------------- 1 - cosine
@dataclass(frozen=True)
class OneMinusCosine:
    """The "1 - cosine" discrete gust with MIL-F-8785C's parameters, one per start time
    (overlapping gusts add): ``w = direction * V_m / 2 (1 - cos(pi s))`` for ``0 <= s <= 2``,
    else 0, where ``s = (t - start) / rise_time = x / d_m`` (REFERENCES.md: the full wave,
    rising over d_m and falling back over the next d_m). The standard's gust, as MATLAB's
    Discrete Wind Gust Model implements it, instead holds V_m after x = d_m.

    Args:
        amplitude: V_m, the peak air speed, m/s.
        rise_time: time from the gust's start to its peak, s: d_m / V for a gust of length
            d_m (m, start to peak) met at airspeed V (:meth:`from_length`); the whole gust
            lasts twice that.
        times: start times, s.
        direction: unit vector (world) the air moves toward.
    """

    amplitude: Value
    rise_time: Value
    times: tuple[Value, ...]
    direction: Axes

    @classmethod
    def from_length(cls, amplitude: float, length: float, airspeed: float,
                    times: tuple[float, ...], direction: Axes) -> OneMinusCosine:
        """The gust of MIL-F-8785C's parameters: length d_m (m, start to peak) crossed at
        airspeed V (m/s), so x = V (t - start)."""
        return cls(amplitude, length / airspeed, tuple(times), direction)

    def __call__(self, t: float) -> Axes:
        """The air velocity (m/s, world) at time t (s)."""
        speed: Value = 0.0
        for start in self.times:
            s = (t - start) / self.rise_time
            inside = (s >= 0.0) & (s <= 2.0)
            xp = ops(s)
            gust = 0.5 * self.amplitude * (1.0 - xp.cos(math.pi * s))
            speed = speed + xp.where(inside, gust, 0.0)
        dx, dy, dz = self.direction
        return speed * dx, speed * dy, speed * dz


# ----------------------------------------------------------------------------- Dryden
def low_altitude_turbulence(altitude: float, intensity: str
                            ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """MIL-F-8785C's low-altitude intensities and length scales (h < 1000 ft).

    In ft: ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2``; ``sigma_w = 0.1 W20``,
    ``sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4``.

    Args:
        altitude: h, height above the ground, m; floored at :data:`MIN_ALTITUDE` (10 ft).
        intensity: "light", "moderate" or "severe" (W20 = 15, 30, 45 kt: :data:`W20`).

    Returns:
        ((sigma_u, sigma_v, sigma_w) in m/s, (L_u, L_v, L_w) in m), u along the mean wind,
        v across it, w vertical.
    """
    if not altitude < MAX_ALTITUDE:
        raise ValueError(f"the low-altitude model holds below {MAX_ALTITUDE} m (1000 ft), "
                         f"found {altitude}")
    h = max(altitude, MIN_ALTITUDE) / FOOT                          # ft
    base = 0.177 + 0.000823 * h
    sigma_w = 0.1 * W20[intensity]                                   # m/s
    sigma_u = sigma_w / math.pow(base, 0.4)
    length_u = h / math.pow(base, 1.2) * FOOT                        # m
    return (sigma_u, sigma_u, sigma_w), (length_u, length_u, h * FOOT)


def _gamma_p(order: int, x: float) -> float:
    """``1 - e^-x sum_{k <= order} x^k / k!`` (the regularised incomplete gamma P(order+1, x)),
    accurate also for x << 1, where it is ~x^(order+1) / (order+1)! (a series, no
    cancellation)."""
    if x < 1.0:
        term = math.pow(x, order + 1) / math.factorial(order + 1)
        total, k = 0.0, order + 1
        while term > 1e-17 * total:
            total += term
            k += 1
            term *= x / k
        return math.exp(-x) * (total + term)
    head = sum(math.pow(x, k) / math.factorial(k) for k in range(order + 1))
    return 1.0 - math.exp(-x) * head


@dataclass(frozen=True)
class FormingFilterStep:
    """One exact step h of the normalised forming filters' state, for a pole at -a.

    The state z = (z1, z2): ``z1' = -a z1 + sqrt(2 a) n``, ``z2' = -a z2 + a z1`` with n
    white noise of unit intensity (E[n(t) n(s)] = delta(t - s)). Stationary: var z1 = 1,
    cov = 1/2, var z2 = 1/2. Then H_u's output is ``sigma_u z1`` and H_v's (and H_w's)
    ``sigma / sqrt(2) (sqrt(3) z1 + (1 - sqrt(3)) z2)``, both with variance sigma^2 and
    MIL-F-8785C's spectra (a = V / L).

    Step: ``z1[k+1] = phi z1[k] + e1``, ``z2[k+1] = phi z2[k] + coupling z1[k] + e2``, where
    (e1, e2) ~ N(0, Q), ``Q = 2 a int_0^h e^(-2 a s) [[1, a s], [a s, (a s)^2]] ds``: the exact
    discretisation (e^(A h) and the integrated noise), right for any h. (Euler with white
    noise of per-sample variance q / h gives the same Q to first order in a h.)

    Args:
        phi: e^(-a h). coupling: a h e^(-a h). cov: Q as ((Q11, Q12), (Q12, Q22)).
        chol: its Cholesky factor ((l11, 0), (l21, l22)).
    """

    phi: float
    coupling: float
    cov: tuple[tuple[float, float], tuple[float, float]]
    chol: tuple[tuple[float, float], tuple[float, float]]

    @classmethod
    def of(cls, rate: float, timestep: float) -> FormingFilterStep:
        """The step for pole rate a = V / L (1/s) and physics step h (s)."""
        ah = rate * timestep
        u = 2.0 * ah
        q11, q12, q22 = _gamma_p(0, u), 0.5 * _gamma_p(1, u), 0.5 * _gamma_p(2, u)
        l11 = math.sqrt(q11)
        l21 = q12 / l11
        l22 = math.sqrt(max(q22 - l21 * l21, 0.0))
        phi = math.exp(-ah)
        return cls(phi, ah * phi, ((q11, q12), (q12, q22)), ((l11, 0.0), (l21, l22)))


def _first_order_scan(phi: np.ndarray, e: np.ndarray) -> np.ndarray:
    """``x[0] = e[0]``, ``x[k] = phi x[k-1] + e[k]`` along axis 0 (phi per column), in
    log2(n) array passes (Hillis-Steele): exact in exact arithmetic, a few roundings in
    floating point."""
    x = e.copy()
    power = phi.copy()
    d = 1
    while d < x.shape[0]:
        x[d:] = x[d:] + power * x[:-d]
        power = power * power
        d *= 2
    return x


def dryden_turbulence(sigma: Axes, length_scale: Axes, airspeed: float, n_steps: int,
                      timestep: float, rng: np.random.Generator) -> np.ndarray:
    """Samples of MIL-F-8785C turbulence at t = k h, k = 0 .. n_steps - 1.

    The forming filters (REFERENCES.md; Taylor's frozen turbulence at airspeed V):
    ``H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + (L_u / V) s)``,
    ``H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) (L_v / V) s) / (1 + (L_v / V) s)^2``,
    H_w as H_v with L_w, sigma_w, for unit one-sided PSD white noise (the standard's
    convention: the spectrum over omega >= 0 integrates to sigma^2), realised as
    :class:`FormingFilterStep` (exact at step h). The state starts in its stationary
    distribution, so the series is stationary from t = 0. Autocorrelations:
    ``R_u(tau) = sigma_u^2 e^(-V tau / L_u)``, ``R_v(tau) = sigma_v^2 e^(-V tau / L_v)
    (1 - V tau / (2 L_v))`` (zero at tau = 2 L_v / V), R_w likewise.

    Args:
        sigma: (sigma_u, sigma_v, sigma_w), m/s. length_scale: (L_u, L_v, L_w), m.
        airspeed: V, m/s (> 0). n_steps: samples. timestep: h, s.
        rng: the noise; draws (3, 2) standard normals for the start, then (n_steps - 1, 3, 2)
            for the steps, in that order.

    Returns:
        (n_steps, 3) array of (u, v, w), m/s: u along the mean wind, v across it, w up.
    """
    rates = np.array([airspeed / float(length) for length in length_scale])
    steps = [FormingFilterStep.of(float(a), timestep) for a in rates]
    phi = np.array([s.phi for s in steps])
    coupling = np.array([s.coupling for s in steps])
    l11, l21, l22 = (np.array([s.chol[i][j] for s in steps]) for i, j in ((0, 0), (1, 0),
                                                                          (1, 1)))
    start = rng.standard_normal((3, 2))
    draws = rng.standard_normal((n_steps - 1, 3, 2))
    e1 = np.empty((n_steps, 3))
    e1[0] = start[:, 0]                                   # stationary: var 1
    e1[1:] = l11 * draws[:, :, 0]
    z1 = _first_order_scan(phi, e1)
    e2 = np.empty((n_steps, 3))
    e2[0] = 0.5 * start[:, 0] + 0.5 * start[:, 1]         # cov 1/2, var 1/2
    e2[1:] = l21 * draws[:, :, 0] + l22 * draws[:, :, 1] + coupling * z1[:-1]
    z2 = _first_order_scan(phi, e2)
    su, sv, sw = (float(s) for s in sigma)
    root3 = math.sqrt(3.0)
    out = np.empty((n_steps, 3))
    out[:, 0] = su * z1[:, 0]
    out[:, 1] = sv / math.sqrt(2.0) * (root3 * z1[:, 1] + (1.0 - root3) * z2[:, 1])
    out[:, 2] = sw / math.sqrt(2.0) * (root3 * z1[:, 2] + (1.0 - root3) * z2[:, 2])
    return out


@dataclass(frozen=True)
class Dryden:
    """A precomputed air-velocity series on the physics steps: ``w(t) = velocity[round(t /
    h)]`` (held at the last row after the end). Built by :meth:`generate`.

    Args:
        velocity: (n_steps, 3) array, row k the air velocity (m/s, world) at t = k h; a
            stack is (n_steps, 3, members) (30 s at 1 kHz: 90k numbers, 0.7 MB, a member).
        timestep: h, s (stacked: one per member, all equal in a batch).
    """

    velocity: np.ndarray
    timestep: Value

    @classmethod
    def generate(cls, *, speed: float, direction: Axes, sigma: Axes, length_scale: Axes,
                 airspeed: float, seed: int, duration: float, timestep: float) -> Dryden:
        """Mean wind plus MIL-F-8785C turbulence (:func:`dryden_turbulence`) for a run.

        Args:
            speed: mean wind speed, m/s. direction: where the mean wind blows to (world;
                its horizontal part, normalised, is the turbulence's u axis; v = z x u).
            sigma: (sigma_u, sigma_v, sigma_w), m/s. length_scale: (L_u, L_v, L_w), m.
            airspeed: V of the forming filters, m/s (> 0).
            seed: the run's seed; the noise is ``default_rng([seed, WIND_STREAM])``.
            duration: s; samples at t = 0, h, ..., round(duration / h) h. timestep: h, s.
        """
        dx, dy = float(direction[0]), float(direction[1])
        norm = math.hypot(dx, dy)
        if not norm > 0.0:
            raise ValueError("the Dryden mean wind direction needs a horizontal part")
        if not airspeed > 0.0:
            raise ValueError(f"the forming filters need an airspeed > 0, found {airspeed}")
        ex, ey = dx / norm, dy / norm
        n_steps = round(duration / timestep) + 1
        rng = np.random.default_rng([seed, WIND_STREAM])
        uvw = dryden_turbulence(sigma, length_scale, airspeed, n_steps, timestep, rng)
        u = speed + uvw[:, 0]
        velocity = np.stack([u * ex - uvw[:, 1] * ey, u * ey + uvw[:, 1] * ex, uvw[:, 2]],
                            axis=1)
        return cls(velocity, timestep)

    def __call__(self, t: float) -> Axes:
        """The air velocity (m/s, world) at time t (s): the row of step round(t / h)."""
        last = self.velocity.shape[0] - 1
        if isinstance(self.timestep, np.ndarray):          # stacked: a step per member
            k = np.clip(np.rint(t / self.timestep), 0, last).astype(np.intp)
            rows = self.velocity[k, :, np.arange(k.shape[0])]          # (members, 3)
            return rows[:, 0], rows[:, 1], rows[:, 2]
        row = self.velocity[min(max(round(t / self.timestep), 0), last)]
        return float(row[0]), float(row[1]), float(row[2])


# ----------------------------------------------------------------------------- CSV
@dataclass(frozen=True)
class CsvWind:
    """A measured air-velocity series, interpolated linearly in t; before the first sample
    and after the last it holds that sample's value. Built by :meth:`read`.

    Args:
        times: (n,) increasing sample times, s (n >= 2; stacked (n, members)).
        velocity: (n, 3) air velocity (m/s, world) at each time (stacked (n, 3, members)).
    """

    times: np.ndarray
    velocity: np.ndarray

    @classmethod
    def read(cls, path: str | Path, *, scale: float = 1.0) -> CsvWind:
        """Read a CSV of rows ``t, wx, wy, wz`` (s, m/s world); an optional first line
        ``t,wx,wy,wz``, blank lines and lines starting with '#' are skipped. A single row is
        a constant wind. ``scale`` multiplies the velocity.

        Raises:
            ScenarioError: (path, "line N" or "", problem) for an unreadable file, a row
                that is not four finite numbers, or times that do not increase.
        """
        source = str(path)
        times, rows = [], []
        for number, line in _csv_lines(Path(path)):
            cells = [c.strip() for c in line.split(",")]
            if not times and not rows and [c.lower() for c in cells] == ["t", "wx", "wy", "wz"]:
                continue
            if len(cells) != 4:
                raise ScenarioError(source, f"line {number}", "expected 4 columns t, wx, wy, "
                                    f"wz (s, m/s), found {len(cells)}: {line.strip()[:60]!r}")
            try:
                values = [float(c) for c in cells]
            except ValueError:
                raise ScenarioError(source, f"line {number}", "expected numbers t, wx, wy, wz "
                                    f"(s, m/s), found {line.strip()[:60]!r}") from None
            if not all(math.isfinite(v) and abs(v) <= MAX_MAGNITUDE for v in values):
                raise ScenarioError(source, f"line {number}", "expected finite numbers within "
                                    f"+-{MAX_MAGNITUDE:g}, found {line.strip()[:60]!r}")
            if times and not values[0] > times[-1]:
                raise ScenarioError(source, f"line {number}", "times must increase, found "
                                    f"t = {values[0]:g} after t = {times[-1]:g}")
            times.append(values[0])
            rows.append([scale * v for v in values[1:]])
        if not times:
            raise ScenarioError(source, "", "no data rows; expected rows t, wx, wy, wz")
        if len(times) == 1:                                # a constant wind
            times.append(times[0] + 1.0)
            rows.append(rows[0])
        return cls(np.array(times), np.array(rows))

    def __call__(self, t: float) -> Axes:
        """The air velocity (m/s, world) at time t (s), interpolated linearly."""
        n = self.times.shape[0]
        if self.times.ndim == 2:                           # stacked (n, members)
            k = np.clip((self.times <= t).sum(axis=0) - 1, 0, n - 2)
            cols = np.arange(k.shape[0])
            t0, t1 = self.times[k, cols], self.times[k + 1, cols]
            v0, v1 = self.velocity[k, :, cols].T, self.velocity[k + 1, :, cols].T   # (3, m)
        else:
            k = min(max(int(np.searchsorted(self.times, t, side="right")) - 1, 0), n - 2)
            t0, t1 = float(self.times[k]), float(self.times[k + 1])
            v0, v1 = self.velocity[k].tolist(), self.velocity[k + 1].tolist()
        xp = ops(t0)
        frac = (t - t0) / (t1 - t0)
        before, after = frac <= 0.0, frac >= 1.0
        return tuple(xp.where(before, a, xp.where(after, b, a + (b - a) * frac))
                     for a, b in zip(v0, v1, strict=True))


def _csv_lines(path: Path) -> list[tuple[int, str]]:
    """(line number, text) of the data lines of a CSV wind file (comments and blanks out)."""
    source = str(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise ScenarioError(source, "", "is not a regular file; expected a CSV file")
            raw = fh.read(MAX_CSV_BYTES + 1)
    except FileNotFoundError:
        raise ScenarioError(source, "", "no such file (disturbance.wind.path)") from None
    except IsADirectoryError:
        raise ScenarioError(source, "", "is a directory, expected a CSV file") from None
    except OSError as exc:
        raise ScenarioError(source, "", f"cannot be read ({exc.strerror})") from None
    if len(raw) > MAX_CSV_BYTES:
        raise ScenarioError(source, "", f"is larger than {MAX_CSV_BYTES >> 20} MiB")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ScenarioError(source, "", f"is not UTF-8 text (byte {exc.start})") from None
    return [(i, line) for i, line in enumerate(text.splitlines(), start=1)
            if line.strip() and not line.lstrip().startswith("#")]


# ----------------------------------------------------------------------------- scenario
Wind = SteadyWind | OneMinusCosine | Dryden | CsvWind


def batch_key(wind: Wind | None) -> tuple:
    """What the winds of one batch must share to stack (:func:`~quad_vtol.control.stacking.
    stack_fields`): the class and the array shapes (Dryden: steps; CSV: rows; gusts: how
    many); every number may differ."""
    if wind is None:
        return (None,)
    if isinstance(wind, OneMinusCosine):
        return (type(wind).__name__, len(wind.times))
    if isinstance(wind, (Dryden, CsvWind)):
        return (type(wind).__name__, wind.velocity.shape)
    return (type(wind).__name__,)


def _unit(vector: tuple[float, float, float]) -> tuple[float, float, float]:
    """``vector`` normalised (it is checked non-zero when the scenario is read)."""
    norm = math.sqrt(sum(v * v for v in vector))
    return (vector[0] / norm, vector[1] / norm, vector[2] / norm)


def make_wind(params: WindParams, timestep: float, duration: float, seed: int) -> Wind | None:
    """The air-velocity field of ``[disturbance.wind]``; None for the force kinds (gusts,
    constant) and none.

    Args:
        params: the table. ``scale`` multiplies the air velocity (dryden: mean and sigmas).
        timestep: the physics step h, s (Dryden's samples; lookups at round(t / h)).
        duration: the run's length, s (Dryden's series covers [0, duration]).
        seed: ``sim.seed`` (Dryden's noise).

    Raises:
        ScenarioError: a CSV file that cannot be read (source: its path).
    """
    kind, scale = params.kind, params.scale
    if kind == "steady":
        return SteadyWind(tuple(scale * params.speed * d for d in _unit(params.direction)))
    if kind == "one_minus_cosine":
        airspeed = params.airspeed if params.airspeed is not None else DEFAULT_GUST_AIRSPEED
        return OneMinusCosine.from_length(scale * params.amplitude, params.gust_length,
                                          airspeed, tuple(params.gust_times),
                                          _unit(params.direction))
    if kind == "dryden":
        if params.intensity == "explicit":
            sigma, length = params.sigma, params.length_scale
        else:
            sigma, length = low_altitude_turbulence(params.altitude, params.intensity)
        airspeed = params.airspeed if params.airspeed is not None else params.speed
        return Dryden.generate(speed=scale * params.speed, direction=params.direction,
                               sigma=tuple(scale * s for s in sigma), length_scale=length,
                               airspeed=max(airspeed, MIN_AIRSPEED), seed=seed,
                               duration=duration, timestep=timestep)
    if kind == "csv":
        return CsvWind.read(params.path, scale=scale)
    return None
