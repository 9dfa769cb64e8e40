"""``peers.metrics``: the plugin's pair counts and track metrics (pyproj only)."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("pyproj")

from ptcot_opt.peers.metrics import pair_counts, track_metrics


def test_pair_counts_are_unique_unordered_pairs() -> None:
    c = pair_counts([("A", "B"), ("B", "A"), ("A", "B"), ("A", "C")], [("B", "A")])
    assert (c["conflicts"], c["los"], c["conflict_events"], c["los_events"]) == (2, 1, 4, 1)
    assert c["ipr"] == pytest.approx(0.5)
    assert pair_counts([], [])["ipr"] is None


def test_track_metrics_straight_flight_has_no_extra_path() -> None:
    t = [0.0, 0.0, 10.0, 10.0]
    ids = ["A", "B", "A", "B"]
    lat = [0.0, 0.1, 0.0, 0.1]
    lon = [0.0, 0.0, 0.01, 0.01]
    m = track_metrics(t, ids, lat, lon, [0.0] * 4, [304.8] * 4)
    assert m["extra_path_m"] == pytest.approx(0.0, abs=1e-6)
    assert m["min_separation_m"] == pytest.approx(6_371_000.0 * math.radians(0.1), rel=1e-9)
