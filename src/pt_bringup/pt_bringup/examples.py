"""The shipped examples: their short names and where their parameter files are.

``example:=2`` in the launch file, ``--example 2`` of the demo and ``make demo EXAMPLE=2``
all mean ``config/example2_output_feedback.yaml`` of this package.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["EXAMPLES", "ROBOT_EXAMPLES", "config_dir", "resolve_config", "is_robot_file"]

EXAMPLES = {
    "1": "example1_ntv",
    "1-guas": "example1_guas",
    "1-song": "example1_song2017",
    "2": "example2_output_feedback",
    "2-noise": "example2_output_feedback_noise",
    "3": "example3_smc_tp2",
    "3-tp3": "example3_smc_tp3",
    "3-tp4": "example3_smc_tp4",
    "4": "example4_setpoints",
    "5": "example5_tracking",
}
#: The MuJoCo robots of the demo (``make demo EXAMPLE=arm``: pt_bringup.robot_demo).
ROBOT_EXAMPLES = {"arm": "robot_arm_mujoco"}


def config_dir() -> Path:
    """``share/pt_bringup/config`` of the installed package (the source tree's otherwise)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        path = Path(get_package_share_directory("pt_bringup")) / "config"
        if path.is_dir():
            return path
    except (ImportError, LookupError, ValueError):
        pass
    return Path(__file__).resolve().parents[1] / "config"


def resolve_config(example: str = "", config: str = "") -> Path:
    """The parameter file meant by an example name or a ``config`` (a file name in
    :func:`config_dir`, with or without ``.yaml``, or a path).

    Raises
    ------
    ValueError
        For an unknown example, both or neither given, or a file that does not exist.
    """
    if bool(example) == bool(config):
        raise ValueError("give exactly one of example:=NAME or config:=FILE "
                         f"(examples: {', '.join(EXAMPLES)})")
    if example:
        names = EXAMPLES | ROBOT_EXAMPLES
        if example not in names:
            raise ValueError(f"unknown example {example!r}; one of: {', '.join(names)}")
        path = config_dir() / f"{names[example]}.yaml"
    else:
        path = Path(config).expanduser()
        if not path.is_absolute() and not path.exists():
            name = config if config.endswith(".yaml") else f"{config}.yaml"
            path = config_dir() / name
    if not path.is_file():
        raise ValueError(f"parameter file {path} does not exist")
    return path.resolve()


def is_robot_file(path: Path) -> bool:
    """Whether a parameter file configures a MuJoCo robot (it has a ``mujoco_sim`` section)."""
    import yaml
    doc = yaml.safe_load(Path(path).read_text()) or {}
    return isinstance(doc, dict) and any(str(k).rstrip("/").split("/")[-1] == "mujoco_sim"
                                         for k in doc)
