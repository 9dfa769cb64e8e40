"""``sim.figures``: the figures and the animation of a run."""

from __future__ import annotations

from ptcot_opt.sim import simulate, super_ring
from ptcot_opt.sim.figures import animate, write_figures
from ptcot_opt.sim.metrics import evaluate


def test_figures(tmp_path):
    res = simulate(super_ring(3), "none", duration=600, cd_dt=5.0)
    m = evaluate(res)
    paths = write_figures(tmp_path, res, m)
    assert [p.name for p in paths] == ["traffic.png", "separation.png"]
    assert all(p.stat().st_size > 1000 for p in paths)
    gif = animate(res, tmp_path / "t.gif", m, frames=3)
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames == 3
