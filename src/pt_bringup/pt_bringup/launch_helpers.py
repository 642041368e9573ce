"""What ``pt_control.launch.py`` does: an example's nodes, brought up in order by lifecycle.

::

    ros2 launch pt_bringup pt_control.launch.py example:=2 record:=true namespace:=sim

Launch arguments: ``example`` (``1``, ``1-guas``, ``1-song``, ``2``, ``2-noise``, ``3``,
``3-tp3``, ``3-tp4``, ``4``, ``5``; see :data:`pt_bringup.examples.EXAMPLES`) or ``config``
(a file name in pt_bringup/config or a path; wins over ``example``), ``record``
(``record_node`` writes every topic of the loop into ``bag``, default a new
``rosbag2_YYYY_MM_DD-HH_MM_SS`` directory), ``namespace``, ``use_sim_time``,
``log_level``, ``realtime`` (``lockstep: false``: every node on its own ``rate_hz``
timer), ``robot`` (the ros2_control loop: the plant's joint mode, a simulated robot,
<-> ``ros2_control_bridge`` <-> controller, in real time; parameters from ``config``,
default :data:`ROBOT_CONFIG`, checked by :func:`pt_core.joint.check_robot_loop`;
``example`` is not used; ``robot:=mujoco``: a MuJoCo robot, ``mujoco_sim`` <->
``ros2_control_bridge`` <-> one controller per joint of ``controlled_joints``
(``<joint>/controller``), parameters from ``config`` or ``model`` (:data:`MUJOCO_CONFIGS`),
checked by :func:`pt_core.robot.load_robot_file`), ``composed`` (plant, observer and
controller in one process, :mod:`pt_bringup.composed`; the lifecycle manager brings them up
the same way).

The parameter file is checked with pt_core before any node starts: a missing file, an
unknown example or a value that breaks a rule ends the launch at once with exit code 1,
naming the file and the rule.  All nodes start *managed* (unconfigured);
:mod:`pt_bringup.lifecycle_manager` configures recorder, controller, observer and plant,
then activates the recorder (which returns only when its subscriptions are matched), the
observer, the controller and last the plant, each only when the previous one has reached
its state; the plant's episode starts at t = 0 once every subscriber is matched, so a
recorded bag holds every sample.  A node that refuses a transition, or dies, ends the launch
with exit code 1.
``launch`` is imported here only, so the rest of the package works without it.
"""

from __future__ import annotations

import datetime as _dt

__all__ = ["pt_control_launch", "ARGUMENTS"]

#: Launch arguments: name -> (default, description).
ARGUMENTS = {
    "example": ("1", "example name: 1 | 1-guas | 1-song | 2 | 2-noise | 3 | 3-tp3 | 3-tp4 | 4 | 5"),
    "config": ("", "parameter file (a name in pt_bringup/config or a path); wins over example"),
    "record": ("false", "true: record the loop's topics with record_node (bag:=DIR)"),
    "bag": ("", "bag directory (default: rosbag2_YYYY_MM_DD-HH_MM_SS, like ros2 bag record)"),
    "namespace": ("", "namespace of every node (topics under it; /clock, /diagnostics stay)"),
    "use_sim_time": ("false", "nodes read the plant's /clock as their ROS time"),
    "log_level": ("info", "log level of every node: debug | info | warn | error | fatal"),
    "realtime": ("false", "true: lockstep false, every node on its own rate_hz timer"),
    "robot": ("false", "true: plant in joint mode (a simulated ros2_control robot) + "
                       "ros2_control_bridge + controller, real time; parameters from config:= "
                       "(default robot_joint_effort), not example:= | mujoco: a MuJoCo robot "
                       "(mujoco_sim) + ros2_control_bridge + one controller per joint "
                       "(<joint>/controller); parameters from config:= or model:="),
    "model": ("", "robot:=mujoco without config:=: two_link_arm (default) | pendulum, the "
                  "shipped parameter file of that model"),
    "composed": ("false", "true: plant, observer and controller as nodes of one process "
                          "(pt_composed), same names, topics and parameters"),
}
#: The parameter file of ``robot:=true`` without ``config:=``.
ROBOT_CONFIG = "robot_joint_effort"
#: ``robot:=mujoco model:=NAME``: the parameter file of each shipped model.
MUJOCO_CONFIGS = {"two_link_arm": "robot_arm_mujoco", "pendulum": "robot_pendulum_mujoco"}

_TRUE = ("true", "1", "yes", "on")


def _flag(context, name: str) -> bool:
    from launch.substitutions import LaunchConfiguration
    value = LaunchConfiguration(name).perform(context).strip().lower()
    if value not in _TRUE + ("false", "0", "no", "off"):
        raise RuntimeError(f"launch argument {name}:={value}: must be true or false")
    return value in _TRUE


def _nodes(context):
    """The node actions and their lifecycle manager (an ``OpaqueFunction``)."""
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    from pt_bringup.examples import resolve_config
    from pt_core.config import ClosedLoopConfig

    def arg(name: str) -> str:
        return LaunchConfiguration(name).perform(context).strip()

    config = arg("config")
    if arg("robot").lower() == "mujoco":
        return _mujoco_nodes(context, arg)
    if arg("model"):
        raise RuntimeError("pt_control.launch.py: model:= is for robot:=mujoco")
    robot = _flag(context, "robot")
    if robot:
        config = _robot_config(config, arg("example"))
    try:
        params = resolve_config("" if config else arg("example"), config)
        cfg = ClosedLoopConfig.from_file(str(params))
        if robot:
            _check_robot(params, cfg)
    except ValueError as exc:
        raise RuntimeError(f"pt_control.launch.py: {exc}") from None
    record = _flag(context, "record")
    namespace = arg("namespace")
    overrides, common = _common(context, arg)
    nodes: dict[str, Node] = {}

    def node(pkg: str, exe: str, name: str, **kw) -> None:
        nodes[name] = Node(package=pkg, executable=exe, name=name, exec_name=exe, **common, **kw)

    loop = ["controller"] + (["observer"] if cfg.uses_observer else []) + ["plant"]
    if record:   # the recorder is active only once it sees the loop's data topics
        bag = arg("bag") or _dt.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
        require = ["state", "control"] + (["state_estimate"] if cfg.uses_observer else [])
        node("pt_bag", "record_node", "record_node", arguments=["--out", bag],
             parameters=[{k: v for k, v in overrides.items() if k != "lockstep"}
                         | {"require_topics": require}])
    plant_file = []
    if record:   # the episode starts once the recorder is matched: the bag holds t = 0 on
        plant_file = [_plant_waits_for(namespace, "record_node")]
    if _flag(context, "composed"):   # no name=: it would rename every node of the process
        nodes["pt_composed"] = Node(package="pt_bringup", executable="pt_composed",
                                    exec_name="pt_composed", **common,
                                    parameters=[str(params), overrides] + plant_file)
    else:
        node("pt_controller", "controller_node", "controller",
             parameters=[str(params), overrides])
        if cfg.uses_observer:
            node("pt_observer", "observer_node", "observer", parameters=[str(params), overrides])
        node("pt_plant_sim", "plant_node", "plant",
             parameters=[str(params), overrides] + plant_file)
    if robot:
        node("pt_ros2_control_bridge", "bridge_node", "ros2_control_bridge",
             parameters=[str(params), overrides])
    managed = [n for n in nodes if n != "pt_composed"] + \
        (loop if "pt_composed" in nodes else [])
    order = [n for n in ("record_node", "observer", "controller", "ros2_control_bridge",
                         "plant") if n in managed]
    return _managed(nodes, managed, order, common)


def _common(context, arg) -> tuple[dict, dict]:
    """``(overrides, common)``: the parameters and the Node arguments every node gets."""
    overrides = {"managed": True, "use_sim_time": _flag(context, "use_sim_time")}
    if _flag(context, "realtime"):
        overrides["lockstep"] = False
    # each node in a process group of its own, with SIGINT/SIGTERM blocked until its handler
    # is in place (pt_ros_common.signals): see blocked_start_prefix
    common = dict(namespace=arg("namespace"), output="screen",
                  ros_arguments=["--log-level", arg("log_level")], emulate_tty=False,
                  prefix=blocked_start_prefix() or None)
    return overrides, common


def _managed(nodes: dict, configure: list, activate: list, common: dict) -> list:
    """The nodes, their lifecycle manager (configure, then activate, in these orders) and the
    handlers that end the launch when one of them fails.
    """
    from launch.actions import RegisterEventHandler
    from launch.event_handlers import OnProcessExit
    from launch_ros.actions import Node
    manager = Node(package="pt_bringup", executable="lifecycle_manager",
                   name="lifecycle_manager", exec_name="lifecycle_manager", **common,
                   parameters=[{"configure": configure, "activate": activate, "linger": True}])
    actions: list = list(nodes.values()) + [manager]
    for name, action in [*nodes.items(), ("lifecycle_manager", manager)]:
        actions.append(RegisterEventHandler(OnProcessExit(
            target_action=action, on_exit=lambda event, ctx, name=name: _exited(name, event, ctx))))
    return actions


def _mujoco_nodes(context, arg) -> list:
    """``robot:=mujoco``: mujoco_sim, ros2_control_bridge and a controller per joint."""
    from launch_ros.actions import Node

    from pt_bringup.examples import resolve_config
    from pt_core.robot import load_robot_file

    config, model = arg("config"), arg("model")
    if config and model:
        raise RuntimeError("pt_control.launch.py: robot:=mujoco takes config:= or model:=, "
                           "not both (a file names its model)")
    if arg("example") != ARGUMENTS["example"][0]:
        raise RuntimeError("pt_control.launch.py: robot:=mujoco takes its parameters from "
                           f"config:= or model:=, not example:={arg('example')}")
    if not config and (model or "two_link_arm") not in MUJOCO_CONFIGS:
        raise RuntimeError(f"pt_control.launch.py: model:={model}: one of "
                           f"{', '.join(MUJOCO_CONFIGS)} (another model: config:= a file "
                           "that names it)")
    overrides, common = _common(context, arg)
    try:
        params = str(resolve_config("", config or MUJOCO_CONFIGS[model or "two_link_arm"]))
        robot = load_robot_file(params, arg("namespace"))
    except ValueError as exc:
        raise RuntimeError(f"pt_control.launch.py: {exc}") from None
    files = [params, overrides]
    nodes: dict = {}
    chains = robot["chains"]
    names = [""] if chains.single else chains.names
    for joint in names:   # /<joint>/controller, or /controller for the one joint
        ns = "/".join(p for p in (arg("namespace").strip("/"), joint) if p)
        nodes[f"{joint}/controller".lstrip("/")] = Node(
            package="pt_controller", executable="controller_node", name="controller",
            exec_name=f"controller_{joint}".rstrip("_"), parameters=files,
            **(common | {"namespace": "/" + ns if ns else ""}))
    for pkg, exe, name in (("pt_ros2_control_bridge", "bridge_node", "ros2_control_bridge"),
                           ("pt_mujoco_sim", "mujoco_sim_node", "mujoco_sim")):
        nodes[name] = Node(package=pkg, executable=exe, name=name, exec_name=exe,
                           parameters=files, **common)
    if _flag(context, "record"):
        topics = [chains.topic(i, t) for i in range(len(names)) for t in ("state", "control")]
        bag = arg("bag") or _dt.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
        nodes["record_node"] = Node(
            package="pt_bag", executable="record_node", name="record_node",
            exec_name="record_node", arguments=["--out", bag, "--topics", *topics],
            parameters=[{k: v for k, v in overrides.items() if k != "lockstep"}
                        | {"require_topics": topics}], **common)
    order = list(nodes)
    activate = (["record_node"] if "record_node" in nodes else []) + [
        n for n in order if n != "record_node"]
    return _managed(nodes, order, activate, common)


def _robot_config(config: str, example: str) -> str:
    """``robot:=true``: the parameter file (``config``, default :data:`ROBOT_CONFIG`)."""
    if example != ARGUMENTS["example"][0]:
        raise RuntimeError(f"pt_control.launch.py: robot:=true takes its parameters from "
                           f"config:= (default {ROBOT_CONFIG}), not example:={example}")
    return config or ROBOT_CONFIG


def _check_robot(params, cfg) -> None:
    """The file's plant (joint mode), bridge and controller make a ros2_control loop."""
    from pt_core.joint import BRIDGE, check_robot_loop
    from pt_core.nodes import resolve_params
    from pt_core.paramfile import load_params_file
    bridge = resolve_params(BRIDGE, load_params_file(str(params))[BRIDGE])
    check_robot_loop(cfg.plant, cfg.controller, bridge)


def blocked_start_prefix() -> str:
    """The command prefix of every node the launch starts, ``""`` where it does not work.

    ``setsid --wait`` (util-linux): the node gets a process group of its own, so a Ctrl-C
    in the terminal reaches the launch alone, which then signals each node.  Were the nodes
    in the launch's group, a node could exit on the terminal's SIGINT at the moment the
    launch signals it, and CPython's ``Popen.send_signal`` would reap it first: launch then
    reports "process has died" with exit code 255 for a clean exit.  A node whose launch is
    killed still ends (``pt_ros_common.signals.end_with_parent``).
    ``env --block-signal=INT --block-signal=TERM`` (GNU coreutils >= 8.31, as on Ubuntu
    24.04 and Debian 12): the node starts with those signals blocked until its handler is in
    place (:mod:`pt_ros_common.signals`), so a signal during its start-up is delivered to
    that handler instead of being Python's KeyboardInterrupt.
    """
    import subprocess
    prefix = ["setsid", "--wait", "env", "--block-signal=INT", "--block-signal=TERM"]
    try:
        ok = subprocess.run(prefix + ["true"], capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.SubprocessError):
        ok = False
    return " ".join(prefix) if ok else ""


#: Seconds after the launch's shutdown began at which a child still running gets a SIGINT.
STRAGGLER_DELAY_S = 1.0


def _children(pid: int) -> list[int]:
    """Pids of the running processes whose parent is ``pid`` (from /proc)."""
    import os
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z" and int(fields[1]) == pid:
                out.append(int(entry))
    return out


def _signal_stragglers(event, context) -> None:
    """On shutdown: SIGINT, after :data:`STRAGGLER_DELAY_S`, to every child still running.

    launch 3.4.3 defers the shutdown of a process it is starting at that very moment until
    the process's start event, which is then never handled: that node gets no SIGINT and the
    launch waits for it for ever.  A node that did get one ignores the second.
    """
    import os
    import signal
    import threading

    def later() -> None:
        for pid in _children(os.getpid()):
            try:
                os.kill(pid, signal.SIGINT)
            except ProcessLookupError:
                pass
    timer = threading.Timer(STRAGGLER_DELAY_S, later)
    timer.daemon = True   # the launch does not wait for it once every process has ended
    timer.start()


def _plant_waits_for(namespace: str, node: str) -> str:
    """A parameter file (written now, removed at exit) that makes the plant named ``plant``
    wait for ``node`` (``wait_for_node``) in ``namespace``; a file, so that it reaches the
    plant also inside ``pt_composed`` and no other node.
    """
    import atexit
    import json
    import os
    import tempfile
    ns = namespace.strip("/")
    wanted = f"/{ns}/{node}" if ns else f"/{node}"
    fd, path = tempfile.mkstemp(prefix="pt_control_plant_", suffix=".yaml")
    with os.fdopen(fd, "w") as fh:
        # a JSON string is a YAML scalar
        fh.write(f"/**/plant:\n  ros__parameters:\n    wait_for_node: {json.dumps(wanted)}\n")
    atexit.register(lambda: os.path.exists(path) and os.remove(path))
    return path


def _exited(name: str, event, context) -> None:
    """A node that exits with an error during the launch ends the launch with an error."""
    if event.returncode not in (0, None) and not context.is_shutdown:
        raise RuntimeError(f"pt_control.launch.py: {name} exited with code {event.returncode}")


def pt_control_launch(**defaults: str):
    """The ``LaunchDescription`` of ``pt_control.launch.py`` (``defaults`` change the
    arguments' defaults: the ``exampleN.launch.py`` aliases pass ``example``).
    """
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction, RegisterEventHandler
    from launch.event_handlers import OnShutdown

    declared = [DeclareLaunchArgument(name, default_value=defaults.get(name, default),
                                      description=text)
                for name, (default, text) in ARGUMENTS.items()]
    # first of all: whenever the shutdown comes, no child of the launch is left behind
    guard = RegisterEventHandler(OnShutdown(on_shutdown=_signal_stragglers))
    return LaunchDescription([guard] + declared + [OpaqueFunction(function=_nodes)])
