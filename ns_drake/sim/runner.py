"""Temporary alias of the old ``ns_drake.runner`` names during the redesign (issue 13).

Deleted once every caller uses ``ns_drake.sim`` directly.
"""

from ns_drake.sim import simulate as _simulate_module
from ns_drake.sim.cli import (  # noqa: F401
    add_common_arguments,
    make_meshcat,
    scenario_from_args,
    wait_for_user,
)
from ns_drake.sim.logs import Logs as _Logs
from ns_drake.sim.results import write_results  # noqa: F401
from ns_drake.sim.simulate import RunOutcome  # noqa: F401


class Logs(_Logs):
    def arrays(self, diagram, root_context=None):  # old signature (diagram, context)
        return super().arrays(diagram if root_context is None else root_context)


def simulate(diagram, root_context, duration, **kwargs):
    del root_context  # the one loop makes its own
    return _simulate_module.simulate(diagram, duration, **kwargs)
