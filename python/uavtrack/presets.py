"""The paper's scenarios as data (docs/model.md §7).

Each preset is a function returning a :class:`~uavtrack.Scenario`; keyword arguments override
any field, e.g. ``presets.hover(controller="pd", initial_position=(1, 2, -3))``.
On the command line the presets are named as in :data:`PRESETS`.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

from uavtrack.scenario import (
    IRREGULAR,
    PAPER_FLOW_STD_PX_S,
    PAPER_GYRO_STD_RAD_S,
    PAPER_PIXEL_STD_PX,
    RECTANGLE,
    Scenario,
)

TABLE2_INITIAL_POSITIONS: tuple[tuple[float, float, float], ...] = (
    (1.0, 0.8, -4.0),
    (1.0, 2.0, -3.0),
    (0.0, 0.8, -1.5),
)
"""Table 2's three initial positions (m, NED). The third is garbled in the extracted text."""

PAPER_NOISE: dict[str, float] = {
    "pixel_std_px": PAPER_PIXEL_STD_PX,
    "flow_std_px_s": PAPER_FLOW_STD_PX_S,
    "gyro_std_rad_s": PAPER_GYRO_STD_RAD_S,
}
"""Sensor noise of the paper's Scenario 2 (section 5.2), as standard deviations."""

EXACT_MODEL: dict[str, Any] = {
    "mass_kg": 2.1,
    "inertia_kgm2": (0.0081, 0.0081, 0.0142),
    "disturbance": "none",
}
"""True vehicle equal to the nominal one and no disturbance (the paper's Fig. 10/11 runs)."""


def hover(**overrides: Any) -> Scenario:
    """Scenario 1: hover above the static rectangle (Figs. 5-9, Table 2). Noise-free, with the
    paper's disturbances and the mass mismatch of docs/model.md §9 item 5 (m = 2.245 kg)."""
    return Scenario(name="hover", duration_s=60.0, notes="paper Scenario 1").replace(**overrides)


def hover_irregular(**overrides: Any) -> Scenario:
    """Scenario 1 with the irregular six-point target (Fig. 11)."""
    return hover(name="hover-irregular", target_points=IRREGULAR).replace(**overrides)


def imaging(criterion: str = "sigma1", target: str = "rectangle", **overrides: Any) -> Scenario:
    """The imaging-effect runs of Figs. 10-11: exact model, no disturbance, and one of the
    three observation criteria: ``"sigma1"`` (sigma = 1), ``"sigma08"`` (sigma = 0.8) or
    ``"constant"`` (constant height: the initial height of 4 m is held)."""
    criteria: dict[str, dict[str, Any]] = {
        "sigma1": {"sigma": 1.0},
        "sigma08": {"sigma": 0.8},
        "constant": {"height_mode": "constant", "height_setpoint_m": 4.0},
    }
    targets = {"rectangle": RECTANGLE, "irregular": IRREGULAR}
    if criterion not in criteria:
        raise ValueError(f"criterion must be one of {', '.join(map(repr, criteria))}, got {criterion!r}")
    if target not in targets:
        raise ValueError(f"target must be one of {', '.join(map(repr, targets))}, got {target!r}")
    name = f"imaging-{criterion}-{target}"
    return hover(name=name, target_points=targets[target], **EXACT_MODEL, **criteria[criterion]).replace(
        **overrides
    )


def hover_sigma08(**overrides: Any) -> Scenario:
    """Scenario 1, sigma = 0.8 (Fig. 10 conditions: exact model, no disturbance)."""
    return imaging("sigma08", name="hover-sigma08").replace(**overrides)


def hover_constant_height(**overrides: Any) -> Scenario:
    """Scenario 1 at constant height (Fig. 10 conditions: exact model, no disturbance)."""
    return imaging("constant", name="hover-constant-height").replace(**overrides)


def _tracking(name: str, path: str, **overrides: Any) -> Scenario:
    return hover(
        name=name,
        target_path=path,
        initial_position=(1.0, 1.5, -3.0),
        duration_s=40.0,
        notes="paper Scenario 2 (speeds and radii are ours, docs/model.md §7)",
        **PAPER_NOISE,
    ).replace(**overrides)


def track_circle(**overrides: Any) -> Scenario:
    """Scenario 2: the rectangle moves on the circle (2 sin 0.2t, 2 (1 - cos 0.2t)) m (Figs. 12-13)."""
    return _tracking("track-circle", "circle", **overrides)


def track_s(**overrides: Any) -> Scenario:
    """Scenario 2: the S path (0.4 t, 1.5 sin 0.2t) m (Figs. 14-15)."""
    return _tracking("track-s", "s", **overrides)


def track_line(**overrides: Any) -> Scenario:
    """Scenario 2: 0.4 m/s along +x, turning to +y at t = 20 s (Figs. 16-17)."""
    return _tracking("track-line", "line", **overrides)


REALISTIC_LIMITS: dict[str, Any] = {"enforce_fov": True, "max_tilt_rad": 0.35, "sigma": 0.6}
"""A real camera: the field of view enforced, a tilt limit (20 degrees), and a smaller
observation circle (sigma = 0.6, so z_d = 2.84 m for the rectangle). A tilt moves the image
by f tan(tilt) (78 px at 20 degrees in a 120 px high image), so with sigma = 1 the target,
which then fills 80 of those 120 px, leaves the view at the first correction."""


def escape(**overrides: Any) -> Scenario:
    """The target escapes: field of view on; at t = 5 s the rectangle dashes 2.25 m north (1 m/s^2
    for 1.5 s, then braking), leaves the view and stops. The supervisor steers back on the last
    estimate, then levels and climbs until the whole target is in view again, and tracking
    resumes."""
    return hover(
        name="escape",
        target_path="escape",
        initial_position=(0.0, 0.0, -2.5),
        duration_s=40.0,
        notes="issue 7: target loss and reacquisition",
        **REALISTIC_LIMITS,
    ).replace(**overrides)


REALISTIC: dict[str, Any] = {
    **REALISTIC_LIMITS,
    **PAPER_NOISE,
    "actuator": "rotors",
    "camera_latency_s": 0.02,
    "keep_in_view": True,
    "view_margin_px": 10.0,
    "ground_features": 12,
}
"""A vehicle that would fly (docs/model.md §10): the realistic camera of REALISTIC_LIMITS, the
paper's sensor noise and disturbance, the rotor model with its 20 ms motor lag, a camera
latency of 20 ms, the visibility-aware outer loop (10 px margin) and 12 ground features per
frame for the velocity over ground."""


def hover_real(**overrides: Any) -> Scenario:
    """Scenario 1 flown as a real vehicle would (REALISTIC): hover above the rectangle from the
    paper's start, keeping it in view."""
    return hover(name="hover-real", notes="Scenario 1, realistic (docs/model.md §10)", **REALISTIC).replace(
        **overrides
    )


REAL_TRACKING_START: tuple[float, float, float] = (0.3, 0.2, -3.0)
"""Where the realistic tracking presets start: the whole target in view at t = 0. (From the
paper's Scenario 2 start, (1, 1.5, -3) m, a 160 x 120 camera does not see the target.)"""


def _tracking_real(name: str, path: str, **overrides: Any) -> Scenario:
    return _tracking(name, path, **REALISTIC).replace(
        initial_position=REAL_TRACKING_START, notes="Scenario 2, realistic (docs/model.md §10)", **overrides
    )


def track_circle_real(**overrides: Any) -> Scenario:
    """The circle of Scenario 2 flown with the realistic settings (REALISTIC)."""
    return _tracking_real("track-circle-real", "circle", **overrides)


def track_s_real(**overrides: Any) -> Scenario:
    """The S path of Scenario 2 flown with the realistic settings (REALISTIC)."""
    return _tracking_real("track-s-real", "s", **overrides)


def track_line_real(**overrides: Any) -> Scenario:
    """The turning line of Scenario 2 flown with the realistic settings (REALISTIC)."""
    return _tracking_real("track-line-real", "line", **overrides)


def escape_real(**overrides: Any) -> Scenario:
    """The escape with the realistic settings: the target dashes out of view at 5 s; the
    vehicle holds its position over ground, searches and finds it again."""
    return escape(
        name="escape-real", **{k: v for k, v in REALISTIC.items() if k not in REALISTIC_LIMITS}
    ).replace(**overrides)


PRESETS: dict[str, Callable[..., Scenario]] = {
    "hover": hover,
    "hover-irregular": hover_irregular,
    "hover-sigma08": hover_sigma08,
    "hover-constant-height": hover_constant_height,
    "track-circle": track_circle,
    "track-s": track_s,
    "track-line": track_line,
    "escape": escape,
    "hover-real": hover_real,
    "track-circle-real": track_circle_real,
    "track-s-real": track_s_real,
    "track-line-real": track_line_real,
    "escape-real": escape_real,
}
"""Command-line names of the presets."""


DESCRIPTIONS: dict[str, str] = {
    "hover": "paper Scenario 1: hover above the static rectangle, disturbances and mass error, no noise",
    "hover-irregular": "Scenario 1 with the irregular six-point target (Fig. 11)",
    "hover-sigma08": "Scenario 1 with sigma = 0.8, exact model, no disturbance (Fig. 10)",
    "hover-constant-height": "Scenario 1 holding the initial 4 m height, exact model, no disturbance (Fig. 10)",
    "track-circle": "paper Scenario 2: the rectangle moves on a 2 m circle, paper sensor noise (Figs. 12-13)",
    "track-s": "paper Scenario 2: the rectangle moves on an S path, paper sensor noise (Figs. 14-15)",
    "track-line": "paper Scenario 2: 0.4 m/s along +x, turning to +y at 20 s, paper sensor noise (Figs. 16-17)",
    "escape": "field of view on: the target dashes out of view at 5 s and is searched for and found again",
    "hover-real": "Scenario 1 as a real vehicle: field of view, noise, rotors, 20 ms latency, keep-in-view, ground flow",
    "track-circle-real": "the circle of Scenario 2 with the realistic settings of hover-real",
    "track-s-real": "the S path of Scenario 2 with the realistic settings of hover-real",
    "track-line-real": "the turning line of Scenario 2 with the realistic settings of hover-real",
    "escape-real": "the escape with the realistic settings: holds position over ground while searching",
}
"""One line per preset, for ``uavtrack presets``."""


def describe(name: str) -> str:
    """The one-line description of the preset ``name`` (the first line of its docstring for
    a preset without an entry in :data:`DESCRIPTIONS`)."""
    if name not in PRESETS:
        raise ValueError(f"unknown scenario {name!r}; valid: {', '.join(PRESETS)}")
    if name in DESCRIPTIONS:
        return DESCRIPTIONS[name]
    doc = (PRESETS[name].__doc__ or "").strip()
    return doc.splitlines()[0] if doc else ""


def changes_from_hover(name: str) -> dict[str, tuple[Any, Any]]:
    """The Scenario fields in which the preset ``name`` differs from :func:`hover`, as
    ``{field: (hover's value, the preset's value)}`` (``name`` and ``notes`` left out),
    found by comparing the two scenarios field by field."""
    base, preset = hover(), get(name)
    out = {}
    for f in dataclasses.fields(Scenario):
        if f.name in ("name", "notes"):
            continue
        a, b = getattr(base, f.name), getattr(preset, f.name)
        if a != b:
            out[f.name] = (a, b)
    return out


def get(name: str, **overrides: Any) -> Scenario:
    """The preset called ``name`` (a key of :data:`PRESETS`), with overrides."""
    try:
        factory = PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; valid: {', '.join(PRESETS)}") from None
    return factory(**overrides)
