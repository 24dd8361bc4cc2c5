"""Figures of the paper from simulation results. The only module that imports matplotlib.

Every function returns the matplotlib Figure; those that draw into a single axes accept
``ax=`` to draw into an existing one. Angles are shown in degrees, everything else in SI
units or pixels, as labelled. Files are written through :func:`save_figure` and
:func:`animate_camera`, both atomic (``uavtrack._io``).

Pixels: real-image coordinates ``(u, n)`` have their origin at the image's top-left corner,
u along body X (forward), n along body Y (right), the principal point at (u0, n0) = (80, 60)
for the paper's 160 x 120 camera. Virtual-image coordinates and the centroid are measured
from the principal point (0 = image centre). The axis labels say which.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from uavtrack._io import atomic_path
from uavtrack.analysis import position_errors
from uavtrack.simulation import SimulationResult

AXIS_LABELS = ("x", "y", "z")
BODY_RATE_NAMES = ("p", "q", "r")
"""Body rates about X_b, Y_b, Z_b (roll, pitch, yaw rate): the same names as the CSV columns."""
REAL_U_LABEL, REAL_N_LABEL = "u (px, 0 = left edge)", "n (px, 0 = top edge)"
VIRTUAL_U_LABEL, VIRTUAL_N_LABEL = "virtual u (px, 0 = image centre)", "virtual n (px, 0 = image centre)"
FIGURE_NUMBERS_3D = {"circle": 12, "s": 14, "line": 16}
"""The paper's 3-D trajectory figure of each tracking path."""


def _pyplot() -> Any:
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            import matplotlib.pyplot as plt
        except ImportError:  # pragma: no cover - headless fallback
            matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _figure(nrows: int, ncols: int, **kwargs: Any) -> tuple[Any, np.ndarray]:
    plt = _pyplot()
    fig, axes = plt.subplots(nrows, ncols, squeeze=False, constrained_layout=True, **kwargs)
    return fig, axes


def _title(result: SimulationResult) -> str:
    s = result.scenario
    return f"{s.name} ({s.controller.upper()})"


def save_figure(fig: Any, path: Any, dpi: int = 100) -> Any:
    """Write ``fig`` to ``path`` (format from the suffix) under a temporary name renamed into
    place, so that a failed write leaves any previous file as it was. Returns ``path``."""
    from pathlib import Path

    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=path.suffix[1:].lower() or "png")
    return path


def plot_translation(result: SimulationResult) -> Any:
    """Fig. 5: UAV and target positions and the UAV velocity over time (NED)."""
    fig, axes = _figure(2, 1, figsize=(8, 6), sharex=True)
    ax_p, ax_v = axes[:, 0]
    for i, name in enumerate(AXIS_LABELS):
        (line,) = ax_p.plot(result.t, result.position[:, i], label=f"UAV {name}")
        desired = result.target_position[:, i] if i < 2 else np.full_like(result.t, -result.desired_height)
        ax_p.plot(result.t, desired, "--", color=line.get_color(), lw=1, label=f"desired {name}")
        ax_v.plot(result.t, result.velocity[:, i], label=f"v{name}")
    ax_p.set_ylabel("position (m, NED)")
    ax_v.set_ylabel("velocity (m/s)")
    ax_v.set_xlabel("time (s)")
    ax_p.legend(ncol=3, fontsize="small")
    ax_v.legend(ncol=3, fontsize="small")
    ax_p.set_title(f"{_title(result)}: translation (Fig. 5)")
    for ax in (ax_p, ax_v):
        ax.grid(True, alpha=0.3)
    return fig


def plot_rotation(result: SimulationResult) -> Any:
    """Fig. 6: attitude (with its command) and body rates over time."""
    fig, axes = _figure(2, 1, figsize=(8, 6), sharex=True)
    ax_a, ax_w = axes[:, 0]
    for i, name in enumerate(("roll", "pitch", "yaw")):
        (line,) = ax_a.plot(result.t, np.degrees(result.attitude[:, i]), label=name)
        ax_a.plot(
            result.t,
            np.degrees(result.attitude_cmd[:, i]),
            "--",
            color=line.get_color(),
            lw=1,
            label=f"{name} cmd",
        )
        ax_w.plot(result.t, np.degrees(result.body_rates[:, i]), label=f"{BODY_RATE_NAMES[i]} ({name} rate)")
    ax_a.set_ylabel("attitude (deg)")
    ax_w.set_ylabel("body rates (deg/s)")
    ax_w.set_xlabel("time (s)")
    ax_a.legend(ncol=3, fontsize="small")
    ax_w.legend(ncol=3, fontsize="small")
    ax_a.set_title(f"{_title(result)}: rotation (Fig. 6)")
    for ax in (ax_a, ax_w):
        ax.grid(True, alpha=0.3)
    return fig


def plot_centroid(result: SimulationResult) -> Any:
    """Fig. 7/9: (a) the target centroid's path on the virtual image plane and (b) its
    distance from the image centre over time."""
    fig, axes = _figure(1, 2, figsize=(11, 4.5))
    ax_img, ax_dev = axes[0]
    s = result.scenario
    half_w, half_h = s.width_px / 2, s.height_px / 2
    ax_img.add_patch(
        _pyplot().Rectangle((-half_w, -half_h), s.width_px, s.height_px, fill=False, ls=":", color="gray")
    )
    c = result.centroid_px
    ax_img.plot(c[:, 0], c[:, 1], lw=1)
    ax_img.plot(c[0, 0], c[0, 1], "o", label="start")
    ax_img.plot(c[-1, 0], c[-1, 1], "s", label="end")
    ax_img.plot(0, 0, "k+", ms=12, label="image centre")
    ax_img.set_xlabel(VIRTUAL_U_LABEL)
    ax_img.set_ylabel(VIRTUAL_N_LABEL)
    ax_img.set_aspect("equal", adjustable="datalim")
    ax_img.invert_yaxis()
    ax_img.legend(fontsize="small")
    ax_img.set_title("(a) centroid on the virtual image")
    ax_dev.plot(result.t, np.linalg.norm(c, axis=1))
    ax_dev.set_xlabel("time (s)")
    ax_dev.set_ylabel("distance from image centre (px)")
    ax_dev.set_title("(b) centroid deviation")
    ax_dev.grid(True, alpha=0.3)
    fig.suptitle(f"{_title(result)}: target centroid (Fig. {'7' if s.controller == 'gs-pd' else '9'})")
    return fig


def plot_errors(results: Mapping[str, SimulationResult], title: str = "position error") -> Any:
    """Fig. 8/13/15/17: the true error (x, y horizontal, z = e_h) over time for several runs,
    e.g. ``{"GS-PD": r1, "PD": r2}``."""
    fig, axes = _figure(3, 1, figsize=(8, 7), sharex=True)
    for label, result in results.items():
        err = position_errors(result)
        for i in range(3):
            axes[i, 0].plot(result.t, err[:, i], label=label, lw=1)
    for i, name in enumerate(("x error (m)", "y error (m)", "e_h = h - z_d (m)")):
        axes[i, 0].set_ylabel(name)
        axes[i, 0].grid(True, alpha=0.3)
    axes[0, 0].legend()
    axes[-1, 0].set_xlabel("time (s)")
    axes[0, 0].set_title(title)
    return fig


def plot_controller_comparison(gs_pd: SimulationResult, pd: SimulationResult) -> Any:
    """Fig. 8: the PD baseline's position and attitude time histories beside GS-PD's.

    The position error is UAV minus desired in NED, so its z component is
    Δz = z - z_desired = -(h - z_d) = -e_h: positive when the UAV is too low, the opposite
    sign of e_h in Figs. 13, 15 and 17 (:func:`plot_errors`); the legend and the title say so."""
    fig, axes = _figure(2, 2, figsize=(12, 6.5), sharex=True, sharey="row")
    legend = {"x": "$\\Delta x$", "y": "$\\Delta y$", "z": "$\\Delta z = -e_h$ (NED, down)"}
    for col, (label, result) in enumerate((("GS-PD", gs_pd), ("PD", pd))):
        ax_p, ax_a = axes[0, col], axes[1, col]
        for i, name in enumerate(AXIS_LABELS):
            ax_p.plot(result.t, result.rel_position_true[:, i], label=legend[name])
        for i, name in enumerate(("roll", "pitch", "yaw")):
            ax_a.plot(result.t, np.degrees(result.attitude[:, i]), label=name)
        ax_p.set_title(f"{label}: position error")
        ax_a.set_title(f"{label}: attitude")
        ax_a.set_xlabel("time (s)")
        for ax in (ax_p, ax_a):
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize="small", ncol=3)
    axes[0, 0].set_ylabel("UAV minus desired (m)")
    axes[1, 0].set_ylabel("attitude (deg)")
    fig.suptitle(
        f"{gs_pd.scenario.name}: GS-PD and the PD baseline (Fig. 8); "
        "$\\Delta z$ is NED (down), $\\Delta z = -e_h$ of Figs. 13-17"
    )
    return fig


def plot_imaging(
    results: Sequence[SimulationResult], labels: Sequence[str] | None = None, title: str | None = None
) -> Any:
    """Fig. 10/11: the target's outline on the virtual image at the end of each run, with the
    observation circle of radius r (eq. 10) around its centroid. ``title`` (e.g. with the
    figure number) goes above the panels; one legend below them serves all."""
    labels = list(labels) if labels is not None else [r.scenario.name for r in results]
    fig, axes = _figure(1, len(results), figsize=(4 * len(results), 4.4))
    for ax, result, label in zip(axes[0], results, labels):
        s = result.scenario
        v = result.virtual_features_px[-1]
        closed = np.vstack([v, v[:1]])
        ax.plot(closed[:, 0], closed[:, 1], "o-", color="C0", label="target outline")
        centre = result.centroid_px[-1]
        theta = np.linspace(0, 2 * np.pi, 200)
        r = result.radius_px[-1]
        ax.plot(
            centre[0] + r * np.cos(theta),
            centre[1] + r * np.sin(theta),
            "--",
            color="C1",
            label="observation circle (radius r, eq. 10)",
        )
        ax.add_patch(
            _pyplot().Rectangle(
                (-s.width_px / 2, -s.height_px / 2), s.width_px, s.height_px, fill=False, color="gray"
            )
        )
        ax.set_xlim(-s.width_px / 2 - 5, s.width_px / 2 + 5)
        ax.set_ylim(s.height_px / 2 + 5, -s.height_px / 2 - 5)
        ax.set_aspect("equal")
        ax.set_xlabel(VIRTUAL_U_LABEL)
        ax.set_ylabel(VIRTUAL_N_LABEL)
        ax.set_title(f"{label}\nh = {-result.position[-1, 2]:.3f} m, r = {r:.1f} px")
    handles, names = axes[0, 0].get_legend_handles_labels()
    image = _pyplot().Rectangle((0, 0), 1, 1, fill=False, color="gray")
    try:  # matplotlib >= 3.7 places it outside the panels under constrained layout
        fig.legend([*handles, image], [*names, "image border"], loc="outside lower center", ncol=3)
    except ValueError:  # older matplotlib: inside the figure, at the bottom
        fig.legend([*handles, image], [*names, "image border"], loc="lower center", ncol=3)
    if title:
        fig.suptitle(title)
    return fig


def plot_trajectory_3d(result: SimulationResult, ax: Any = None) -> Any:
    """Fig. 12/14/16: the UAV's and the target's paths in 3-D (height up); the title carries
    the paper's figure number of the target's path."""
    plt = _pyplot()
    if ax is None:
        fig = plt.figure(figsize=(7, 6), constrained_layout=True)
        ax = fig.add_subplot(projection="3d")
    else:
        fig = ax.figure
    p, tp = result.position, result.target_position
    ax.plot(p[:, 0], p[:, 1], -p[:, 2], label="UAV")
    ax.plot(tp[:, 0], tp[:, 1], -tp[:, 2], label="target")
    ax.scatter(*p[0, :2], -p[0, 2], marker="o", label="UAV start")
    ax.set_xlabel("north (m)")
    ax.set_ylabel("east (m)")
    ax.set_zlabel("height (m)")
    number = FIGURE_NUMBERS_3D.get(result.scenario.target_path)
    ax.set_title(f"{_title(result)}: 3-D trajectories" + (f" (Fig. {number})" if number else ""))
    ax.legend()
    return fig


def animate_camera(
    result: SimulationResult, path: str, fps: float = 15.0, speedup: float = 2.0, dpi: int = 80
) -> str:
    """Write an animation of the camera's view: the real image (left) and the virtual image
    (right) with the features, their centroid and the observation circle. GIF through Pillow
    (a matplotlib dependency); MP4 through the ffmpeg binary of ``imageio-ffmpeg`` (install
    ``uavtrack[anim]``).

    Playback: ``fps`` frames per second of video, each frame ``speedup / fps`` simulated
    seconds apart, so the video plays at ``speedup`` times real time (the default: 2x, a 20 s
    run in 10 s); the title of every frame says so. Pixels: the real panel has its origin at
    the image's top-left corner, the virtual panel at the image centre (principal point); the
    axis labels say which. Written atomically (``uavtrack._io``). Returns ``path``."""
    plt = _pyplot()
    suffix = _animation_format(path, fps, speedup)
    step = max(1, round(speedup / (fps * (result.t[1] - result.t[0])))) if len(result.t) > 1 else 1
    fig, draw = _camera_figure(plt, result, speedup)
    images = _blit_frames(fig, draw, range(0, len(result.t), step), dpi)
    plt.close(fig)
    _write_animation(images, path, suffix, fps)
    return path


def _animation_format(path: str, fps: float, speedup: float) -> str:
    """Check the arguments of :func:`animate_camera`; the file's suffix (".gif" or ".mp4")."""
    from pathlib import Path

    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be finite and > 0, got {fps}")
    if not (np.isfinite(speedup) and speedup > 0):
        raise ValueError(f"speedup must be finite and > 0, got {speedup}")
    suffix = Path(path).suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"path must end in .gif or .mp4, got {path!r}")
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise ImportError(
                "MP4 output needs imageio-ffmpeg: pip install 'uavtrack[anim]'", name="imageio_ffmpeg"
            ) from None
    return suffix


def _camera_figure(
    plt: Any, result: SimulationResult, speedup: float
) -> tuple[Any, Callable[[int], tuple[Any, ...]]]:
    """The figure of :func:`animate_camera` (real and virtual image panels), and a function
    that sets its moving artists to sample k and returns them."""
    s = result.scenario
    fig, (ax_real, ax_virt) = plt.subplots(1, 2, figsize=(9, 3.8))
    for ax, title, (lo_u, lo_n), (u_label, n_label) in (
        (ax_real, "real image", (0.0, 0.0), (REAL_U_LABEL, REAL_N_LABEL)),
        (
            ax_virt,
            "virtual image (roll/pitch removed)",
            (-s.u0_px, -s.n0_px),
            (VIRTUAL_U_LABEL, VIRTUAL_N_LABEL),
        ),
    ):
        ax.add_patch(plt.Rectangle((lo_u, lo_n), s.width_px, s.height_px, fill=False, color="gray"))
        ax.set_xlim(lo_u - 0.5 * s.width_px, lo_u + 1.5 * s.width_px)
        ax.set_ylim(lo_n + 1.5 * s.height_px, lo_n - 0.5 * s.height_px)
        ax.set_aspect("equal")
        ax.set_xlabel(u_label)
        ax.set_ylabel(n_label)
        ax.set_title(title)
    (real_pts,) = ax_real.plot([], [], "o-", color="C0")
    (virt_pts,) = ax_virt.plot([], [], "o-", color="C0", label="features")
    (centroid,) = ax_virt.plot([], [], "x", color="C3", ms=10, label="centroid")
    (circle,) = ax_virt.plot([], [], "--", color="C2", label="observation circle")
    ax_virt.plot(0, 0, "k+", ms=10)
    ax_virt.legend(fontsize="x-small", loc="lower right")
    fig.tight_layout(rect=(0, 0, 1, 0.92))  # once: a per-frame layout would dominate the cost
    stamp = fig.text(0.5, 0.96, "", ha="center", va="center")
    theta = np.linspace(0, 2 * np.pi, 100)

    def draw(k: int) -> tuple[Any, ...]:
        real = result.features_px[k]
        virt = result.virtual_features_px[k]
        real_pts.set_data(np.append(real[:, 0], real[0, 0]), np.append(real[:, 1], real[0, 1]))
        virt_pts.set_data(np.append(virt[:, 0], virt[0, 0]), np.append(virt[:, 1], virt[0, 1]))
        c, r = result.centroid_px[k], result.radius_px[k]
        centroid.set_data([c[0]], [c[1]])
        circle.set_data(c[0] + r * np.cos(theta), c[1] + r * np.sin(theta))
        stamp.set_text(
            f"{_title(result)}   t = {result.t[k]:5.2f} s   h = {-result.position[k, 2]:.2f} m   "
            f"(plays at {speedup:g}x real time)"
        )
        return real_pts, virt_pts, centroid, circle, stamp

    return fig, draw


def _blit_frames(
    fig: Any, draw: Callable[[int], tuple[Any, ...]], frames: Iterable[int], dpi: int
) -> list[np.ndarray]:
    """RGB images (H, W, 3) of ``fig`` at samples ``frames``. Blitting: the static axes are
    rendered once; each frame redraws only the moving artists."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    fig.set_dpi(dpi)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in frames:
        canvas.restore_region(background)
        for artist in draw(k):
            fig.draw_artist(artist)
        images.append(np.asarray(canvas.buffer_rgba())[..., :3].copy())
    return images


def _write_animation(images: list[np.ndarray], path: str, suffix: str, fps: float) -> None:
    """Write ``images`` at ``fps`` as a GIF (Pillow) or an MP4 (imageio-ffmpeg), atomically."""
    with atomic_path(path) as tmp:
        if suffix == ".gif":
            from PIL import Image

            pil = [Image.fromarray(im).quantize(colors=64, method=Image.Quantize.MEDIANCUT) for im in images]
            pil[0].save(
                tmp, format="GIF", save_all=True, append_images=pil[1:], duration=round(1000 / fps), loop=0
            )
        else:
            import imageio_ffmpeg

            height, width = images[0].shape[:2]
            writer = imageio_ffmpeg.write_frames(
                str(tmp), (width, height), fps=fps, macro_block_size=1, pix_fmt_out="yuv420p", quality=7
            )
            writer.send(None)
            for im in images:
                writer.send(np.ascontiguousarray(im).tobytes())
            writer.close()


def scenario_figures(result: SimulationResult, baseline: SimulationResult | None = None) -> dict[str, Any]:
    """The figures of one run, named for saving: {"translation", "rotation", "centroid",
    "errors", and "trajectory_3d" for moving targets}. With a ``baseline`` (e.g. the PD run),
    "errors" shows both runs and "comparison" (Fig. 8's layout) sets them side by side;
    ``uavtrack run --plot`` also writes the baseline's own figures."""
    figures = {
        "translation": plot_translation(result),
        "rotation": plot_rotation(result),
        "centroid": plot_centroid(result),
    }
    runs = {result.scenario.controller.upper(): result}
    if baseline is not None:
        runs[baseline.scenario.controller.upper()] = baseline
    figures["errors"] = plot_errors(runs, title=f"{result.scenario.name}: position error")
    if baseline is not None:
        gs_pd, pd = (result, baseline) if result.scenario.controller == "gs-pd" else (baseline, result)
        figures["comparison"] = plot_controller_comparison(gs_pd, pd)
    if result.scenario.target_path != "static":
        figures["trajectory_3d"] = plot_trajectory_3d(result)
    return figures
