"""Neural delay y → y_d (thesis §4.1.2, §5.2, Appendix B 1.5; SPEC §3).

Three blocks share one interface — ``reset()``, ``update(y) -> y_d`` and the
attribute ``delay_used`` (seconds) — so a scenario swaps them by name:

* :class:`TrueDelay`, the ``uctrl1`` subroutine's circular sample-and-hold buffer;
* :class:`LcmFilterDelay`, the Load Curve Method's first-order low-pass stand-in;
* :class:`NoDelay`, y_d = y (thesis §7.1.1, "neural delay excluded").

The first ``update`` after ``reset`` is the first cycle, at t0.
"""
from __future__ import annotations

import math


def samples_for(seconds: float, interval: float) -> int:
    """Whole number of ``interval``-long samples nearest to ``seconds``."""
    # The tiny relative nudge makes exact halves round up, and keeps 0.02/1e-4
    # (199.99999999999997 in binary) from being read as anything but 200.
    return int(math.floor(seconds / interval * (1.0 + 1e-12) + 0.5))


class TrueDelay:
    """Pure time delay by sample and hold (Appendix B 1.5).

    y is sampled every ``sample_interval`` Δs (default: the step Δt, which must
    divide Δs); at a sample instant t_k the output becomes y(t_k − T_de) and is
    held until the next sample.  Until t − t0 ≥ T_de the output is y(t0).

    T_de is rounded to the nearest whole number of samples N; ``delay_used``
    (= N·Δs) and ``rounded`` report what was actually applied.  The ring buffer
    holds N values — memory ∝ T_de/Δs, independent of run length — and each
    step costs O(1): one read and one write at a wrapping index.
    """

    def __init__(self, Tde: float, dt: float, sample_interval: float | None = None) -> None:
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"timestep must be > 0 (got {dt})")
        if not (Tde >= 0.0 and math.isfinite(Tde)):
            raise ValueError(f"Tde must be >= 0 (got {Tde})")
        ds = dt if sample_interval is None else sample_interval
        self.steps_per_sample = max(1, samples_for(ds, dt))
        self.sample_interval = self.steps_per_sample * dt
        if 0.0 < Tde < self.sample_interval * (1.0 - 1e-9):
            raise ValueError(
                f"Tde = {Tde} s is shorter than one sample interval "
                f"({self.sample_interval} s); use Tde = 0 for no delay")
        self.Tde = Tde
        self.n_samples = samples_for(Tde, self.sample_interval)
        self.delay_used = self.n_samples * self.sample_interval
        self.rounded = abs(self.delay_used - Tde) > 1e-9 * max(Tde, self.sample_interval)
        self._buf = [0.0] * self.n_samples
        self.reset()

    @property
    def buffer_len(self) -> int:
        return len(self._buf)

    def reset(self) -> None:
        self._started = False
        self._idx = 0
        self._count = 0
        self.y_d = 0.0

    def update(self, y: float) -> float:
        if not self._started:
            # First cycle (Appendix B 1.5.3): the whole history is y(t0).
            self._started = True
            buf = self._buf
            for i in range(len(buf)):
                buf[i] = y
            self._count = 0
        if self._count == 0:
            if self.n_samples:
                i = self._idx
                self.y_d = self._buf[i]   # sampled N samples ago
                self._buf[i] = y
                i += 1
                self._idx = 0 if i == self.n_samples else i
            else:
                self.y_d = y
        self._count += 1
        if self._count == self.steps_per_sample:
            self._count = 0
        return self.y_d


class LcmFilterDelay:
    """First-order low-pass ``G(s) = 1/(T s + 1)`` standing in for the delay (Eq 5.1).

    Discretisation: the exact (step-invariant) solution of ``T dy_d/dt = y − y_d``
    with y held at the current sample over the step,

        y_d,n = y_d,n−1 + (1 − e^{−Δt/T}) (y_n − y_d,n−1),      y_d,0 = y_0.

    Why this one: the LCM is a continuous mass–damper system integrated by
    LS-DYNA with a tiny explicit step, so the reference is the continuous filter
    itself.  The exact exponential reproduces its step response at every sample
    (63.2 % at t = T exactly), is stable for any Δt/T, and for Δt ≪ T differs
    from forward/backward Euler only by O((Δt/T)²).  Its frequency response
    matches ``1/√(1+(ωT)²)``, ``−atan(ωT)`` up to an O(ωΔt) phase term.
    """

    def __init__(self, T: float, dt: float) -> None:
        if not (T > 0.0 and math.isfinite(T)):
            raise ValueError(f"filter time constant must be > 0 (got {T})")
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"timestep must be > 0 (got {dt})")
        self.T = T
        self.delay_used = T          # the low-frequency phase delay φ/ω → T
        self.rounded = False
        self._alpha = -math.expm1(-dt / T)
        self.reset()

    def reset(self) -> None:
        self._started = False
        self.y_d = 0.0

    def update(self, y: float) -> float:
        if self._started:
            self.y_d += self._alpha * (y - self.y_d)
        else:
            self._started = True
            self.y_d = y
        return self.y_d


class NoDelay:
    """y_d = y (thesis §7.1.1)."""

    delay_used = 0.0
    rounded = False

    def __init__(self) -> None:
        self.y_d = 0.0

    def reset(self) -> None:
        self.y_d = 0.0

    def update(self, y: float) -> float:
        self.y_d = y
        return y


DELAY_MODES = ("true", "lcm", "none", "native")


def make_delay(mode: str, Tde: float, dt: float, sample_interval: float | None = None,
               lcm_tau: float | None = None):
    """The delay block for a mode name.

    ``native`` means MuJoCo delays the body-point sensors themselves, so the
    controller-side block is :class:`NoDelay`.
    """
    if mode == "true":
        return TrueDelay(Tde, dt, sample_interval)
    if mode == "lcm":
        T = Tde if lcm_tau is None else lcm_tau
        return LcmFilterDelay(T, dt) if T > 0.0 else NoDelay()
    if mode in ("none", "native"):
        return NoDelay()
    raise ValueError(f"unknown delay mode {mode!r}; expected one of {', '.join(DELAY_MODES)}")
