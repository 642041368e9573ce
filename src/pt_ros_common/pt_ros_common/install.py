"""Where the installed node executables are: the ament index, where ``ros2 run`` looks."""

from __future__ import annotations

from pathlib import Path

__all__ = ["executable"]


def executable(pkg: str, name: str) -> Path:
    """Path of the executable ``name`` of package ``pkg`` in the sourced install tree.

    Raises
    ------
    FileNotFoundError
        The package is not on ``AMENT_PREFIX_PATH`` or has no such executable: build the
        workspace (``make build``) and run through ``tools/with_env.sh``.
    """
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        path = Path(get_package_prefix(pkg)) / "lib" / pkg / name
    except PackageNotFoundError:
        raise FileNotFoundError(f"package {pkg} is not in the sourced install tree: build the "
                                f"workspace first (make build)") from None
    if not path.exists():
        raise FileNotFoundError(f"{path} missing: build the workspace first (make build)")
    return path
