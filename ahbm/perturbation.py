"""Perturbations applied by the ARMANDA manipulator at the handle (thesis §6.1).

Plain functions of time and the handle's joint state returning the force the
manipulator applies at the handle, perpendicular to the forearm in the plane of
motion (N; positive pushes towards flexion).  The coupling turns it into a force
on the handle body.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


def half_cosine(t: float, amplitude: float, ramp: float) -> tuple[float, float, float]:
    """Offset, velocity and acceleration of a half-cosine ramp 0 → amplitude over ``ramp`` s."""
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= ramp:
        return amplitude, 0.0, 0.0
    w = math.pi / ramp
    return (0.5 * amplitude * (1.0 - math.cos(w * t)),
            0.5 * amplitude * w * math.sin(w * t),
            0.5 * amplitude * w * w * math.cos(w * t))


@dataclass(frozen=True)
class ConstrainedRotation:
    """The thesis's "initial constrained rotation" (simulation 31, Fig 6-1).

    The manipulator drives the elbow from ``r`` by ``amplitude`` rad along a
    half-cosine ramp of ``ramp`` s, holds it until ``hold_until`` s, then lets go.
    It is a stiff position servo on the handle: torque K(θ_ref − θ) + B(ω_ref − ω)
    about the elbow, applied as a force at lever arm ``lever`` (elbow → handle).
    """

    r: float
    amplitude: float
    ramp: float
    hold_until: float
    stiffness: float
    damping: float
    lever: float

    @property
    def release_time(self) -> float:
        return self.hold_until

    def reference(self, t: float) -> tuple[float, float]:
        off, vel, _ = half_cosine(t, self.amplitude, self.ramp)
        return self.r + off, vel

    def force(self, t: float, q: float, qdot: float) -> float:
        if t >= self.hold_until:
            return 0.0
        q_ref, w_ref = self.reference(t)
        return (self.stiffness * (q_ref - q) + self.damping * (w_ref - qdot)) / self.lever


@dataclass(frozen=True)
class ForcePulse:
    """A rectangular force pulse at the handle: ``force`` N from ``start`` for ``duration`` s."""

    force_N: float
    start: float
    duration: float

    @property
    def release_time(self) -> float:
        return 0.0

    def force(self, t: float, q: float, qdot: float) -> float:
        return self.force_N if self.start <= t < self.start + self.duration else 0.0


@dataclass(frozen=True)
class SledPulse:
    """The seat's acceleration along x (Eq 6.2): ``accel`` from ``start`` to ``end``, else 0.

    Both ends are included, as in Eq 6.2 (500 ms ≤ t ≤ 800 ms)."""

    start: float
    end: float
    accel: float

    def acceleration(self, t: float) -> float:
        return self.accel if self.start <= t <= self.end else 0.0

    @property
    def delta_v(self) -> float:
        return self.accel * (self.end - self.start)
