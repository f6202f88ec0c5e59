"""Human interaction profiles: the person's wrench [Fx, Fz, Tz] on the forearm over time.

Gripper frame (docs/interface.md): X lateral (closing direction), Z out of the palm toward the
limb. Pushing the arm into the palm is −Z; pulling it out of the grasp is +Z.

| profile | what the person does | after |
|---|---|---|
| `hold` | passive: no force beyond a faint physiological tremor (±0.1 N) | |
| `push_x` | sideways pushes, alternating sides, up to ~8 N | 2022 paper, interY |
| `twist` | twists about Z, alternating, up to ~0.3 N·m | 2022 paper, interT |
| `push_z` | pushes along Z, out of and into the grasp, up to ~6 N | 2022 paper, interZ |
| `cross` | 3 pushes right, 3 left, 2 up, 2 down | 2020 paper, Fig. 6 |
| `circle` | the force vector turning in the X-Z plane | 2020 paper, circular motion |
| `pull_free` | a growing pull out of the grasp (+Z), 15-25 N, with a sideways wrench | attempt to pull free |

Every profile is a sum of smooth raised-cosine pulses (or a smooth circle) whose timings
and amplitudes are drawn from a numpy Generator seeded by the caller: the same seed
gives the same profile, bit for bit. `sample(t)` is vectorised over t.
"""
from dataclasses import dataclass

import numpy as np

PROFILES = ('hold', 'push_x', 'twist', 'push_z', 'cross', 'circle', 'pull_free')
AXIS = {'x': np.array([1.0, 0, 0]), 'z': np.array([0, 1.0, 0]), 't': np.array([0, 0, 1.0])}


@dataclass(frozen=True)
class Pulse:
    start: float
    length: float
    wrench: np.ndarray   # (3,) peak

    def at(self, t):
        phase = np.clip((t - self.start) / self.length, 0.0, 1.0)
        return (0.5 - 0.5 * np.cos(2 * np.pi * phase))[..., None] * self.wrench


class Profile:
    """A person's wrench over [0, duration]: a lead-in of `settle` s with no force."""

    def __init__(self, name: str, duration: float, seed: int, settle: float = 1.0):
        if name not in PROFILES:
            raise ValueError(f'unknown profile {name!r}; expected one of {list(PROFILES)}')
        self.name, self.duration, self.seed, self.settle = name, float(duration), int(seed), settle
        rng = np.random.default_rng(seed)
        self.pulses: list[Pulse] = []
        self.circle = None
        self.tremor = [(rng.uniform(0.05, 0.1), rng.uniform(6, 10), rng.uniform(0, 2 * np.pi))
                       for _ in range(3)]
        active = max(self.duration - settle - 0.5, 1.0)
        build = getattr(self, f'_build_{name}')
        build(rng, settle, active)
        # The pulses as arrays, so that `sample` is a few numpy operations.
        self._start = np.array([p.start for p in self.pulses])
        self._length = np.array([p.length for p in self.pulses])
        self._peak = np.array([p.wrench for p in self.pulses]).reshape(-1, 3)
        amp, freq, phase = (np.array(v) for v in zip(*self.tremor))
        self._tremor = (amp * np.array([1.0, 1.0, 0.01]), 2 * np.pi * freq, phase)

    # Each builder lays pulses over [start, start + active].
    def _sequence(self, rng, start, active, axes_signs, peak_low, peak_high, unit):
        slot = active / len(axes_signs)
        for k, (axis, sign) in enumerate(axes_signs):
            length = slot * rng.uniform(0.6, 0.9)
            begin = start + k * slot + rng.uniform(0, slot - length)
            peak = sign * rng.uniform(peak_low, peak_high) * unit
            self.pulses.append(Pulse(begin, length, peak * AXIS[axis]))

    def _build_hold(self, rng, start, active):
        pass

    def _build_push_x(self, rng, start, active):
        n = max(2, int(active / 2.5))
        self._sequence(rng, start, active, [('x', (-1) ** k) for k in range(n)], 3.0, 8.0, 1.0)

    def _build_twist(self, rng, start, active):
        n = max(2, int(active / 2.5))
        self._sequence(rng, start, active, [('t', (-1) ** k) for k in range(n)], 0.1, 0.3, 1.0)

    def _build_push_z(self, rng, start, active):
        n = max(2, int(active / 2.5))
        self._sequence(rng, start, active, [('z', (-1) ** k) for k in range(n)], 2.0, 6.0, 1.0)

    def _build_cross(self, rng, start, active):
        moves = [('x', 1)] * 3 + [('x', -1)] * 3 + [('z', 1)] * 2 + [('z', -1)] * 2
        self._sequence(rng, start, active, moves, 2.0, 6.0, 1.0)

    def _build_circle(self, rng, start, active):
        self.circle = (start, rng.uniform(3.0, 6.0), rng.uniform(0.25, 0.5), rng.uniform(0, 2 * np.pi))

    def _build_pull_free(self, rng, start, active):
        # 15-25 N: beyond what the simulated 4-finger grasp holds by friction at its fixed
        # grip (its pads start to slide from about 13 N), so the fixed grasp slips.
        peak = rng.uniform(15.0, 25.0)
        self.pulses.append(Pulse(start, active, np.array([rng.uniform(-5, 5), peak, 0.0])))

    def sample(self, t) -> np.ndarray:
        """The wrench at times t: shape t.shape + (3,)."""
        t = np.asarray(t, dtype=float)
        phase = np.clip((t[..., None] - self._start) / self._length, 0.0, 1.0)
        out = (0.5 - 0.5 * np.cos(2 * np.pi * phase)) @ self._peak
        amp, omega, offset = self._tremor
        out = out + amp * np.sin(omega * t[..., None] + offset)
        if self.circle is not None:
            start, amplitude, freq, phase0 = self.circle
            ramp = np.clip((t - start) / 1.0, 0.0, 1.0) * np.clip((self.duration - 0.5 - t) / 1.0, 0.0, 1.0)
            angle = 2 * np.pi * freq * (t - start) + phase0
            out[..., 0] += ramp * amplitude * np.cos(angle)
            out[..., 1] += ramp * amplitude * np.sin(angle)
        return out
