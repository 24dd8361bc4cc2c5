"""Regenerate the paper's whole figure set (Figs. 5-17) from fresh simulations."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from uavtrack import presets, simulation
from uavtrack.analysis import RunNotOkError
from uavtrack.simulation import SimulationResult

# Each entry: file stem -> (description, function of the run cache returning a Figure).
Builder = Callable[[Callable[[str, str], SimulationResult]], Any]


def _imaging_runs(run: Callable[[str, str], SimulationResult], target: str) -> list[SimulationResult]:
    return [run(f"imaging:{criterion}:{target}", "gs-pd") for criterion in ("constant", "sigma1", "sigma08")]


def _figure_table() -> dict[str, tuple[str, Builder]]:
    from uavtrack import plotting as p

    labels = ("constant height", "sigma = 1", "sigma = 0.8")
    return {
        "fig05_hover_translation": (
            "hover, GS-PD: position and velocity",
            lambda r: p.plot_translation(r("hover", "gs-pd")),
        ),
        "fig06_hover_rotation": (
            "hover, GS-PD: attitude and body rates",
            lambda r: p.plot_rotation(r("hover", "gs-pd")),
        ),
        "fig07_hover_centroid_gspd": (
            "hover, GS-PD: image centroid",
            lambda r: p.plot_centroid(r("hover", "gs-pd")),
        ),
        "fig08_hover_pd_vs_gspd": (
            "hover: PD time histories beside GS-PD",
            lambda r: p.plot_controller_comparison(r("hover", "gs-pd"), r("hover", "pd")),
        ),
        "fig09_hover_centroid_pd": ("hover, PD: image centroid", lambda r: p.plot_centroid(r("hover", "pd"))),
        "fig10_imaging_rectangle": (
            "imaging effect, rectangle",
            lambda r: p.plot_imaging(
                _imaging_runs(r, "rectangle"), labels, "imaging effect, rectangle (Fig. 10)"
            ),
        ),
        "fig11_imaging_irregular": (
            "imaging effect, irregular target",
            lambda r: p.plot_imaging(
                _imaging_runs(r, "irregular"), labels, "imaging effect, irregular target (Fig. 11)"
            ),
        ),
        "fig12_circle_3d": (
            "circle tracking, 3-D",
            lambda r: p.plot_trajectory_3d(r("track-circle", "gs-pd")),
        ),
        "fig13_circle_errors": (
            "circle tracking: error, both controllers",
            lambda r: p.plot_errors(
                {"GS-PD": r("track-circle", "gs-pd"), "PD": r("track-circle", "pd")},
                "circle tracking: position error (Fig. 13)",
            ),
        ),
        "fig14_s_3d": ("S-path tracking, 3-D", lambda r: p.plot_trajectory_3d(r("track-s", "gs-pd"))),
        "fig15_s_errors": (
            "S-path tracking: error, both controllers",
            lambda r: p.plot_errors(
                {"GS-PD": r("track-s", "gs-pd"), "PD": r("track-s", "pd")},
                "S-path tracking: position error (Fig. 15)",
            ),
        ),
        "fig16_line_3d": ("line tracking, 3-D", lambda r: p.plot_trajectory_3d(r("track-line", "gs-pd"))),
        "fig17_line_errors": (
            "line tracking: error, both controllers",
            lambda r: p.plot_errors(
                {"GS-PD": r("track-line", "gs-pd"), "PD": r("track-line", "pd")},
                "line tracking: position error (Fig. 17)",
            ),
        ),
    }


def _scenario(key: str, controller: str) -> Any:
    if key.startswith("imaging:"):
        _, criterion, target = key.split(":")
        return presets.imaging(criterion, target, controller=controller, duration_s=30.0)
    return presets.get(key, controller=controller)


def generate(directory: str | Path, dpi: int = 100, progress: bool | None = None) -> list[Path]:
    """Simulate every scenario both controllers need and write Figs. 5-17 as PNG files into
    ``directory`` (created with its parents; each file written atomically). ``progress``: a
    progress bar on stderr (None: only when stderr is a terminal). Returns the paths written;
    raises :class:`~uavtrack.analysis.RunNotOkError` if a run does not end ``ok``."""
    import sys

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from tqdm import tqdm

    from uavtrack.plotting import save_figure

    if progress is None:
        progress = sys.stderr.isatty()

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    cache: dict[tuple[str, str], SimulationResult] = {}

    def run(key: str, controller: str) -> SimulationResult:
        if (key, controller) not in cache:
            result = simulation.simulate(_scenario(key, controller))
            if not result.ok:
                raise RunNotOkError(f"{key} ({controller}) failed: {result.message}")
            cache[key, controller] = result
        return cache[key, controller]

    written = []
    table = _figure_table()
    for stem, (_, build) in tqdm(table.items(), desc="figures", unit="fig", disable=not progress):
        fig = build(run)
        path = out / f"{stem}.png"
        save_figure(fig, path, dpi=dpi)
        plt.close(fig)
        written.append(path)
    return written
