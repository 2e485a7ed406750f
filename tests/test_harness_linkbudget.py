"""The link budget counts the wall-contact judge's encoder read (H after D) and says when it fits."""

from __future__ import annotations

import pytest

from harness.errors import HarnessError
from harness.linkbudget import CYCLE, ENCODER_READ, cycle_budget


def test_the_encoder_read_is_18_characters_and_counted_beside_the_cycle():
    assert ENCODER_READ.chars == 18 and ENCODER_READ.name == "H"
    b = cycle_budget(38400)
    assert b.chars == sum(e.chars for e in CYCLE) == 74  # the cycle without it, as before
    assert b.encoder_chars == 18 and b.encoder_s == pytest.approx(18 * 11 / 38400 + 0.0005)
    assert b.with_encoders_s == pytest.approx(b.total_s + b.encoder_s)
    assert b.with_encoders_s * 1000 == pytest.approx(28.4, abs=0.05) and b.encoders_fit and b.safe
    assert "encoder read (H, 18 characters, every cycle)" in b.message and "28.4 ms" in b.message


def test_at_19200_it_fits_and_every_second_cycle_keeps_half_the_step():
    b = cycle_budget(19200)
    assert b.safe and b.encoders_fit and b.mean_share == pytest.approx(0.547, abs=0.001)
    assert "every 2 cycles (encoder_every=2): 49 %" in b.message
    two = cycle_budget(19200, encoder_every=2)
    assert two.mean_share == pytest.approx((two.total_s + two.encoder_s / 2) / 0.1) and two.mean_share <= 0.5
    assert "every 2 cycles" in two.message and "above" not in two.message


def test_at_9600_a_cycle_with_the_read_passes_the_step_and_the_message_says_what_happens():
    b = cycle_budget(9600)
    assert b.with_encoders_s * 1000 == pytest.approx(107.4, abs=0.05)
    assert not b.encoders_fit and not b.encoders_fit_without_speeds
    assert "read only when the N reply is shorter than its budget" in b.message and "\n" not in b.message
    # a line without the D budget's worth of room still fits without D: a cycle that keeps its speeds
    room = cycle_budget(10400)
    assert not room.encoders_fit and room.encoders_fit_without_speeds
    assert "read only in cycles that send no D" in room.message


def test_no_encoder_read_no_clause_and_bad_settings_are_named():
    b = cycle_budget(38400, encoder_every=0)
    assert b.encoder_chars == 0 and b.with_encoders_s == b.total_s and "encoder" not in b.message
    for kwargs, name in ((dict(encoder_every=-1), "encoder_every"), (dict(encoder_deadline=1.5), "encoder_deadline")):
        with pytest.raises(HarnessError, match=name):
            cycle_budget(38400, **kwargs)
