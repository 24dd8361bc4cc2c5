"""Report of a Monte Carlo campaign (:mod:`uavtrack.campaign`): figures and a markdown summary.

The question (docs/model.md §5 and §9 item 5): does GS-PD's advantage over the traditional PD hold
across the sampled uncertainty (mass mismatch, disturbances, noise, initial state)? Runs are
compared in pairs: run ``i`` of both controllers flew the same sampled scenario with the same
sensor noise. A run that did not complete counts as worse than any completed one.

Figures are built on :class:`matplotlib.figure.Figure` (no pyplot state, no backend choice)
and returned; :func:`write_report` saves them with ``DIR/report.md`` (each file written
atomically: a failed write leaves the previous file as it was).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure

from uavtrack._io import OutputPathError, atomic_open, atomic_path
from uavtrack.analysis import AXES

if TYPE_CHECKING:
    import pandas as pd

    from uavtrack.campaign.config import Campaign

HOLDS_FRACTION = 0.95
"""GS-PD's advantage on an axis "holds" when it beats PD in this fraction of the
paired runs and its median is better in every populated bin of the robustness map."""

MAP_BINS = 4
"""Bins per dimension of the robustness map (mass mismatch x disturbance force)."""

MIN_BIN_RUNS = 5
"""Paired runs a bin of the robustness map needs to count."""

COLORS = {"pd": "tab:orange", "gs-pd": "tab:blue"}
LABELS = {"pd": "PD", "gs-pd": "GS-PD"}


def _controllers(table: pd.DataFrame) -> list[str]:
    present = set(table["controller"])
    return [c for c in ("pd", "gs-pd") if c in present] + sorted(present - {"pd", "gs-pd"})


def _ok(table: pd.DataFrame) -> pd.Series:
    return table["status"] == "ok"


def paired(table: pd.DataFrame, axis: str) -> pd.DataFrame:
    """Per run: the ``axis`` accuracy of PD and GS-PD (inf where the run did not complete),
    with the mass mismatch and disturbance force; runs where both failed are left out."""
    wide = {}
    for c in ("pd", "gs-pd"):
        part = table[table["controller"] == c].set_index("run")
        acc = part[f"{axis}_accuracy"].where(part["status"] == "ok", np.inf)
        wide[c] = acc
    both = wide["pd"].to_frame("pd").join(wide["gs-pd"].to_frame("gs-pd"), how="inner")
    context = table[table["controller"] == "pd"].set_index("run")[
        ["mass_mismatch", "disturbance_force_max_N"]
    ]
    both = both.join(context)
    return both[np.isfinite(both["pd"]) | np.isfinite(both["gs-pd"])]


def _bin_edges(values: np.ndarray) -> np.ndarray:
    lo, hi = float(np.min(values)), float(np.max(values))
    if hi - lo <= 1e-12 * max(1.0, abs(hi)):
        return np.array([lo - 0.5, hi + 0.5])
    return np.linspace(lo, hi, MAP_BINS + 1)


def map_bins(pairs: pd.DataFrame) -> list[dict[str, Any]]:
    """The populated bins (>= :data:`MIN_BIN_RUNS` paired runs) of the mass mismatch x
    disturbance force map: ranges, run count, medians per controller, GS-PD's win fraction."""
    if pairs.empty:
        return []
    m, d = pairs["mass_mismatch"].to_numpy(), pairs["disturbance_force_max_N"].to_numpy()
    m_edges, d_edges = _bin_edges(m), _bin_edges(d)
    mi = np.clip(np.searchsorted(m_edges, m, side="right") - 1, 0, len(m_edges) - 2)
    di = np.clip(np.searchsorted(d_edges, d, side="right") - 1, 0, len(d_edges) - 2)
    bins = []
    for a in range(len(m_edges) - 1):
        for b in range(len(d_edges) - 1):
            sel = pairs[(mi == a) & (di == b)]
            if len(sel) < MIN_BIN_RUNS:
                continue
            bins.append(
                {
                    "mass_mismatch": (float(m_edges[a]), float(m_edges[a + 1])),
                    "disturbance_force_max_N": (float(d_edges[b]), float(d_edges[b + 1])),
                    "runs": len(sel),
                    "pd_median": float(np.median(sel["pd"])),
                    "gs-pd_median": float(np.median(sel["gs-pd"])),
                    "gs-pd_better": float(np.mean(sel["gs-pd"] < sel["pd"])),
                }
            )
    return bins


def summarize(table: pd.DataFrame) -> dict[str, Any]:
    """Headline numbers of a campaign table: failures and accuracy per controller and, with
    both PD and GS-PD, the paired comparison per axis (see :data:`HOLDS_FRACTION`)."""
    controllers = _controllers(table)
    out: dict[str, Any] = {"runs": int(table["run"].nunique()), "controllers": controllers}
    out["failures"] = {}
    out["accuracy"] = {}
    out["medians"] = {}
    for c in controllers:
        part = table[table["controller"] == c]
        ok = _ok(part)
        out["failures"][c] = {
            "runs": len(part),
            "failed": int((~ok).sum()),
            "rate": float((~ok).mean()),
            "statuses": {str(k): int(v) for k, v in part.loc[~ok, "status"].value_counts().items()},
        }
        out["accuracy"][c] = {}
        for axis in AXES:
            acc = part.loc[ok, f"{axis}_accuracy"].to_numpy()
            out["accuracy"][c][axis] = (
                {
                    "median": float(np.median(acc)),
                    "p05": float(np.percentile(acc, 5)),
                    "p95": float(np.percentile(acc, 95)),
                }
                if len(acc)
                else None
            )
        settled = part["settling_time_s"].notna()
        out["medians"][c] = {
            "settled (fraction of runs)": float(settled.mean()),
            "settling_time_s (settled runs)": float(part.loc[settled, "settling_time_s"].median()),
            **{
                name: float(part[name].median())
                for name in ("peak_tilt_rad", "min_height_m", "visible_fraction", "velocity_estimate_rms_mps")
            },
        }
    if {"pd", "gs-pd"} <= set(controllers):
        out["paired"] = {}
        for axis in AXES:
            pairs = paired(table, axis)
            bins = map_bins(pairs)
            both_ok = pairs[np.isfinite(pairs["pd"]) & np.isfinite(pairs["gs-pd"])]
            better = float(np.mean(pairs["gs-pd"] < pairs["pd"])) if len(pairs) else float("nan")
            bins_better = sum(b["gs-pd_median"] < b["pd_median"] for b in bins)
            out["paired"][axis] = {
                "runs": len(pairs),
                "gs-pd_better": better,
                "median_ratio": float(np.median(both_ok["gs-pd"] / both_ok["pd"]))
                if len(both_ok)
                else float("nan"),
                "bins": bins,
                "bins_better": bins_better,
                "holds": bool(len(pairs) and better >= HOLDS_FRACTION and bins_better == len(bins)),
            }
    return out


def headline(table: pd.DataFrame) -> str:
    """A few lines for the terminal: failure rates, median accuracies, the verdict per axis."""
    s = summarize(table)
    lines = [f"{s['runs']} runs x {len(s['controllers'])} controllers"]
    for c in s["controllers"]:
        f = s["failures"][c]
        acc = s["accuracy"][c]
        med = "  ".join(f"{a} {acc[a]['median']:.3f}" if acc[a] else f"{a} -" for a in AXES)
        lines.append(
            f"  {LABELS.get(c, c):<6} failed {f['failed']}/{f['runs']} ({100 * f['rate']:.1f} %); median 3-sigma accuracy (m): {med}"
        )
    for axis, p in s.get("paired", {}).items():
        verdict = "holds" if p["holds"] else "does not hold"
        lines.append(
            f"  {axis}: GS-PD better than PD in {100 * p['gs-pd_better']:.1f} % of {p['runs']} runs, "
            f"median ratio {p['median_ratio']:.2f}, better in {p['bins_better']}/{len(p['bins'])} map bins: {verdict}"
        )
    return "\n".join(lines)


# --- figures -------------------------------------------------------------------------------


def accuracy_figure(table: pd.DataFrame) -> Figure:
    """Distributions of the 3-sigma accuracy per axis (completed runs), one histogram per
    controller, medians dashed."""
    fig = Figure(figsize=(12, 3.8), layout="constrained")
    axes = fig.subplots(1, 3)
    ok = table[_ok(table)]
    for ax, axis in zip(axes, AXES):
        values = ok[f"{axis}_accuracy"].to_numpy()
        if len(values) == 0:
            ax.set_title(f"{axis}: no completed run")
            continue
        edges = np.linspace(0.0, float(np.max(values)) * 1.02 + 1e-12, 31)
        for c in _controllers(table):
            acc = ok.loc[ok["controller"] == c, f"{axis}_accuracy"].to_numpy()
            if len(acc) == 0:
                continue
            color = COLORS.get(c)
            ax.hist(
                acc, bins=edges, histtype="stepfilled", alpha=0.35, color=color, label=f"{LABELS.get(c, c)}"
            )
            ax.axvline(np.median(acc), color=color, ls="--", lw=1.5, label=f"median {np.median(acc):.3f} m")
        ax.set_xlabel(f"{axis} accuracy |mean| + 3 std (m)")
        ax.set_ylabel("runs")
        ax.legend(fontsize="small")
    fig.suptitle("Steady-state 3-sigma accuracy per axis (completed runs)")
    return fig


def failure_figure(table: pd.DataFrame) -> Figure:
    """Fraction of runs that did not complete, per controller, stacked by status."""
    fig = Figure(figsize=(5, 3.8), layout="constrained")
    ax = fig.subplots()
    controllers = _controllers(table)
    statuses = sorted({s for s in table["status"] if s != "ok"})
    bottom = np.zeros(len(controllers))
    for status in statuses:
        rates = np.array(
            [np.mean(table.loc[table["controller"] == c, "status"] == status) for c in controllers]
        )
        ax.bar([LABELS.get(c, c) for c in controllers], 100 * rates, bottom=100 * bottom, label=status)
        bottom += rates
    for i, total in enumerate(bottom):
        ax.text(i, 100 * total, f"{100 * total:.1f} %", ha="center", va="bottom")
    ax.set_ylabel("runs not completed (%)")
    ax.set_ylim(0, max(5.0, 100 * float(bottom.max(initial=0)) * 1.25))
    if statuses:
        ax.legend(fontsize="small")
    ax.set_title("Failure rate")
    return fig


def robustness_figure(table: pd.DataFrame) -> Figure:
    """Robustness map: mass mismatch x largest disturbance force, each run coloured by its
    accuracy (rows x, y, z; one column per controller; one colour scale per row). Runs that
    did not complete are red crosses."""
    controllers = _controllers(table)
    fig = Figure(figsize=(4.2 * len(controllers) + 1.2, 9.5), layout="constrained")
    axes = fig.subplots(3, len(controllers), squeeze=False, sharex=True, sharey=True)
    for row, axis in enumerate(AXES):
        acc = table.loc[_ok(table), f"{axis}_accuracy"].to_numpy()
        positive = acc[acc > 0]
        if len(positive) and len(positive) == len(acc):
            norm: Normalize = LogNorm(vmin=float(positive.min()), vmax=float(positive.max()) * (1 + 1e-9))
        else:
            norm = Normalize(
                vmin=float(acc.min()) if len(acc) else 0.0, vmax=float(acc.max()) if len(acc) else 1.0
            )
        scatter = None
        for col, c in enumerate(controllers):
            ax = axes[row, col]
            part = table[table["controller"] == c]
            ok = _ok(part)
            scatter = ax.scatter(
                100 * part.loc[ok, "mass_mismatch"],
                part.loc[ok, "disturbance_force_max_N"],
                c=part.loc[ok, f"{axis}_accuracy"],
                norm=norm,
                cmap="viridis",
                s=12,
            )
            if (~ok).any():
                ax.scatter(
                    100 * part.loc[~ok, "mass_mismatch"],
                    part.loc[~ok, "disturbance_force_max_N"],
                    marker="x",
                    color="red",
                    s=18,
                    label=f"not completed ({int((~ok).sum())})",
                )
                ax.legend(fontsize="small", loc="upper left")
            ax.set_title(f"{LABELS.get(c, c)}: {axis} accuracy")
            if row == 2:
                ax.set_xlabel("mass mismatch (m - m_bar) / m_bar (%)")
            if col == 0:
                ax.set_ylabel("max disturbance force (N)")
        if scatter is not None:
            fig.colorbar(scatter, ax=list(axes[row, :]), label=f"{axis} accuracy (m)")
    fig.suptitle("Robustness map: accuracy under mass mismatch and disturbance")
    return fig


def paired_figure(table: pd.DataFrame) -> Figure:
    """Run by run: GS-PD's accuracy against PD's (runs both completed); below the diagonal
    GS-PD is better."""
    fig = Figure(figsize=(12, 4.2), layout="constrained")
    axes = fig.subplots(1, 3)
    scatter = None
    for ax, axis in zip(axes, AXES):
        pairs = paired(table, axis)
        both = pairs[np.isfinite(pairs["pd"]) & np.isfinite(pairs["gs-pd"])]
        if both.empty:
            ax.set_title(f"{axis}: no run completed by both")
            continue
        scatter = ax.scatter(both["pd"], both["gs-pd"], c=100 * both["mass_mismatch"], cmap="coolwarm", s=10)
        hi = float(max(both["pd"].max(), both["gs-pd"].max())) * 1.05
        ax.plot([0, hi], [0, hi], "k--", lw=1)
        ax.set_xlim(0, hi)
        ax.set_ylim(0, hi)
        ax.set_aspect("equal")
        better = float(np.mean(pairs["gs-pd"] < pairs["pd"]))
        ax.set_title(f"{axis}: GS-PD better in {100 * better:.1f} %")
        ax.set_xlabel(f"PD {axis} accuracy (m)")
        ax.set_ylabel(f"GS-PD {axis} accuracy (m)")
    if scatter is not None:
        fig.colorbar(scatter, ax=list(axes), label="mass mismatch (%)")
    fig.suptitle("GS-PD versus PD on the same sampled runs")
    return fig


# --- the report ----------------------------------------------------------------------------


def _fmt_acc(stats: dict[str, float] | None) -> str:
    if stats is None:
        return "-"
    return f"{stats['median']:.4f} [{stats['p05']:.4f}, {stats['p95']:.4f}]"


def _header_lines(campaign: Campaign) -> list[str]:
    lines = [
        f"Preset `{campaign.preset}`, {campaign.runs} runs x {len(campaign.controllers)} controllers "
        f"({', '.join(LABELS.get(c, c) for c in campaign.controllers)}), master seed {campaign.seed}, "
        f"recorded at {campaign.record_rate_hz:g} Hz; steady-state window "
        + (
            "the second half of each run."
            if campaign.window_start_s is None
            else f"from {campaign.window_start_s:g} s."
        ),
        "",
    ]
    spec = campaign.to_dict()
    if spec["scenario"]:
        lines.append(
            "Fixed changes to the preset: "
            + ", ".join(f"`{k} = {v}`" for k, v in spec["scenario"].items())
            + "."
        )
        lines.append("")
    if campaign.params:
        lines += [
            "Sampled fields (run i draws from `default_rng([seed, i])`; both controllers fly the same draws and the same sensor noise):",
            "",
        ]
        lines += [f"- `{k}`: `{d}`" for k, d in campaign.params.items()]
        lines.append("")
    return lines


def _verdict_lines(s: dict[str, Any]) -> list[str]:
    lines = ["## Verdict", ""]
    if "paired" not in s:
        return [*lines, "The campaign does not fly both PD and GS-PD: no paired comparison."]
    for axis, p in s["paired"].items():
        verdict = "**holds**" if p["holds"] else "**does not hold**"
        lines.append(
            f"- {axis}: GS-PD's accuracy is better than PD's in {100 * p['gs-pd_better']:.1f} % of "
            f"{p['runs']} paired runs (median ratio GS-PD/PD {p['median_ratio']:.2f}); its median is better in "
            f"{p['bins_better']} of {len(p['bins'])} populated mass x disturbance bins: the advantage {verdict} "
            "across the sampled uncertainty."
        )
    return [
        *lines,
        "",
        f'"Holds" means: GS-PD better in >= {100 * HOLDS_FRACTION:g} % of the paired runs and a '
        f"better median in every bin of the robustness map with >= {MIN_BIN_RUNS} runs ({MAP_BINS} x {MAP_BINS} "
        "bins over the sampled range). A run that did not complete counts as worse than any completed one; "
        "runs neither controller completed are left out.",
    ]


def _table_lines(s: dict[str, Any]) -> list[str]:
    """Failures, accuracy and the other medians, one table each."""
    controllers = s["controllers"]
    names = " | ".join(LABELS.get(c, c) for c in controllers)
    rule = "| --- |" + " --- |" * len(controllers)
    lines = [
        "",
        "## Failures",
        "",
        "| controller | runs | not completed | rate | statuses |",
        "| --- | --- | --- | --- | --- |",
    ]
    for c in controllers:
        f = s["failures"][c]
        statuses = ", ".join(f"{k}: {v}" for k, v in f["statuses"].items()) or "-"
        lines.append(
            f"| {LABELS.get(c, c)} | {f['runs']} | {f['failed']} | {100 * f['rate']:.1f} % | {statuses} |"
        )
    lines += [
        "",
        "## Steady-state accuracy (3 sigma, m)",
        "",
        "Median [5th, 95th percentile] of |mean| + 3 std over the completed runs.",
        "",
        f"| axis | {names} |",
        rule,
    ]
    for axis in AXES:
        lines.append(
            f"| {axis} | " + " | ".join(_fmt_acc(s["accuracy"][c][axis]) for c in controllers) + " |"
        )
    lines += ["", "## Other metrics (medians over all runs unless stated)", "", f"| metric | {names} |", rule]
    for metric in s["medians"][controllers[0]]:
        lines.append(
            f"| {metric} | " + " | ".join(f"{s['medians'][c][metric]:.4g}" for c in controllers) + " |"
        )
    return lines


def _map_lines(s: dict[str, Any]) -> list[str]:
    if "paired" not in s or not s["paired"]["z"]["bins"]:
        return []
    lines = [
        "",
        "## Robustness map, z (medians per bin, m)",
        "",
        "| mass mismatch (%) | max disturbance force (N) | runs | PD | GS-PD | GS-PD better |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for b in s["paired"]["z"]["bins"]:
        lo, hi = b["mass_mismatch"]
        dlo, dhi = b["disturbance_force_max_N"]
        lines.append(
            f"| {100 * lo:+.1f} to {100 * hi:+.1f} | {dlo:.2f} to {dhi:.2f} | {b['runs']} | "
            f"{b['pd_median']:.4f} | {b['gs-pd_median']:.4f} | {100 * b['gs-pd_better']:.0f} % |"
        )
    return lines


def markdown(table: pd.DataFrame, campaign: Campaign | None = None, figures: tuple[str, ...] = ()) -> str:
    """The text of ``report.md``."""
    s = summarize(table)
    name = campaign.name if campaign is not None else "campaign"
    lines = [f"# Campaign `{name}`", ""]
    if campaign is not None:
        lines += _header_lines(campaign)
    lines += _verdict_lines(s) + _table_lines(s) + _map_lines(s)
    if figures:
        lines += ["", "## Figures", ""]
        lines += [f"![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"


def write_report(
    table: pd.DataFrame, directory: str | Path, campaign: Campaign | None = None, dpi: int = 110
) -> list[Path]:
    """Write the figures (PNG) and ``report.md`` to ``directory`` (each atomically); the paths
    written. A path that cannot be written raises :class:`~uavtrack._io.OutputPathError`."""
    out = Path(directory)
    figures = {
        "accuracy.png": accuracy_figure,
        "failures.png": failure_figure,
        "robustness_map.png": robustness_figure,
    }
    if {"pd", "gs-pd"} <= set(table["controller"]):
        figures["paired_accuracy.png"] = paired_figure
    written = []
    try:
        out.mkdir(parents=True, exist_ok=True)
        for name, make in figures.items():
            with atomic_path(out / name) as tmp:
                make(table).savefig(tmp, dpi=dpi)
            written.append(out / name)
        report = out / "report.md"
        with atomic_open(report) as f:
            f.write(markdown(table, campaign, tuple(figures)))
    except OSError as exc:
        raise OutputPathError(
            f"{exc.filename or out}: cannot write the report: {exc.strerror or exc}"
        ) from None
    written.append(report)
    return written
