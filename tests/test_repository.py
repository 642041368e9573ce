"""The repository keeps what every ROS package, the README and the docs promise."""

from __future__ import annotations

import ast
import importlib.util
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["pt_core", "pt_ros_common", "pt_plant_sim", "pt_observer", "pt_controller",
            "pt_bag", "pt_bringup", "pt_ros2_control_bridge", "pt_mujoco_sim"]


def _entry_points(pkg: str) -> dict[str, str]:
    tree = ast.parse((ROOT / "src" / pkg / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "entry_points":
            scripts = ast.literal_eval(node.value)["console_scripts"]
            return dict(s.replace(" ", "").split("=") for s in scripts)
    raise AssertionError(f"{pkg}: no entry_points")


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_metadata(pkg):
    root = ET.parse(ROOT / "src" / pkg / "package.xml").getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == pkg
    assert root.find("export/build_type").text == "ament_python"
    assert (ROOT / "src" / pkg / "resource" / pkg).exists()
    cfg = (ROOT / "src" / pkg / "setup.cfg").read_text()
    assert f"install_scripts=$base/lib/{pkg}" in cfg
    deps = {e.text for e in root if e.tag.endswith("depend")}
    sources = "\n".join(p.read_text() for p in (ROOT / "src" / pkg / pkg).glob("*.py"))
    for ros_pkg in ("rclpy", "std_msgs", "rosgraph_msgs", "std_srvs", "diagnostic_msgs",
                    "rcl_interfaces", "sensor_msgs", "pt_core", "pt_ros_common"):
        if re.search(rf"^\s*(from|import) {ros_pkg}\b", sources, re.M):
            assert ros_pkg in deps, f"{pkg} imports {ros_pkg} without depending on it"
    for target in _entry_points(pkg).values():
        module, func = target.split(":")
        path = ROOT / "src" / pkg / (module.replace(".", "/") + ".py")
        assert path.exists(), f"{pkg}: entry point {target} has no module"
        assert f"def {func}(" in path.read_text()


def test_pt_core_is_ros_free():
    for path in (ROOT / "src" / "pt_core").rglob("*.py"):
        text = path.read_text()
        pattern = r"^\s*(import|from) (rclpy|std_msgs|rosgraph_msgs)\b"
        assert not re.search(pattern, text, re.M), path


@pytest.mark.parametrize("launch", sorted((ROOT / "src/pt_bringup/launch").glob("*.launch.py")))
def test_launch_files_name_real_packages_and_examples(launch):
    """Every launch file goes through the one helper; the executables it starts exist (the
    launch files themselves run in tests/test_ros2_cli.py).
    """
    from pt_bringup.examples import EXAMPLES
    text = launch.read_text()
    compile(text, str(launch), "exec")
    assert "pt_control_launch(" in text
    for example in re.findall(r'example="([^"]+)"', text):
        assert example in EXAMPLES
    helper = (ROOT / "src/pt_bringup/pt_bringup/launch_helpers.py").read_text()
    started = re.findall(r'node\("(\w+)", "(\w+)", "(\w+)"', helper)
    started += re.findall(r'Node\(\s*package="(\w+)", executable="(\w+)",\s+name="(\w+)"', helper)
    started += re.findall(r'\("(\w+)", "(\w+)", "(\w+)"\)', helper)   # (package, exe, name)
    assert {exe for _, exe, _ in started} == {"record_node", "controller_node", "observer_node",
                                              "plant_node", "lifecycle_manager", "bridge_node",
                                              "mujoco_sim_node"}
    for pkg, exe, _ in started:
        assert exe in _entry_points(pkg), f"{pkg} has no executable {exe}"


def _tool(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_parameter_reference_is_current():
    """docs/parameters.md holds exactly what the generator makes of the specs today."""
    gen = _tool("update_parameters_doc")
    text = (ROOT / "docs/parameters.md").read_text()
    assert gen.render(text) == text, "run tools/update_parameters_doc.py"
    with pytest.raises(ValueError, match="one block"):
        gen.render(text.replace(gen.END, ""))        # a lost marker is an error, not "current"


def test_readme_gives_the_two_commands_and_ci_calls_the_test_one():
    """README's command block starts with ``make demo`` and ``make test``, both Makefile
    targets, and ``.ci/run`` runs README's test command.
    """
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"## The two commands\n.*?```bash\n(.*?)```", readme, re.S).group(1)
    commands = [line.split("#")[0].strip() for line in block.splitlines()]
    assert commands == ["make demo", "make test"], commands
    make = (ROOT / "Makefile").read_text()
    assert re.search(r"^demo: ", make, re.M) and re.search(r"^test: ", make, re.M)
    ci = [line.strip() for line in (ROOT / ".ci/run").read_text().splitlines()]
    assert commands[1] in ci, ".ci/run does not run README's test command"


# -- README is a front door; docs link only into the repository -------------------------
DOCS = sorted([ROOT / "README.md", ROOT / "CONTRIBUTING.md", *(ROOT / "docs").glob("*.md")])


def _prose(text: str) -> str:
    """Markdown without fenced code blocks and inline code (links there are not links)."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    return re.sub(r"`[^`\n]*`", "", text)


def _links(text: str) -> list[str]:
    """Targets of the inline and reference-style links and images of a markdown text."""
    prose = _prose(text)
    found = re.findall(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)", prose)
    found += re.findall(r"^\s*\[[^\]]+\]:\s*(\S+)", prose, re.M)
    found += re.findall(r"<((?:https?|ftp)://[^>]+)>", prose)
    return found


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation but ``-`` and ``_`` dropped,
    each space a hyphen.
    """
    return re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    """The heading anchors of a markdown file (a repeated heading numbered -1, -2, ...)."""
    anchors: set[str] = set()
    text = re.sub(r"^```.*?^```", "", path.read_text(), flags=re.S | re.M)
    for heading in re.findall(r"^#{1,6}\s+(.+?)\s*#*\s*$", text, re.M):
        slug = candidate = _slug(heading)
        i = 0
        while candidate in anchors:
            i += 1
            candidate = f"{slug}-{i}"
        anchors.add(candidate)
    return anchors


def test_slug_rule():
    assert _slug("The paper's examples and `pt-sim`") == "the-papers-examples-and-pt-sim"
    assert _slug("A ros2_control robot (the bridge)") == "a-ros2_control-robot-the-bridge"
    assert _slug("The singular gain: the guard") == "the-singular-gain-the-guard"
    assert _slug("Known limits") == "known-limits"


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_link_resolves_to_a_file_in_the_repository(doc):
    """Every link of README.md, CONTRIBUTING.md and docs/*.md is relative, lands on an
    existing file inside the repository, and its #anchor on a heading there; nothing names
    the shared directory beside the clone.
    """
    text = doc.read_text()
    assert "../shared" not in text, f"{doc.name} points outside the repository"
    for target in _links(text):
        assert not re.match(r"^[a-z][a-z0-9+.-]*:|^//", target, re.I), \
            f"{doc.name}: {target} links outside the repository"
        path, _, anchor = target.partition("#")
        dest = (doc.parent / path).resolve() if path else doc
        assert dest.is_relative_to(ROOT), f"{doc.name}: {target} is outside the repository"
        assert dest.is_file(), f"{doc.name}: {target} does not exist"
        if anchor and dest.suffix == ".md":
            assert anchor in _anchors(dest), f"{doc.name}: {target}: no such heading"


def test_readme_is_a_front_door():
    """README: at most 250 lines; no figures that go stale (dates, test counts, measured
    values in scientific notation: those live in docs/ with their commands); the launch and
    the robot's launch; a picture; every package of src/; a link to every document.
    """
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    assert not re.search(r"\b20\d\d-[01]\d-[0-3]\d\b", text), "a date in README"
    assert not re.search(r"\b\d+\s+(?:\w+[- ])?tests?\b", text), "a test count in README"
    assert not re.search(r"\b\d(?:\.\d+)?e[-+]?\d+\b", text), "a measured value in README"
    assert "ros2 launch pt_bringup pt_control.launch.py example:=" in text
    assert "ros2 launch pt_bringup pt_control.launch.py robot:=mujoco" in text
    links = _links(text)
    assert any(re.fullmatch(r"docs/figures/\w+\.png", t) for t in links), "no picture"
    table = text.split("## Packages\n")[1].split("\n## ")[0]
    for xml in sorted((ROOT / "src").glob("*/package.xml")):
        assert f"| `src/{xml.parent.name}` |" in table, f"{xml.parent.name} not in the table"
    documents = {p.relative_to(ROOT).as_posix() for p in DOCS if p.name != "README.md"}
    unlinked = documents - {t.partition("#")[0] for t in links}
    assert not unlinked, f"not linked from README: {sorted(unlinked)}"


def test_every_example_file_loads():
    from pt_core.config import ClosedLoopConfig
    from pt_core.robot import load_robot_file
    files = sorted((ROOT / "src/pt_bringup/config").glob("*.yaml"))
    mujoco = [f for f in files if f.stem.endswith("_mujoco")]
    # the 8 of the paper, examples 4 and 5, robot_joint_effort; the two MuJoCo robots
    assert len(files) - len(mujoco) == 11 and len(mujoco) == 2
    for f in files:
        if f in mujoco:
            load_robot_file(str(f))
        else:
            ClosedLoopConfig.from_file(str(f))


# -- rosdep: every import declared, nothing declared that is not imported ------------------
#: Python module -> rosdep key, for what is not a ROS package of the same name.
ROSDEP_KEYS = {
    "numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib", "rosbags": "python3-rosbags-pip",
    "ruamel": "python3-ruamel.yaml", "mcap": "mcap-ros2-support",
    "mcap_ros2": "mcap-ros2-support", "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis", "sympy": "python3-sympy", "mpmath": "python3-mpmath",
    "mujoco": "python3-mujoco-core-pip",
}
#: ROS packages imported under their own name.
ROS_PACKAGES = {"rclpy", "std_msgs", "std_srvs", "diagnostic_msgs", "rosgraph_msgs", "sensor_msgs",
                "rcl_interfaces", "lifecycle_msgs", "builtin_interfaces", "ament_index_python",
                "launch", "launch_ros"}
#: Build-time tooling every ament_python package has (setup.py), not a run dependency.
TOOLING = {"setuptools"}
#: Needed at run time without an import statement: message packages the recorder loads by
#: type name (the loop's topics), executables the launch file starts.
RUNTIME_ONLY = {"pt_bag": {"std_msgs", "rosgraph_msgs", "diagnostic_msgs"},
                "pt_bringup": {"pt_plant_sim", "pt_observer", "pt_controller",
                               "pt_ros2_control_bridge", "pt_mujoco_sim"}}


def _imports(paths) -> set[str]:
    """Top-level modules imported (at any depth) by the Python files ``paths``."""
    import sys
    names: set[str] = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n not in TOOLING}


def _keys(modules: set[str], pkg: str, local: set[str]) -> set[str]:
    keys = set()
    for m in modules:
        if m == pkg or m in local:
            continue          # the package itself, or a helper module of its own test dir
        if m in PACKAGES or m in ROS_PACKAGES:
            keys.add(m)
        else:
            assert m in ROSDEP_KEYS, f"{pkg} imports {m}: give it a rosdep key in ROSDEP_KEYS"
            keys.add(ROSDEP_KEYS[m])
    return keys


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_xml_declares_exactly_what_the_package_imports(pkg):
    root = ET.parse(ROOT / "src" / pkg / "package.xml").getroot()
    declared = {tag: {e.text for e in root if e.tag == tag}
                for tag in ("exec_depend", "test_depend", "depend", "build_depend")}
    run = declared["exec_depend"] | declared["depend"]
    test_dir = ROOT / "src" / pkg / "test"
    local = {p.stem for p in test_dir.glob("*.py")} | {"conftest"}
    needs_run = _keys(_imports((ROOT / "src" / pkg / pkg).rglob("*.py")), pkg, local)
    needs_run |= RUNTIME_ONLY.get(pkg, set())
    needs_test = _keys(_imports(test_dir.glob("*.py")), pkg, local) - needs_run
    assert needs_run - run == set(), f"{pkg}: imported but not an exec_depend"
    assert run - needs_run == set(), f"{pkg}: exec_depend never imported"
    assert needs_test - declared["test_depend"] - run == set(), f"{pkg}: test import undeclared"
    assert declared["test_depend"] - needs_test - {"python3-pytest"} == set(), \
        f"{pkg}: test_depend never imported by its tests"
    assert not declared["build_depend"], f"{pkg}: an ament_python package builds nothing"


def test_dockerfile_installs_dependencies_with_rosdep_and_only_the_missing_keys_with_pip():
    """docker/Dockerfile: ``rosdep install --from-paths src --ignore-src -y``; the keys it skips
    are declared by a package and come from pip at requirements-python.txt's versions.
    """
    text = (ROOT / "docker" / "Dockerfile").read_text()
    assert "rosdep install --from-paths src --ignore-src -y" in text
    skipped = set(re.search(r'--skip-keys "([^"]+)"', text).group(1).split())
    declared = set()
    for xml in (ROOT / "src").glob("*/package.xml"):
        declared |= set(re.findall(r"<(?:exec|test)_depend>([^<]+)<", xml.read_text()))
    assert skipped <= declared, f"skipped keys nobody declares: {skipped - declared}"
    pip_names = {"python3-rosbags-pip": "rosbags", "mcap-ros2-support": "mcap-ros2-support",
                 "python3-mujoco-core-pip": "mujoco-core"}
    reqs = (ROOT / "requirements-python.txt").read_text()
    for key in skipped:
        assert re.search(rf"^{re.escape(pip_names[key])}[=<>]", reqs, re.M), key
        assert pip_names[key] in text.split("rosdep install")[1]


def test_make_test_runs_every_package_test_directory():
    """``make test`` runs pytest on src and tests, and pytest.ini's testpaths (a bare
    ``pytest``) name every package's test/ (a new package is not forgotten).
    """
    make = (ROOT / "Makefile").read_text().split("\ntest: build\n")[1].split("\n\n")[0]
    runs = [line.split("pytest", 1)[1].split() for line in make.splitlines()
            if "python -m pytest" in line]
    assert {r[-1] for r in runs} == {"src", "tests"}, make
    ini = (ROOT / "pytest.ini").read_text()
    paths = set(re.search(r"^testpaths\s*=\s*(.+)$", ini, re.M).group(1).split())
    for test_dir in sorted((ROOT / "src").glob("*/test")):
        assert str(test_dir.relative_to(ROOT)) in paths, f"{test_dir} is not in testpaths"
    assert "tests" in paths
