"""The safety measures every simulator shares, against independent counts."""

from __future__ import annotations

import math

import numpy as np

from idmts_env.safety import HardBrakingEvents, min_time_to_collision, regime_shares


def test_hard_braking_events_are_the_onsets_of_braking_runs():
    rng = np.random.default_rng(3)
    acc = rng.normal(-2.0, 2.0, size=(200, 5))          # frames x vehicles
    crashed = rng.random((200, 5)) < 0.05
    ev = HardBrakingEvents(-3.0)
    for t in range(acc.shape[0]):
        for k in range(acc.shape[1]):
            ev.update(k, acc[t, k], counts=not crashed[t, k])
    hard = (acc < -3.0) & ~crashed
    onsets = hard[0].sum() + (hard[1:] & ~hard[:-1]).sum()
    assert ev.events == onsets > 0


def test_a_vehicle_that_left_starts_a_new_event_when_it_returns():
    ev = HardBrakingEvents(-3.0)
    assert ev.update("a", -4.0) and not ev.update("a", -4.0)
    ev.forget("a")
    assert ev.update("a", -4.0) and ev.events == 2


def test_min_time_to_collision_is_the_smallest_over_closing_pairs():
    rng = np.random.default_rng(0)
    gap, dv = rng.uniform(-1.0, 50.0, 40), rng.normal(0.0, 3.0, 40)
    brute = min((max(s, 0.0) / d for s, d in zip(gap, dv, strict=True) if d > 1e-9),
                default=math.inf)
    assert min_time_to_collision(gap, dv) == brute
    assert min_time_to_collision([5.0], [-1.0]) == math.inf


def test_regime_shares_sum_to_one_or_are_zero():
    assert sum(regime_shares([2, 5, 3]).values()) == 1.0
    assert regime_shares([2, 5, 3])["share_cfr"] == 0.5
    assert set(regime_shares([0, 0, 0]).values()) == {0.0}
