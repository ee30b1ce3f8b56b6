"""Synthetic but realistic current record for demos and tests (pure numpy, no ROS).

The record is what a current meter moored beside the buoy would report at
1 Hz: an M2 semidiurnal tidal ellipse (period 12.42 h) on top of a slowly
drifting and veering residual current, plus turbulence as an
Ornstein-Uhlenbeck (AR(1)) process per component.  A few ``buoy_parameters``
changes (YAML mappings of dotted parameter names, as the node takes them)
are scheduled between samples.

The default amplitudes follow from the Table 1 mooring: the buoy sheds
vortices at ``f = St V / d = V / 3`` Hz while its first two out-of-plane
modes sit near 0.07 Hz and 0.43 Hz, so speeds from slack water to about
1.4 m/s sweep the shedding and in-line excitation frequencies across the
lowest modes and the VIV screen changes state during every tidal cycle.
With the defaults the speed spans 0.01-1.5 m/s over the 12.42 h record (flood
peaks near 1.5 m/s towards ~35 deg, ebb peaks near 1.4 m/s towards ~-150 deg).

Everything is seeded and generated in fixed blocks, so the same config gives
bit-identical samples however the record is consumed (all at once, or chunk
by chunk for months-long records in constant memory).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Iterator, NamedTuple

import numpy as np

__all__ = [
    "LAST_STAMP_NS",
    "M2_PERIOD_S",
    "SampleRecordConfig",
    "CurrentChunk",
    "ParameterEvent",
    "current_chunks",
    "generate_current",
    "parameter_events",
    "record_events",
]

#: Period of the principal lunar semidiurnal constituent M2 [s] (12.4206 h).
M2_PERIOD_S = 12.4206012 * 3600.0

_BLOCK = 3600  # samples per random block: fixes the random stream layout


LAST_STAMP_NS = (2**31 - 1) * 10**9
"""The last record time a header stamp holds (builtin_interfaces/Time: int32 seconds)."""


def _utc(stamp_ns: int) -> str:
    return datetime.fromtimestamp(stamp_ns // 10**9, tz=timezone.utc).strftime(
        "%Y-%m-%dT%H:%M:%SZ")


@dataclass(frozen=True)
class SampleRecordConfig:
    """What the synthetic record contains.  Angles are ENU headings in degrees
    (0 = towards east, 90 = towards north), speeds in m/s, times in s from the
    record start unless marked as fractions of the record."""

    hours: float = 12.42  # one M2 cycle: the bundled data/sample_current
    rate_hz: float = 1.0
    #: Record time of the first sample [ns since the epoch]; 2024-06-01T00:00:00Z.
    start_ns: int = 1_717_200_000 * 10**9
    seed: int = 20240601
    frame_id: str = "enu"

    # M2 tidal ellipse
    tidal_amplitude: float = 1.25         # major-axis amplitude [m/s]
    tidal_minor_ratio: float = 0.15       # minor / major semi-axis (rotary tide)
    tidal_major_heading_deg: float = 35.0  # flood direction
    #: Time of the first slack water after the start [s]; flood peaks M2/4 later.
    first_slack_s: float = 2700.0

    # residual (mean) current: slowly varying speed, veering once
    drift_speed: float = 0.12             # mean residual speed [m/s]
    drift_speed_variation: float = 0.04   # amplitude of its slow variation [m/s]
    drift_period_s: float = 3.0 * 86400.0
    drift_heading_deg: float = 60.0       # residual direction before the veer
    drift_veer_deg: float = 90.0          # change of the residual direction
    drift_veer_time_fraction: float = 0.5  # when the veer happens (fraction of record)
    drift_veer_duration_s: float = 1800.0  # how long it takes

    # turbulence: Ornstein-Uhlenbeck per component
    turbulence_std: float = 0.05          # stationary standard deviation [m/s]
    turbulence_timescale_s: float = 45.0  # integral time scale

    #: (fraction of the record, YAML mapping text) of buoy_parameters changes.
    parameter_changes: tuple[tuple[float, str], ...] = field(default=(
        (0.35, "{buoy.mass: 80.0}"),
        (0.7, "{buoy.mass: 50.0, buoy.drag_coefficient: 0.5}"),
    ))

    def __post_init__(self) -> None:
        if not (math.isfinite(self.hours) and self.hours > 0):
            raise ValueError(f"hours = {self.hours!r} must be a positive number")
        if not (math.isfinite(self.rate_hz) and 0 < self.rate_hz <= 1000):
            raise ValueError(f"rate_hz = {self.rate_hz!r} must be > 0 and <= 1000")
        if not 0 <= self.start_ns <= LAST_STAMP_NS:
            raise ValueError(f"start_ns = {self.start_ns!r} must be a time builtin_interfaces/"
                             f"Time can stamp: from 0 to {LAST_STAMP_NS}")
        # checked before a sample is written: a stamp past int32 seconds fails mid-write
        # (far beyond, in floating point first: the sample count of 1e305 hours overflows)
        if (self.hours * 3.6e12 > 2.0 * LAST_STAMP_NS
                or self.start_ns + (self.sample_count - 1) * self.period_ns > LAST_STAMP_NS):
            latest = (LAST_STAMP_NS - self.start_ns) / 3.6e12
            raise ValueError(f"hours = {self.hours!r}: the record would end after "
                             f"{_utc(LAST_STAMP_NS)}, the last time builtin_interfaces/Time "
                             f"stamps (int32 seconds); from {_utc(self.start_ns)} at most "
                             f"{latest:.0f} hours")
        if self.turbulence_timescale_s <= 0 or self.turbulence_std < 0:
            raise ValueError("turbulence_timescale_s must be > 0 and turbulence_std >= 0")
        for fraction, _ in self.parameter_changes:
            if not 0.0 <= fraction < 1.0:
                raise ValueError(f"parameter change at fraction {fraction!r} must be in [0, 1)")

    @property
    def sample_count(self) -> int:
        return max(1, int(round(self.hours * 3600.0 * self.rate_hz)))

    @property
    def period_ns(self) -> int:
        return int(round(1e9 / self.rate_hz))

    @property
    def duration_s(self) -> float:
        return self.sample_count / self.rate_hz


class CurrentChunk(NamedTuple):
    """Consecutive samples: record times [ns] and east/north components [m/s]."""

    stamp_ns: np.ndarray
    east: np.ndarray
    north: np.ndarray

    @property
    def speed(self) -> np.ndarray:
        return np.hypot(self.east, self.north)


class ParameterEvent(NamedTuple):
    """A ``buoy_parameters`` message: record time [ns] and YAML text."""

    stamp_ns: int
    text: str


def _deterministic(config: SampleRecordConfig, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tidal ellipse plus residual current at times ``t`` [s] from the start."""
    omega = 2.0 * math.pi / M2_PERIOD_S
    # along-major-axis velocity is zero at first_slack_s and rises into flood
    phase = omega * (t - config.first_slack_s)
    major = config.tidal_amplitude * np.sin(phase)
    minor = config.tidal_amplitude * config.tidal_minor_ratio * np.cos(phase)
    th = math.radians(config.tidal_major_heading_deg)
    east = major * math.cos(th) - minor * math.sin(th)
    north = major * math.sin(th) + minor * math.cos(th)

    speed = config.drift_speed + config.drift_speed_variation * np.sin(
        2.0 * math.pi * t / config.drift_period_s)
    t_veer = config.drift_veer_time_fraction * config.duration_s
    veer = 0.5 * (1.0 + np.tanh((t - t_veer) / (0.5 * config.drift_veer_duration_s)))
    heading = np.radians(config.drift_heading_deg + config.drift_veer_deg * veer)
    return east + speed * np.cos(heading), north + speed * np.sin(heading)


def _ar1(innovations: np.ndarray, phi: float, state: float) -> tuple[np.ndarray, float]:
    out = np.empty_like(innovations)
    x = state
    for i, w in enumerate(innovations.tolist()):
        x = phi * x + w
        out[i] = x
    return out, x


def current_chunks(config: SampleRecordConfig | None = None,
                   chunk_size: int = _BLOCK) -> Iterator[CurrentChunk]:
    """Yield the record in chunks of at most ``chunk_size`` samples (constant memory)."""
    config = config or SampleRecordConfig()
    if chunk_size <= 0:
        raise ValueError("chunk_size must be positive")
    rng = np.random.default_rng(config.seed)
    dt = 1.0 / config.rate_hz
    phi = math.exp(-dt / config.turbulence_timescale_s)
    sigma_w = config.turbulence_std * math.sqrt(1.0 - phi * phi)
    # start the OU process in its stationary distribution
    state = rng.standard_normal(2) * config.turbulence_std
    se, sn = float(state[0]), float(state[1])
    total = config.sample_count
    pending: list[np.ndarray] = []  # buffered (index, e, n) rows not yet yielded
    buffered = 0
    for start in range(0, total, _BLOCK):
        n = min(_BLOCK, total - start)
        w = rng.standard_normal((2, _BLOCK))[:, :n] * sigma_w  # full block: fixed stream
        te, se = _ar1(w[0], phi, se)
        tn, sn = _ar1(w[1], phi, sn)
        idx = np.arange(start, start + n, dtype=np.int64)
        e, nn = _deterministic(config, idx * dt)
        pending.append(np.stack([idx.astype(np.float64), e + te, nn + tn]))
        buffered += n
        while buffered >= chunk_size or (start + n == total and buffered):
            block = np.concatenate(pending, axis=1)
            out, rest = block[:, :chunk_size], block[:, chunk_size:]
            pending = [rest] if rest.shape[1] else []
            buffered = rest.shape[1]
            index = out[0].astype(np.int64)
            yield CurrentChunk(config.start_ns + index * config.period_ns,
                               out[1].copy(), out[2].copy())


def generate_current(config: SampleRecordConfig | None = None) -> CurrentChunk:
    """The whole record as arrays (for analysis and tests; use current_chunks to stream)."""
    chunks = list(current_chunks(config))
    return CurrentChunk(*(np.concatenate([getattr(c, f) for c in chunks])
                          for f in CurrentChunk._fields))


def parameter_events(config: SampleRecordConfig | None = None) -> list[ParameterEvent]:
    """The scheduled ``buoy_parameters`` changes, half a sample after a current sample."""
    config = config or SampleRecordConfig()
    events = []
    for fraction, text in config.parameter_changes:
        k = min(int(fraction * config.sample_count), config.sample_count - 1)
        events.append(ParameterEvent(config.start_ns + k * config.period_ns
                                     + config.period_ns // 2, text))
    return sorted(events)


def record_events(config: SampleRecordConfig | None = None
                  ) -> Iterator[tuple[int, str, object]]:
    """All messages in time order: ``(stamp_ns, 'current', (east, north))`` or
    ``(stamp_ns, 'buoy_parameters', text)``."""
    config = config or SampleRecordConfig()
    params = parameter_events(config)
    p = 0
    for chunk in current_chunks(config):
        for stamp, east, north in zip(chunk.stamp_ns.tolist(), chunk.east.tolist(),
                                      chunk.north.tolist()):
            while p < len(params) and params[p].stamp_ns <= stamp:
                yield params[p].stamp_ns, "buoy_parameters", params[p].text
                p += 1
            yield stamp, "current", (east, north)
    for event in params[p:]:
        yield event.stamp_ns, "buoy_parameters", event.text
