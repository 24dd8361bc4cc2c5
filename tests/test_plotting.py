"""Plotting and animation: every figure renders headless, with the expected labels."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

import uavtrack as ut
from uavtrack import plotting


@pytest.fixture(scope="module")
def hover_runs():
    return {c: ut.simulate(ut.presets.hover(controller=c, duration_s=6.0)) for c in ("gs-pd", "pd")}


@pytest.fixture(scope="module")
def circle_run():
    return ut.simulate(ut.presets.track_circle(duration_s=6.0))


def _rendered(fig) -> np.ndarray:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=50)
    plt.close(fig)
    buf.seek(0)
    image = plt.imread(buf)
    return image


def _labels(fig) -> set[str]:
    out = set()
    for ax in fig.axes:
        out.update({ax.get_xlabel(), ax.get_ylabel()})
        if hasattr(ax, "get_zlabel"):
            out.add(ax.get_zlabel())
    return out - {""}


def _assert_drawn(fig, expected_labels: set[str]) -> None:
    labels = _labels(fig)
    assert expected_labels <= labels, f"missing labels {expected_labels - labels}; have {labels}"
    image = _rendered(fig)
    assert image.shape[0] > 100
    assert image.shape[1] > 100
    assert image[..., :3].std() > 0.05  # something was drawn, not a blank canvas


def test_translation(hover_runs):
    fig = plotting.plot_translation(hover_runs["gs-pd"])
    _assert_drawn(fig, {"time (s)", "position (m, NED)", "velocity (m/s)"})


def test_rotation(hover_runs):
    fig = plotting.plot_rotation(hover_runs["gs-pd"])
    _assert_drawn(fig, {"time (s)", "attitude (deg)", "body rates (deg/s)"})


def test_centroid(hover_runs):
    fig = plotting.plot_centroid(hover_runs["pd"])
    assert "Fig. 9" in fig._suptitle.get_text()
    _assert_drawn(
        fig,
        {
            "virtual u (px, 0 = image centre)",
            "virtual n (px, 0 = image centre)",
            "distance from image centre (px)",
        },
    )


def test_controller_comparison(hover_runs):
    fig = plotting.plot_controller_comparison(hover_runs["gs-pd"], hover_runs["pd"])
    titles = {ax.get_title() for ax in fig.axes}
    assert {"GS-PD: position error", "PD: position error"} <= titles
    _assert_drawn(fig, {"UAV minus desired (m)", "attitude (deg)", "time (s)"})


def test_errors(hover_runs):
    fig = plotting.plot_errors({"GS-PD": hover_runs["gs-pd"], "PD": hover_runs["pd"]})
    assert len(fig.axes[0].get_lines()) == 2
    _assert_drawn(fig, {"x error (m)", "y error (m)", "e_h = h - z_d (m)", "time (s)"})


def test_imaging(hover_runs):
    runs = [hover_runs["gs-pd"], hover_runs["pd"]]
    fig = plotting.plot_imaging(runs, ["a", "b"], "imaging effect (Fig. 10)")
    assert len(fig.axes) == 2
    assert fig._suptitle.get_text() == "imaging effect (Fig. 10)"
    # one legend for all panels, in a readable size (it was x-small, 6.9 pt, inside each panel)
    assert len(fig.legends) == 1
    assert all(ax.get_legend() is None for ax in fig.axes)
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert texts == ["target outline", "observation circle (radius r, eq. 10)", "image border"]
    assert min(t.get_fontsize() for t in fig.legends[0].get_texts()) >= 10
    for ax, run in zip(fig.axes, runs):
        assert f"r = {run.radius_px[-1]:.1f} px" in ax.get_title()
    _assert_drawn(fig, {"virtual u (px, 0 = image centre)", "virtual n (px, 0 = image centre)"})


def test_trajectory_3d(circle_run):
    fig = plotting.plot_trajectory_3d(circle_run)
    _assert_drawn(fig, {"north (m)", "east (m)", "height (m)"})


def test_trajectory_3d_into_given_axes(circle_run):
    fig = plt.figure()
    ax = fig.add_subplot(projection="3d")
    assert plotting.plot_trajectory_3d(circle_run, ax=ax) is fig
    plt.close(fig)


def test_scenario_figures_names(hover_runs, circle_run):
    names = set(plotting.scenario_figures(hover_runs["gs-pd"], hover_runs["pd"]))
    assert names == {"translation", "rotation", "centroid", "errors", "comparison"}
    assert set(plotting.scenario_figures(hover_runs["pd"])) == {
        "translation",
        "rotation",
        "centroid",
        "errors",
    }
    moving = plotting.scenario_figures(circle_run)
    assert "trajectory_3d" in moving
    plt.close("all")


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_animation_is_a_playable_file(tmp_path, hover_runs, suffix):
    if suffix == ".mp4":
        pytest.importorskip("imageio_ffmpeg", reason="MP4 needs the anim extra: pip install 'uavtrack[anim]'")
    path = tmp_path / f"view{suffix}"
    result = hover_runs["gs-pd"]
    plotting.animate_camera(result, str(path), fps=10, speedup=2.0)
    expected_frames = len(range(0, len(result.t), 20))  # 2 s of simulation per 10 frames at 100 Hz
    if suffix == ".gif":
        from PIL import Image

        with Image.open(path) as im:
            assert im.n_frames == expected_frames
            first = np.asarray(im.convert("RGB")).copy()
            im.seek(im.n_frames - 1)
            last = np.asarray(im.convert("RGB"))
        assert not np.array_equal(first, last)  # the features moved
    else:
        import imageio_ffmpeg

        frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(path))
        assert frames == expected_frames
        assert seconds == pytest.approx(expected_frames / 10, abs=0.15)


def test_animation_rejects_bad_arguments(tmp_path, hover_runs):
    with pytest.raises(ValueError, match=r"path must end in \.gif or \.mp4"):
        plotting.animate_camera(hover_runs["gs-pd"], str(tmp_path / "x.avi"))
    with pytest.raises(ValueError, match="fps must be finite and > 0, got 0"):
        plotting.animate_camera(hover_runs["gs-pd"], str(tmp_path / "x.gif"), fps=0)


def test_body_rates_are_named_as_in_the_csv(hover_runs):
    from uavtrack.export import CSV_COLUMNS

    fig = plotting.plot_rotation(hover_runs["gs-pd"])
    rates_ax = fig.axes[1]
    names = [line.get_label().split()[0] for line in rates_ax.get_lines()]
    assert names == list(CSV_COLUMNS["body_rates"][1]) == ["p", "q", "r"]
    # and the lines are the body rates about X_b, Y_b, Z_b in that order (deg/s)
    for i, line in enumerate(rates_ax.get_lines()):
        np.testing.assert_allclose(line.get_ydata(), np.degrees(hover_runs["gs-pd"].body_rates[:, i]))
    plt.close(fig)


def test_fig8_states_that_its_delta_z_is_minus_e_h(hover_runs):
    gs, pd = hover_runs["gs-pd"], hover_runs["pd"]
    fig = plotting.plot_controller_comparison(gs, pd)
    assert "-e_h" in fig._suptitle.get_text()
    z_line = fig.axes[0].get_lines()[2]
    assert "-e_h" in z_line.get_label()
    # the plotted NED z error is minus the e_h = h - z_d that Figs. 13-17 plot
    np.testing.assert_allclose(z_line.get_ydata(), -gs.height_error, atol=1e-12)
    err = plotting.plot_errors({"GS-PD": gs})
    np.testing.assert_allclose(err.axes[2].get_lines()[0].get_ydata(), gs.height_error)
    plt.close("all")


def test_3d_figures_carry_their_paper_number(circle_run):
    fig = plotting.plot_trajectory_3d(circle_run)
    assert fig.axes[0].get_title().endswith("(Fig. 12)")
    plt.close(fig)


def test_save_figure_failing_midway_keeps_the_old_file(tmp_path, hover_runs, monkeypatch):
    path = tmp_path / "fig.png"
    fig = plotting.plot_translation(hover_runs["gs-pd"])
    plotting.save_figure(fig, path, dpi=40)
    before = path.read_bytes()
    assert before.startswith(b"\x89PNG")

    def failing_savefig(self, fname, **kwargs):
        with open(fname, "wb") as f:
            f.write(b"\x89PNG half a fi")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(type(fig), "savefig", failing_savefig)
    with pytest.raises(OSError, match="No space left"):
        plotting.save_figure(fig, path, dpi=40)
    plt.close(fig)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]  # no temporary file left


def test_animation_labels_its_pixel_origins_and_speed(tmp_path, hover_runs, monkeypatch):
    figures = []
    real_subplots = plt.subplots

    def keep(*args, **kwargs):
        fig, axes = real_subplots(*args, **kwargs)
        figures.append(fig)
        return fig, axes

    monkeypatch.setattr(plt, "subplots", keep)
    plotting.animate_camera(hover_runs["gs-pd"], str(tmp_path / "v.gif"), fps=10, speedup=4.0)
    (fig,) = figures
    real, virtual = fig.axes
    assert (real.get_xlabel(), real.get_ylabel()) == ("u (px, 0 = left edge)", "n (px, 0 = top edge)")
    assert virtual.get_xlabel() == "virtual u (px, 0 = image centre)"
    assert any("plays at 4x real time" in t.get_text() for t in fig.texts)
    from PIL import Image

    with Image.open(tmp_path / "v.gif") as im:
        assert im.info["duration"] == 100  # 10 frames per second
