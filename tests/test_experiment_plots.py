"""ibsr.plots writes real PNG figures of the promised size with something drawn in them."""

import os
import subprocess
import sys

import matplotlib.image as mpimg
import numpy as np

from ibsr import plots


def read_png(path):
    assert path.exists() and path.stat().st_size > 5000
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    return img


def non_white_fraction(img):
    return float((img[..., :3].min(axis=2) < 0.95).mean())


def band(e, s, level):
    m = np.full((e, s), level, dtype=float) + np.linspace(0, 1, s)
    return plots.Band(m, m - 0.2, m + 0.2)


def test_mean_average_reward_figure(tmp_path):
    p = plots.plot_mean_average_reward(
        {"q-sr": band(3, 5000, -1.0), "tosl-ibsr": band(3, 5000, 1.0)},
        tmp_path / "a.png",
        title="t",
        steps_per_episode=5000,
    )
    img = read_png(p)
    assert img.shape[:2] == (int(4.2 * 120), 9 * 120)
    assert non_white_fraction(img) > 0.02
    # The learners' colours are both in the picture (red for q-sr, green for tosl-ibsr).
    rgb = img[..., :3]
    red = (rgb[..., 0] > 0.7) & (rgb[..., 1] < 0.35) & (rgb[..., 2] < 0.35)
    green = (rgb[..., 1] > 0.45) & (rgb[..., 0] < 0.35) & (rgb[..., 2] < 0.35)
    assert red.sum() > 200 and green.sum() > 200


def test_episode_curves_and_summary_figures(tmp_path):
    read_png(plots.plot_episode_curves(band(6, 100, 0.0), tmp_path / "e.png", title="t"))
    entry = {"mean": 0.5, "ci95": [0.25, 0.75]}
    none = {"mean": None, "ci95": [None, None]}
    per_episode = {
        "q-sr": {"final_average_reward": [entry] * 6, "success_rate": [entry] * 5 + [none]},
        "tosl-ibsr": {"final_average_reward": [entry] * 6, "success_rate": [entry] * 6},
    }
    read_png(plots.plot_episode_summary(per_episode, tmp_path / "s.png", title="t"))


def test_trajectory_figure_draws_the_walls(tmp_path):
    scene = plots.SceneGeometry(
        name="box",
        size=(4.0, 4.0),
        walls=(plots.Wall((2.0, 2.0), (0.1, 2.0), 0.0), plots.Wall((1.0, 3.0), (1.0, 0.1), 0.3)),
        start=(0.5, 0.5),
        goal=(3.5, 3.5),
        goal_radius=0.5,
        cell_size=0.5,
    )
    traj = np.column_stack([np.linspace(0.5, 3.5, 300), np.linspace(0.5, 3.5, 300) ** 1.1])
    img = read_png(
        plots.plot_trajectories(scene, {"tosl-ibsr": traj}, tmp_path / "t.png", title="t")
    )
    dark = (img[..., :3].max(axis=2) < 0.3).mean()
    assert dark > 0.002  # walls (grey 0.25) and the border are drawn


def test_wall_corners_are_rotated_about_the_centre():
    c = plots.Wall((1.0, 2.0), (2.0, 0.0), np.pi / 2).corners()
    # A 2 m long segment along x, turned by 90°, runs along y through the centre.
    assert np.allclose(sorted(c[:, 1]), [1.0, 1.0, 3.0, 3.0])
    assert np.allclose(c[:, 0], 1.0)


def test_sensitivity_figure_one_line_per_other_combination(tmp_path):
    rows = []
    for w in (0, 1, 5, 20):
        for sel in ("sample", "argmax"):
            s = {"mean": w / 10, "ci95": [w / 10 - 0.1, w / 10 + 0.1]}
            rows.append(
                {
                    "scene": "maze4x4",
                    "params": {"heuristic_weight": w, "selection": sel},
                    "mean_average_reward": s,
                    "success_rate": s,
                }
            )
    read_png(plots.plot_sensitivity(rows, "heuristic_weight", tmp_path / "w.png"))
    read_png(plots.plot_sensitivity(rows, "selection", tmp_path / "s.png"))


def test_factor_effects_figure_one_panel_per_factor_and_a_line_per_learner(tmp_path):
    def summaries(values):
        return [
            {"mean": None, "ci95": [None, None]}
            if v is None
            else {"mean": v, "ci95": [v - 0.1, v + 0.1]}
            for v in values
        ]

    panels = {
        "noise": plots.FactorPanel(
            "noise",
            ("0", "0.01", "0.1"),
            {"q-sr": summaries([1.0, 0.8, 0.5]), "tosl-ibsr": summaries([1.0, 0.9, None])},
        ),
        "density": plots.FactorPanel(
            "density",
            ("0.1", "0.3"),
            {"q-sr": summaries([1.0, 0.6]), "tosl-ibsr": summaries([1.0, 1.0])},
        ),
    }
    img = read_png(
        plots.plot_factor_effects(
            panels, tmp_path / "f.png", ylabel="success", title="t", unit_interval=True
        )
    )
    # A panel without a value (say, the localisation error of the truth) is drawn empty.
    nothing = plots.FactorPanel("truth", ("a", "b"), {"q-sr": summaries([None, None])})
    read_png(
        plots.plot_factor_effects(
            {**panels, "truth": nothing},
            tmp_path / "g.png",
            ylabel="m",
            title="t",
            empty="not estimated",
        )
    )
    # Two panels of 3.6 inches and a margin, at the module's 120 dpi.
    assert img.shape[:2] == (int(3.8 * 120), int((3.6 * 2 + 0.6) * 120))
    rgb = img[..., :3]
    red = (rgb[..., 0] > 0.7) & (rgb[..., 1] < 0.35) & (rgb[..., 2] < 0.35)
    green = (rgb[..., 1] > 0.45) & (rgb[..., 0] < 0.35) & (rgb[..., 2] < 0.35)
    # Both learners are drawn in both panels (the left and right halves of the figure).
    half = rgb.shape[1] // 2
    for colour in (red, green):
        assert colour[:, :half].sum() > 50 and colour[:, half:].sum() > 50


def test_long_curves_are_thinned_but_keep_both_ends():
    idx = plots._thin(21600)
    assert len(idx) <= plots.MAX_PLOTTED_POINTS
    assert idx[0] == 0 and idx[-1] == 21599
    assert np.all(np.diff(idx) > 0)
    assert plots._thin(10).tolist() == list(range(10))


def test_sort_key_orders_numbers_numerically_then_text():
    values = ["sample", 20, 1.5, "argmax", 0, 5]
    assert sorted(values, key=plots._sort_key) == [0, 1.5, 5, 20, "argmax", "sample"]


def test_importing_the_figures_leaves_matplotlibs_backend_and_pyplot_alone():
    code = (
        "import sys, matplotlib; import ibsr.experiment, ibsr.plots; "
        "print(matplotlib.rcParams._get_backend_or_none(), 'matplotlib.pyplot' in sys.modules)"
    )
    env = {**os.environ, "MPLBACKEND": "TkAgg"}
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert r.stdout.split() == ["TkAgg", "False"]
