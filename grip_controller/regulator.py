"""Grip regulation by the friction cone, after the grip-control paper: its eq. 1 and the
grip-state action table (Table 1). Pure numpy, no rclpy.

Per finger i, from the estimator's contact forces (normal N_i, tangential T_i, squeeze
S_i, docs/grip_controller.md), the ratio of eq. 1

    R_i = μ N_i / T_i          (μ = 0.5, the paper's conservative friction coefficient)

picks an action in Table 1 (paper's bands):

    R < 0.95          no or poor grip      close 2 steps
    0.95 <= R < 1.25  loose grip           close 1 step
    1.25 <= R <= 1.45 stable grip          no change
    R > 1.45          tight grip           open 2 steps

A step is `step` of goal PWM duty. Two refinements by the friction cone, because the
load T_i comes from the joints, not from a tactile sensor (it sees no static shear of the
pads: the load a grasp carries by friction shows in T_i only once the pads slide):

- outside the cone (R < loose: the limb slides now) the grip closes at once to what the
  cone asks with the safety factor, command × safety_factor / R (the pads' normal force
  grows in proportion to the command, the servos' torque limit), at least 2 steps; no
  closing (by the cone or by Table 1's steps) goes further than the squeeze, grown in the
  same proportion, reaches the force limit, and a squeeze past it opens in the same
  proportion back to it (at least a step);
- it is given back (tight: open 2 steps) only when the fixed grasp itself would be tight,
  R × floor / command > tight: a ratio that rose because a slip stopped, with the load
  still there, does not open the grip.

The grip changes as the finger that needs most asks, each finger closing by its share of
the step, its squeeze against the most squeezed finger's (`closing_share`: a sideways push
is met on the side it presses the limb into); opening is the same on every finger.

The grip does not open below `floor` (the fixed grasp it started from: regulation adds
grip under load and gives it back after) for Table 1, and never closes past the comfort
bound of the gripper description: neither past its `max_grip_pwm` nor past the grip force
`force_limit` = max_finger_force / (1 + force_margin) (the grip force is the least finger
squeeze S_i, as estimated; the margin is the estimate's error near the bound, bench.grip).
The bound is on the force: a pull wedging the forearm into the fingers raises the squeeze
with no more command, so an estimated grip force past the limit opens the grip in
proportion (at least a step), below the floor if that is what it takes, whatever Table 1
asks. There it holds and lets the limb slide out; it never squeezes harder, so a person
who wants out gets out. A finger whose load would need more normal force than the bound
gives (safety factor × T_i / μ against its pad's normal force scaled up to the limit) is
reported `beyond_bound`: the limb will slide there whatever the grip does.
"""
from dataclasses import dataclass

import numpy as np

from gripper_model.description import ComfortBound
from msg_conventions.params import load_spec

CLOSE_2, CLOSE_1, HOLD, OPEN_1, OPEN_2 = 2, 1, 0, -1, -2
STATE_NAMES = {CLOSE_2: 'no_grip', CLOSE_1: 'loose', HOLD: 'stable', OPEN_1: 'over_comfort_bound',
               OPEN_2: 'tight'}


_SPEC = load_spec('grip_controller')   # the node's parameters: the defaults below


class RegulatorError(ValueError):
    """Parameters the regulator cannot run with."""


@dataclass(frozen=True)
class GripTable:
    """Eq. 1 and Table 1 of the grip-control paper, plus the step size."""

    mu: float = _SPEC.default('mu')                         # conservative static friction coefficient
    safety_factor: float = _SPEC.default('safety_factor')   # grip overage (Johansson's 10-40 %, the paper's 1.20)
    loose: float = _SPEC.default('band_loose')              # R below this: no/poor grip, close 2 steps
    stable: float = _SPEC.default('band_stable')            # R from loose to this: loose grip, close 1 step
    tight: float = _SPEC.default('band_tight')              # R above this: tight grip, open 2 steps
    step: float = _SPEC.default('step')                     # goal PWM duty per step (≈ 4.4 of the XC430's 885 units)
    force_margin: float = _SPEC.default('force_margin')     # the estimate's error near the bound (bench.grip)

    def __post_init__(self):
        if not 0 < self.mu <= 2:
            raise RegulatorError(f'mu must be in (0, 2], got {self.mu}')
        if not 1 <= self.safety_factor <= 3:
            raise RegulatorError(f'safety_factor must be in [1, 3], got {self.safety_factor}')
        if not 0 < self.loose < self.stable < self.tight:
            raise RegulatorError(f'bands must satisfy 0 < loose < stable < tight, got '
                                 f'{self.loose}, {self.stable}, {self.tight}')
        if not 0 < self.step <= 0.1:
            raise RegulatorError(f'step must be in (0, 0.1] duty, got {self.step}')
        if not 0 <= self.force_margin <= 0.5:
            raise RegulatorError(f'force_margin must be in [0, 0.5], got {self.force_margin}')

    def force_limit(self, comfort: ComfortBound) -> float:
        """The estimated grip force [N] the regulator holds to: the comfort bound's finger
        force less the estimate's error there, so that the true squeeze stays within it."""
        return comfort.max_finger_force / (1.0 + self.force_margin)


def ratio(normal, tangential, mu):
    """Eq. 1's μ N / T per finger; inf with no tangential load, 0 with load and no normal."""
    normal = np.maximum(np.asarray(normal, dtype=float), 0.0)
    tangential = np.asarray(tangential, dtype=float)
    with np.errstate(divide='ignore', invalid='ignore'):
        r = mu * normal / tangential
    return np.where(tangential > 0, r, np.inf)


def closing_share(squeeze):
    """Each finger's share (F,) of a closing step: its squeeze against the most squeezed
    finger's. A person pushing the limb sideways presses it into the fingers on one side;
    closing those pushes it back against the push, while closing the other side as much
    pushes it further along (bench.grip: 1 mm further on a 6.7 N push with equal steps).
    Under a pull out of the grasp every finger carries the load alike and all close
    together; a finger off the limb (no squeeze) is not closed."""
    squeeze = np.maximum(np.asarray(squeeze, dtype=float), 0.0)
    most = squeeze.max()
    return squeeze / most if most > 0 else np.ones_like(squeeze)


def table_action(r, table: GripTable):
    """Table 1: the action (in steps, + closes) for each ratio."""
    r = np.asarray(r, dtype=float)
    return np.select([r < table.loose, r < table.stable, r <= table.tight],
                     [CLOSE_2, CLOSE_1, HOLD], OPEN_2)


class GripRegulator:
    """The grip command (goal PWM duty per finger), one estimate at a time."""

    def __init__(self, n_fingers: int, table: GripTable, comfort: ComfortBound, floor: float):
        if not 0 <= floor <= comfort.max_grip_pwm:
            raise RegulatorError(f'floor {floor} must be in [0, the comfort bound '
                                 f'{comfort.max_grip_pwm}] duty')
        self.table, self.comfort, self.floor = table, comfort, float(floor)
        self.command = np.full(n_fingers, self.floor)
        self.actions = np.zeros(n_fingers, dtype=int)
        self.at_bound = np.zeros(n_fingers, dtype=bool)
        self.beyond_bound = np.zeros(n_fingers, dtype=bool)

    def reset(self):
        """Back to the fixed grasp (on enable and disable)."""
        self.command[:] = self.floor
        self.actions[:] = 0
        self.at_bound[:] = False

    def update(self, normal, tangential, squeeze) -> np.ndarray:
        """The new command (n_fingers,) after one estimate of the contact forces [N]."""
        t, c = self.table, self.comfort
        tangential = np.asarray(tangential, dtype=float)
        squeeze = np.asarray(squeeze, dtype=float)
        r = ratio(normal, tangential, t.mu)
        action = table_action(r, t)
        # The grip changes as the finger that needs most asks; opening needs every finger
        # tight. The grip force is the squeeze every finger applies, the least of them: a
        # finger's excess over it is the person pushing into that finger, not the grip.
        grip = squeeze.min()
        limit = t.force_limit(c)
        action = np.full_like(action, action.max())
        if action.max() == OPEN_2 and r.min() * self.floor <= t.tight * self.command.max():
            # T_i is blind to the pads' static shear (the frictionless model): once a slip
            # stops, the load is still there and T_i no longer shows it. So the grip is given
            # back only when the fixed grasp itself would hold the load with a tight margin
            # (normal force in proportion to the command): the load has gone.
            action = np.full_like(action, HOLD)
        at_bound = grip >= limit or self.command.max() >= c.max_grip_pwm
        closing = action > 0
        action = np.where(closing & at_bound, HOLD, action)
        if grip > limit:
            action = np.minimum(action, OPEN_1)
        self.at_bound = closing & at_bound
        with np.errstate(divide='ignore', invalid='ignore'):
            at_most = np.where(squeeze > 0, np.asarray(normal, float) * limit / squeeze, 0.0)
        self.beyond_bound = t.safety_factor * tangential / t.mu > at_most
        self.actions = action
        change = action * t.step
        if action.max() == CLOSE_2:
            # Outside the cone (R < loose) the limb slides now. The pads' normal force grows
            # with the grip command (the servos' torque limit), so the cone with its safety
            # factor asks for command × SF / R: close there at once, not two steps a sample.
            # (no normal force, R = 0: as far as the caps let; a grip opened to 0 comes back
            # by the floor, as 0 grows by no proportion)
            factor = t.safety_factor / r.min() if r.min() > 0 else np.inf
            with np.errstate(invalid='ignore'):
                wanted = np.where(self.command > 0, self.command * factor, 0.0)
            change = np.maximum(change, wanted - self.command)
        if grip > 0:
            # The squeeze grows with the command in the same proportion: closing goes no
            # further than to the force limit (conservative: the person's part of the squeeze
            # does not grow with it). A grip force past the limit (a pull wedging the forearm
            # into the fingers adds to the squeeze the command asks) goes back, in the same
            # proportion, at least a step, below the fixed grasp if that is what it takes:
            # the bound is on the force, and the limb is let slide out.
            change = np.minimum(change, self.command * (limit / grip - 1.0))
        low = 0.0 if grip > limit else self.floor
        target = np.clip(self.command + change, low, c.max_grip_pwm)
        # Each finger closes by its share of the step the grip takes (opening is not shared)
        shared = np.minimum(self.command + (target - self.command) * closing_share(squeeze), target)
        self.command = np.where(target > self.command, shared, target)
        return self.command.copy()

    def run(self, normal, tangential, squeeze) -> np.ndarray:
        """Offline: the commands (n, F) after each of n estimates, as `update` gives them."""
        out = np.empty(np.shape(normal))
        for k in range(len(out)):
            out[k] = self.update(normal[k], tangential[k], squeeze[k])
        return out
