"""The paper's Table 2: steady-state position error of PD and GS-PD from three initial
positions, reproduced beside the paper's numbers, with variants of the GS-PD configuration."""

from __future__ import annotations

from typing import Any

from uavtrack import presets, simulation
from uavtrack.analysis import RunNotOkError, steady_state

# (initial position) -> controller -> axis -> (mean, amplitude, accuracy); docs/model.md §7.
PAPER_TABLE2: dict[tuple[float, float, float], dict[str, dict[str, tuple[float, float, float]]]] = {
    (1.0, 0.8, -4.0): {
        "pd": {"x": (8.9e-4, 0.1475, 0.3209), "y": (-0.0051, 0.1360, 0.2985), "z": (-0.5211, 0.0164, 0.5495)},
        "gs-pd": {
            "x": (3.7e-4, 0.0290, 0.0628),
            "y": (1.5e-4, 0.0345, 0.0731),
            "z": (-0.1323, 0.0082, 0.1484),
        },
    },
    (1.0, 2.0, -3.0): {
        "pd": {"x": (9.0e-4, 0.1475, 0.3209), "y": (-0.0051, 0.1360, 0.2984), "z": (-0.5212, 0.0165, 0.5495)},
        "gs-pd": {
            "x": (3.7e-4, 0.0291, 0.0628),
            "y": (1.6e-4, 0.0345, 0.0731),
            "z": (-0.1324, 0.0083, 0.1485),
        },
    },
    (0.0, 0.8, -1.5): {
        "pd": {"x": (8.8e-4, 0.1475, 0.3208), "y": (-0.0052, 0.1360, 0.2985), "z": (-0.5211, 0.0164, 0.5494)},
        "gs-pd": {
            "x": (3.7e-4, 0.0290, 0.0627),
            "y": (1.6e-4, 0.0345, 0.0731),
            "z": (-0.1322, 0.0082, 0.1483),
        },
    },
}

VARIANTS: dict[str, dict[str, Any]] = {
    "paper": {"switching": "vector", "robust_loops": "both"},
    "axis": {"switching": "axis", "robust_loops": "both"},
    "position-only": {"switching": "vector", "robust_loops": "position"},
    "attitude-only": {"switching": "vector", "robust_loops": "attitude"},
}
"""GS-PD configurations: the paper's (vector switching, robust term in both loops) and variants."""


def table2(duration_s: float = 60.0, start_s: float | None = None) -> list[dict[str, Any]]:
    """Rows of Table 2 for every variant, initial position, controller and axis.

    PD has no robust term, so it appears under the "paper" variant only. Paper columns are
    None outside the paper's configuration.
    """
    rows: list[dict[str, Any]] = []
    for variant, settings in VARIANTS.items():
        for initial in presets.TABLE2_INITIAL_POSITIONS:
            controllers = ("pd", "gs-pd") if variant == "paper" else ("gs-pd",)
            for controller in controllers:
                scenario = presets.hover(
                    controller=controller, initial_position=initial, duration_s=duration_s, **settings
                )
                result = simulation.simulate(scenario)
                if not result.ok:
                    raise RunNotOkError(
                        f"Table 2 run {variant}/{initial}/{controller} failed: {result.message}"
                    )
                stats = steady_state(result, start_s)
                for axis, st in stats.items():
                    paper = PAPER_TABLE2[initial][controller][axis] if variant == "paper" else (None,) * 3
                    rows.append(
                        {
                            "variant": variant,
                            "initial_position": list(initial),
                            "controller": controller,
                            "axis": axis,
                            "mean": st.mean,
                            "amplitude": st.amplitude,
                            "accuracy": st.accuracy,
                            "paper_mean": paper[0],
                            "paper_amplitude": paper[1],
                            "paper_accuracy": paper[2],
                        }
                    )
    return rows


def format_table(rows: list[dict[str, Any]]) -> str:
    """A plain-text table, ours beside the paper's."""

    def num(x: float | None, signed: bool = True) -> str:
        if x is None:
            return "-"
        return f"{x:+.4f}" if signed else f"{x:.4f}"

    header = (
        f"{'variant':<14} {'initial position':<17} {'ctrl':<6} {'axis':<4} "
        f"{'mean':>8} {'ampl':>8} {'acc':>8} | {'paper mean':>10} {'ampl':>8} {'acc':>8}"
    )
    lines = [header, "-" * len(header)]
    for r in rows:
        pos = "[" + ", ".join(f"{v:g}" for v in r["initial_position"]) + "]"
        lines.append(
            f"{r['variant']:<14} {pos:<17} {r['controller']:<6} {r['axis']:<4} "
            f"{num(r['mean']):>8} {num(r['amplitude'], False):>8} {num(r['accuracy'], False):>8} | "
            f"{num(r['paper_mean']):>10} {num(r['paper_amplitude'], False):>8} "
            f"{num(r['paper_accuracy'], False):>8}"
        )
    return "\n".join(lines)
