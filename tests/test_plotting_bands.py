"""The band figures: a compass rose, a speed bar, both, and bands against time (Agg)."""

from __future__ import annotations

import pytest
from matplotlib.figure import Figure

from ptcot_opt import Aircraft, Encounter, ScenarioError, bands
from ptcot_opt.plotting_bands import (
    plot_bands,
    plot_bands_history,
    plot_bands_timeline,
    plot_speed_bands,
    plot_track_bands,
)

ENC = Encounter(
    Aircraft((-10_000, 10_000), (100, 0), 1000), Aircraft((0, 20_000), (0, -100), 1000), 300
)


def test_rose_bar_and_both(tmp_path):
    tb, sb = bands(ENC, "track"), bands(ENC, "speed")
    ax = plot_track_bands(tb)
    assert ax.name == "polar" and ax.get_title().startswith("Track bands")
    texts = [t.get_text() for t in ax.texts]
    assert "right 106.26°" in texts and "left 73.74°" in texts
    ax = plot_speed_bands(sb)
    assert "up 133.33" in [t.get_text() for t in ax.texts]
    fig = plot_bands(tb, sb, tmp_path / "both.png")
    assert isinstance(fig, Figure) and (tmp_path / "both.png").stat().st_size > 5_000
    assert isinstance(plot_bands(speed=sb), Figure)


def test_timeline(tmp_path):
    ts = [0.0, 20.0, 40.0]
    tr = [bands(ENC, "track", t=t) for t in ts]
    sp = [bands(ENC, "speed", t=t) for t in ts]
    ax = plot_bands_timeline(ts, tr)
    assert ax.get_ylim() == (0.0, 360.0)
    plot_bands_history(ts, tr, sp, tmp_path / "h.png")
    assert (tmp_path / "h.png").exists()


def test_wrong_inputs_are_named():
    tb, sb = bands(ENC, "track"), bands(ENC, "speed")
    with pytest.raises(ScenarioError, match="expected track bands"):
        plot_track_bands(sb)
    with pytest.raises(ScenarioError, match="polar"):
        plot_track_bands(tb, Figure().add_subplot())
    with pytest.raises(ScenarioError, match="track bands, speed bands or both"):
        plot_bands()
    with pytest.raises(ScenarioError, match="one Bands per time"):
        plot_bands_timeline([0.0], [])
