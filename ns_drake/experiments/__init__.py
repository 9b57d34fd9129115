"""The experiments: one description (``ExperimentSpec``), one ``build``, one ``run``.

``CONTACT`` (Table 1), ``KNEE`` (Tables 2-3) and ``LAXITY`` (knee laxity tests) are
instances of ``ExperimentSpec`` (``spec.py``); ``build`` wires any of them into a diagram
with the station, the controller of ``controller.kind``, the references, the safety
monitor, the visuals and the logs, and ``run`` simulates it with the one loop of
``ns_drake.sim`` and evaluates it (``build.py``). ``EXPERIMENTS`` and ``run_experiment``
(``registry.py``) serve scripts and studies. ``tasks`` holds the references,
``metrics`` the paper's measures, ``wiring`` the helpers any user diagram can reuse.

    from ns_drake.experiments import CONTACT, run
    metrics, log, handles = run(CONTACT, load_scenario("contact_logo"))
"""

from ns_drake.experiments.build import build, run, simulate
from ns_drake.experiments.contact import CONTACT
from ns_drake.experiments.knee import KNEE
from ns_drake.experiments.laxity import LAXITY
from ns_drake.experiments.registry import (
    BASE_SCENARIOS,
    EXPERIMENTS,
    get_experiment,
    run_experiment,
)
from ns_drake.experiments.spec import ExperimentDiagram, ExperimentRun, ExperimentSpec

__all__ = [
    "BASE_SCENARIOS",
    "CONTACT",
    "EXPERIMENTS",
    "KNEE",
    "LAXITY",
    "ExperimentDiagram",
    "ExperimentRun",
    "ExperimentSpec",
    "build",
    "get_experiment",
    "run",
    "run_experiment",
    "simulate",
]
