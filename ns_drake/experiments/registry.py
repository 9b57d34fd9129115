"""The paper's experiments by name, for scripts and sweeps that run them programmatically.

``run_experiment("contact", scenario)`` builds and simulates a fresh diagram and returns
its metrics (the keys of metrics.json). Each call is self-contained, so a worker process
can run it from a pickled Scenario.
"""

from __future__ import annotations

from ns_drake.config.scenario import Scenario

# experiment -> the named scenario its diagram script starts from.
BASE_SCENARIOS = {"contact": "contact_logo", "knee": "knee_flexion"}


def run_experiment(experiment: str, scenario: Scenario) -> dict:
    """Runs one experiment; returns its metrics (``status`` says how the run ended)."""
    if experiment == "contact":
        from ns_drake.experiments import contact as module
    elif experiment == "knee":
        from ns_drake.experiments import knee as module
    else:
        raise ValueError(
            f"experiment must be one of {', '.join(BASE_SCENARIOS)}, got {experiment!r}"
        )
    metrics, _, _ = module.run(scenario)
    return metrics
