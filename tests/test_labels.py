"""Numbers as a person reads them."""

import pytest

from soilsph.labels import format_count, format_time, time_unit

DAY = 86400.0


@pytest.mark.parametrize("times, symbol", [
    ([21600.0, 86400.0, 2.592e7], "d"),  # the cylinder: 0.25 to 300 days
    ([0.1, 0.5, 1.0, 1.5], "s"),         # the rod
    ([1800.0, 3600.0], "h"),
    ([30.0, 120.0], "min"),
])
def test_the_unit_suits_the_longest_time(times, symbol):
    assert time_unit(times)[1] == symbol


def test_times_in_a_shared_unit_or_their_own():
    unit = time_unit([21600.0, 2.592e7])
    assert format_time(21600.0, unit) == "0.25 d" and format_time(2.592e7, unit) == "300 d"
    assert format_time(432000.0) == "5 d" and format_time(1.5) == "1.5 s"


@pytest.mark.parametrize("n, text", [(11290, "11,290"), (1.129e4, "11,290"), (999328.0, "999,328"), (7, "7")])
def test_counts_are_integers_with_separators(n, text):
    assert format_count(n) == text
