"""The failures section's naming rules: what a run's outcome is, and which outcomes name each
scene failure rightly."""

from __future__ import annotations

from typing import Any

import pytest

from tadmp.eval.failures import EXPECTED, GO_IN, NO_SEARCH, PROBED, UNTOUCHED, outcome


def summary(
    *, success: bool = True, reason: str | None = None, kinds: tuple[str, ...] = ()
) -> dict[str, Any]:
    return {
        "success": success,
        "abort_reason": reason,
        "events": [{"t": 1.0 + i, "kind": k, "message": k} for i, k in enumerate(kinds)],
    }


def test_an_abort_is_its_reason_whatever_its_events() -> None:
    s = summary(success=False, reason="blocked", kinds=("probe", "untouched"))
    assert outcome(s) == "blocked"


def test_done_with_nothing_touched_and_the_probe_off_is_untouched() -> None:
    assert outcome(summary(success=False, kinds=("untouched", "done"))) == UNTOUCHED


def test_done_short_of_the_depth_is_done_short_even_after_a_probe() -> None:
    assert outcome(summary(success=False, kinds=("done",))) == "done, short"
    assert outcome(summary(success=False, kinds=("probe", "done"))) == "done, short"


def test_done_at_the_depth_is_probed_after_a_probe_and_done_without() -> None:
    assert outcome(summary(kinds=("probe", "done"))) == PROBED
    assert outcome(summary(kinds=("entered", "done"))) == "done"


@pytest.mark.parametrize("failure", sorted(EXPECTED))
def test_done_short_never_names_a_failure_rightly(failure: str) -> None:
    assert "done, short" not in EXPECTED[failure]


@pytest.mark.parametrize("failure", sorted(n for n, ends in EXPECTED.items() if "done" in ends))
def test_where_done_is_right_a_probed_done_at_the_depth_is_right(failure: str) -> None:
    """A wedged tilted part at its depth, which the probe checked because the walls carry its
    weight, is as rightly named as one that ended done without the check."""
    right = outcome(summary(kinds=("entered", "probe", "done"))) in EXPECTED[failure]
    wrong = outcome(summary(success=False, kinds=("entered", "probe", "done")))
    assert right and wrong not in EXPECTED[failure]


def test_the_set_up_failures_are_no_search_and_the_survivable_ones_are_not() -> None:
    assert NO_SEARCH == {"no_peg", "dropped", "fixture_low", "fixture_high", "blocked"}
    assert GO_IN <= set(EXPECTED) - NO_SEARCH
