"""``pt_composed``: plant, observer and controller as separate nodes in one process.

    ros2 run pt_bringup pt_composed --ros-args --params-file FILE [-p lockstep:=false]

The same nodes (:class:`~pt_controller.controller_node.ControllerNode`,
:class:`~pt_observer.observer_node.ObserverNode`, :class:`~pt_plant_sim.plant_node.PlantNode`),
names, topics, services and parameters as three ``ros2 run`` processes, on one executor
(the ``executor`` parameter) in one process: no process switch between the nodes of the
loop, one ``sched_priority`` for all of them.  The observer is built when the controller
feeds back its estimate (``feedback: state_estimate``).  ``managed: true`` leaves the
bring-up to a lifecycle manager (``pt_control.launch.py composed:=true``); otherwise each
node configures and activates itself, controller and observer before the plant.
"""

from __future__ import annotations

from pt_ros_common import signals  # noqa: F401  first: SIGINT while importing is no traceback

import sys  # noqa: E402

from pt_controller.controller_node import ControllerNode  # noqa: E402
from pt_observer.observer_node import ObserverNode  # noqa: E402
from pt_plant_sim.plant_node import PlantNode  # noqa: E402
from pt_ros_common.node_main import run_nodes  # noqa: E402


def _observer(built: list):
    """The observer, when the controller (built first) feeds back the estimate."""
    controller = built[0]
    feedback = controller.get_parameter("feedback").value   # declared; values come at configure
    return ObserverNode() if feedback == "state_estimate" else None


def main(argv=None) -> int:
    """Run the nodes of the loop in this process (``ros2 run pt_bringup pt_composed``)."""
    return run_nodes([ControllerNode, _observer, PlantNode], sys.argv if argv is None else argv)


if __name__ == "__main__":
    raise SystemExit(main())
