"""plotting: the figures are produced, non-empty, with the expected artists."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ptcot_opt import ScenarioError, avoid, scenarios
from ptcot_opt.plotting import (
    as_plan_dict,
    plot_heading_sweep,
    plot_plan,
    plot_plane,
    plot_separation,
    separation,
)
from ptcot_opt.suites import zones_suite

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def case1():
    enc = scenarios.thesis("5.1", 1)
    return enc, avoid(enc, "thesis-position"), avoid(enc, "thesis-position-smooth", repair=True)


def test_plot_plan_writes_a_png(tmp_path, case1):
    enc, dog, _ = case1
    out = tmp_path / "c1.png"
    fig = plot_plan(enc, dog, out)
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    data = out.read_bytes()
    assert data.startswith(PNG) and len(data) > 20_000
    sep_ax, plane_ax = fig.axes
    # separation: nominal + plan + the minimum-separation line at rU + rT
    ys = [line.get_ydata() for line in sep_ax.get_lines()]
    assert any(np.allclose(y, 2000.0) for y in ys)
    assert any("thesis-position (feasible" in t.get_text() for t in sep_ax.get_legend().texts)
    # plane: UAV + target circles at U1, U'2, U'3, U'4; control points labelled
    circles = [p for p in plane_ax.patches if isinstance(p, Circle)]
    assert len(circles) == 8
    assert {c.get_radius() for c in circles} == {1.0}  # km
    labels = {t.get_text() for t in plane_ax.texts}
    assert {"U1", "U'2", "U'3", "U'4", "Initial point (U0)", "Reach point (U'5)"} <= labels


def test_separation_curve_matches_the_certificate(case1):
    enc, dog, _ = case1
    t = np.linspace(0, enc.horizon, 30001)
    d = separation(enc, dog.trajectory, t)
    assert d.min() == pytest.approx(dog.min_separation, abs=0.5)
    nominal = separation(enc, enc.nominal(), t)
    assert nominal.min() == pytest.approx(0.0, abs=1e-6)


def test_plans_as_list_dict_and_spline_polygon(tmp_path, case1):
    enc, dog, smooth = case1
    assert list(as_plan_dict(dog)) == ["thesis-position"]
    assert list(as_plan_dict([dog, dog])) == ["thesis-position", "thesis-position (2)"]
    assert list(as_plan_dict({"a": dog, "b": smooth})) == ["a", "b"]
    ax = plot_plane(enc, {"dog-leg": dog, "B-spline": smooth})
    legend = [t.get_text() for t in ax.get_legend().texts]
    assert "B-spline control polygon" in legend
    ax2 = plot_separation(enc, [dog, smooth], ymax=None)
    assert len(ax2.get_lines()) == 1 + 2 + 2 + 1  # nominal, 2 plans, 2 minima, R line
    assert ax2.get_ylim()[1] > 20_000
    for bad in (3, ["x"], {"a": 1}):
        with pytest.raises(ScenarioError, match="plans"):
            as_plan_dict(bad)  # type: ignore[arg-type]


def test_nominal_only_shows_the_conflict(tmp_path):
    enc = scenarios.thesis("5.1", 2)
    fig = plot_plan(enc, None, tmp_path / "nominal.png")
    plane = fig.axes[1]
    assert len([p for p in plane.patches if isinstance(p, Circle)]) == 6
    texts = [t.get_text() for t in plane.get_legend().texts]
    assert any(t.startswith("Point 1 (t_in): t = 87.98") for t in texts)


def test_heading_sweep(tmp_path):
    enc = scenarios.thesis("5.1", 1)
    ax = plot_heading_sweep(enc, (-45, 45))
    texts = [t.get_text() for t in ax.get_legend().texts]
    assert any("Δθ = -45°: t1 = 22.77 s" in t for t in texts)
    assert any("Δθ = +45°: t1 = 63.04 s" in t for t in texts)
    out = tmp_path / "sweep.png"
    ax.figure.savefig(out)
    assert out.read_bytes().startswith(PNG)
    with pytest.raises(ScenarioError, match="deltas_deg"):
        plot_heading_sweep(enc, (0,))


def test_situation_figure_draws_every_hazard(tmp_path) -> None:
    sit = zones_suite()[-1]
    fig = plot_plan(sit, None, tmp_path / "mixed.png")
    assert (tmp_path / "mixed.png").stat().st_size > 10_000
    plane = fig.axes[1]
    texts = {t.get_text() for t in plane.texts}
    for name in sit.hazard_names:
        assert name in texts or any(t.startswith(f"{name}:") for t in texts)
    # two zones filled, and one closest-approach circle per hazard (plus intruder circles)
    assert len(plane.patches) >= 2 + sit.n_hazards
