"""`mjdmc run --plots`: the thesis' figure set, as real images."""

from pathlib import Path

import numpy as np
from matplotlib.image import imread

from mjdmc.cli import main
from mjdmc.plots import DPI, FIGSIZE, FIGURES
from mjdmc.sim.distances import pair_distances, surface_clearances

ROOT = Path(__file__).resolve().parents[1]


def test_plots_writes_every_figure_as_a_non_blank_image(tmp_path):
    out = tmp_path / "case4"
    assert main(["run", str(ROOT / "scenarios" / "thesis" / "case4.toml"), "--duration", "2", "--out", str(out),
                 "--plots", "--quiet"]) == 0
    height, width = FIGSIZE[1] * DPI, FIGSIZE[0] * DPI
    for name in FIGURES:
        image = imread(out / f"{name}.png")
        assert image.shape[:2] == (height, width), name
        gray = image[..., :3].mean(axis=2)
        assert gray.var() > 1e-3, name  # a blank (single colour) figure has variance 0
    assert sorted(p.stem for p in out.glob("*.png")) == sorted(FIGURES)


def test_without_plots_no_figures_are_written(tmp_path):
    out = tmp_path / "baseline"
    assert main(["run", str(ROOT / "scenarios" / "thesis" / "baseline.toml"), "--duration", "0.5", "--out", str(out),
                 "--quiet"]) == 0
    assert not list(out.glob("*.png"))


def test_distance_helpers():
    pos = np.zeros((1, 3, 3))
    pos[0, 1] = [3, 4, 0]
    pos[0, 2] = [0, 0, 2]
    d = pair_distances(pos, *np.triu_indices(3, k=1))
    np.testing.assert_allclose(d[0], [5, 2, np.sqrt(29)])
    c = surface_clearances(pos, np.array([[0, 0, 10.0]]), np.array([1.0]))
    np.testing.assert_allclose(c[0, :, 0], [9, np.sqrt(125) - 1, 7])
