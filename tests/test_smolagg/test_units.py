"""Times with units: seconds by default, s/ms/us/min/h and the paper's T0."""

import pytest

from smolagg.units import PAPER_UNITS, parse_time


@pytest.mark.parametrize(
    ("text", "seconds"),
    [
        (10, 10.0),
        (2.5e-3, 2.5e-3),
        ("10", 10.0),
        ("10s", 10.0),
        ("10 s", 10.0),
        ("5ms", 5e-3),
        ("3 us", 3e-6),
        ("3µs", 3e-6),
        ("2 min", 120.0),
        ("1h", 3600.0),
        ("20T0", 20 * PAPER_UNITS.time),
        ("20 T0", 2e-3),
    ],
)
def test_parse_time(text, seconds):
    assert parse_time(text) == pytest.approx(seconds, rel=1e-15)


@pytest.mark.parametrize("bad", ["", "s", "10 parsec", "-1s", "0", "nan", "inf ms", True, None])
def test_parse_time_rejects(bad):
    with pytest.raises(ValueError, match="time"):
        parse_time(bad, "time")
