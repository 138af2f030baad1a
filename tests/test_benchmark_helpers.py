"""Helpers of the benchmark scripts whose logic a wrong number would come from."""

from __future__ import annotations

from benchmarks.parallel_reference import BARE_STEPS, MATCHED_MAX_S, _halves, _matched_steps


def test_same_work_halves_are_balanced_by_cost_longest_first():
    """Asserts that with a cost the two halves of the same-work reference are balanced
    longest first (an even/odd split of [none, paper] units put every paper episode in one
    process and capped the reference at 1.83× where a longest-first scheduler gets 1.99×),
    and that without one they are the even and odd items."""
    items = [("none", 6.0), ("paper", 9.0), ("none", 6.0), ("paper", 9.0), ("none", 5.0),
             ("paper", 8.0)]
    a, b = _halves(items, cost=lambda it: it[1])
    loads = sorted(sum(c for _, c in h) for h in (a, b))
    assert loads == [21.0, 22.0]  # the best split of 9+9+8+6+6+5 = 43
    assert sorted(a + b) == sorted(items)
    even, odd = _halves(items, cost=None)
    assert even == items[0::2] and odd == items[1::2]
    assert {p for p, _ in odd} == {"paper"}  # the imbalance the cost removes


def test_matched_bare_reference_lasts_as_long_as_the_one_process_run():
    """Asserts that the bare reference's one-process run (two runs of ``steps`` in a row) is
    sized to the benchmark's ``--jobs 1`` time, capped at MATCHED_MAX_S and floored at
    BARE_STEPS (a reference of another length samples another phase of the VM)."""
    per_step = 2e-5  # s, a typical bare step here
    assert _matched_steps(10.0, per_step) == 250_000  # 2 × 250k × 20 µs = 10 s
    assert _matched_steps(10 * MATCHED_MAX_S, per_step) == round(MATCHED_MAX_S / (2 * per_step))
    assert _matched_steps(1e-3, per_step) == BARE_STEPS
