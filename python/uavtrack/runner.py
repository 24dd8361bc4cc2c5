"""``uavtrack.simulate``: one entry point for every camera model.

``camera_model = "ideal"`` runs entirely in the compiled core (:func:`uavtrack.simulation.simulate`);
``"rendered"`` flies rendered frames through the marker-free front end
(:func:`uavtrack.vision.closed_loop.simulate_rendered`, the vision extra). This module sits above
both, so neither imports the other.
"""

from __future__ import annotations

from collections.abc import Sequence

from uavtrack import simulation
from uavtrack.scenario import Scenario
from uavtrack.simulation import SimulationResult


def simulate(scenario: Scenario, outputs: Sequence[str] | None = None) -> SimulationResult:
    """Run ``scenario`` with its camera model (see the module). With the ideal camera the
    whole run is in C++ with the GIL released (Ctrl-C stops it within about 20 ms) and
    ``outputs`` names the time series to record (default: all)."""
    if isinstance(scenario, Scenario) and scenario.camera_model == "rendered":
        if outputs is not None:
            raise ValueError("outputs: a rendered run records every output")
        from uavtrack.vision.closed_loop import simulate_rendered  # needs the vision extra

        return simulate_rendered(scenario)
    return simulation.simulate(scenario, outputs)
