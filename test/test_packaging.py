"""Packaging: what a wheel of this repository and a ``colcon build`` of it install, and that the installed node runs.

* The wheel (``pip wheel``, built from a copy of the checkout) holds every module of every package directory,
  the modules of all console scripts, and the data files (package.xml, config/, launch/, the ament marker);
  its ``Requires-Dist`` and package.xml's ``exec_depend`` together cover what the installed code imports.
* ``colcon build`` (the venv's colcon, ament_python) in a temporary workspace installs the package the ROS way;
  the installed ``lib/stmot_ros/stmot_node`` runs from the install space alone (not from the checkout) and
  publishes ``/tracks`` for a short generated bag replayed in lockstep by the installed ``stmot``, with no
  arguments (the node's default topics are the bag's).
"""
from __future__ import annotations

import ast
import configparser
import email.parser
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Iterator
from pathlib import Path

import pytest

from msg_adapters.common import header_ns
from stmot_ros.bags.reader import BagReader
from test.node.harness import stop_process
from test.ros_env import DomainClaim, claim_domain

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent  # the venv's bin/: its python, colcon, stmot
PACKAGE = "stmot_ros"
SOURCE_PACKAGES = ("stmot_ros", "msg_adapters")  # the top-level Python packages of the source tree
PY_DIR = f"python{sys.version_info.major}.{sys.version_info.minor}"
# import name -> PyPI distribution, where they differ
DIST_OF_IMPORT = {"cv2": "opencv-python-headless", "yaml": "pyyaml"}
# left out of a copy of the checkout: at the top level only (stmot_ros/bags is a package, bags/ is data)
TOP_LEVEL_SKIP = {".venv", ".git", "bags", "build", "install", "log", "results", ".pytest_cache", f"{PACKAGE}.egg-info"}
BUILD_TIMEOUT = 300.0  # seconds: upper bounds on a loaded 2-core machine, never waits in themselves
PLAY_TIMEOUT = 240.0


def copy_checkout(dst: Path) -> Path:
    """A copy of the checkout at ``dst`` without the venv, git, bags, build outputs and caches."""
    def ignore(folder: str, names: list[str]) -> set[str]:
        skip = {n for n in names if n == "__pycache__" or n.endswith(".pyc")}
        if Path(folder) == REPO:
            skip |= TOP_LEVEL_SKIP & set(names)
        return skip

    shutil.copytree(REPO, dst, ignore=ignore)
    return dst


def run(cmd: list[str | Path], *, env: dict[str, str], cwd: Path, timeout: float) -> subprocess.CompletedProcess:
    proc = subprocess.run([str(c) for c in cmd], env=env, cwd=cwd, capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, timeout=timeout)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))} exited {proc.returncode}:\n{proc.stdout}\n{proc.stderr}"
    return proc


def package_dirs() -> list[Path]:
    """Every directory of the source packages that holds Python files, relative to the repository."""
    dirs = set()
    for top in SOURCE_PACKAGES:
        for py in (REPO / top).rglob("*.py"):
            if "__pycache__" not in py.parts:
                dirs.add(py.parent.relative_to(REPO))
    return sorted(dirs)


def source_modules() -> list[Path]:
    return sorted(p.relative_to(REPO) for top in SOURCE_PACKAGES for p in (REPO / top).rglob("*.py")
                  if "__pycache__" not in p.parts)


def data_files() -> dict[str, Path]:
    """Install path under the prefix (``share/...``) -> source file, as setup.py's data_files should have them."""
    files = {f"share/ament_index/resource_index/packages/{PACKAGE}": REPO / "resource" / PACKAGE,
             f"share/{PACKAGE}/package.xml": REPO / "package.xml"}
    for pattern, sub in (("config/*.yaml", "config"), ("config/*.xml", "config"), ("launch/*.launch.py", "launch")):
        found = sorted(REPO.glob(pattern))
        assert found, f"nothing matches {pattern} in the checkout"
        files.update({f"share/{PACKAGE}/{sub}/{p.name}": p for p in found})
    return files


def vision_msgs_definitions() -> list[str]:
    """Where the installed msg_adapters/typestore.py reads the vision_msgs ``.msg`` files (site-packages relative)."""
    found = sorted((REPO / "interfaces" / "vision_msgs" / "msg").glob("*.msg"))
    assert found, "no interfaces/vision_msgs/msg/*.msg in the checkout"
    return [f"msg_adapters/msg/{p.name}" for p in found]


def exec_depends() -> set[str]:
    return {e.text.strip() for e in ET.parse(REPO / "package.xml").getroot().iter("exec_depend") if e.text}


# --------------------------------------------------------------------------------------------------- the wheel

@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Iterator[zipfile.ZipFile]:
    """A wheel built offline from a copy of the checkout (no build isolation: the venv's setuptools and wheel)."""
    root = tmp_path_factory.mktemp("wheel")
    src = copy_checkout(root / "src")
    out = root / "dist"
    with claim_domain() as claim:  # no DDS here; the isolation is kept for every subprocess all the same
        run([sys.executable, "-m", "pip", "--disable-pip-version-check", "wheel", "--no-deps",
             "--no-build-isolation", "--no-index", "-q", "-w", out, src], env=claim.env(), cwd=root,
            timeout=BUILD_TIMEOUT)
    wheels = sorted(out.glob(f"{PACKAGE}-*.whl"))
    assert len(wheels) == 1, wheels
    with zipfile.ZipFile(wheels[0]) as zf:
        yield zf


def dist_info(zf: zipfile.ZipFile, name: str) -> str:
    paths = [n for n in zf.namelist() if re.fullmatch(rf"{PACKAGE}-[^/]+\.dist-info/{name}", n)]
    assert len(paths) == 1, f"{name} in the wheel: {paths}"
    return zf.read(paths[0]).decode()


def test_every_package_dir_is_a_regular_package_in_the_wheel(wheel: zipfile.ZipFile) -> None:
    names = set(wheel.namelist())
    assert sorted(dist_info(wheel, "top_level.txt").split()) == sorted(SOURCE_PACKAGES)
    missing_init = [str(d) for d in package_dirs() if not (REPO / d / "__init__.py").is_file()]
    assert not missing_init, f"package directories without __init__.py (find_packages leaves them out): {missing_init}"
    missing = [m.as_posix() for m in source_modules() if m.as_posix() not in names]
    assert not missing, f"modules of the source tree missing from the wheel: {missing}"
    assert "stmot_ros/node/node.py" in names


def test_console_scripts_modules_are_in_the_wheel(wheel: zipfile.ZipFile) -> None:
    names = set(wheel.namelist())
    eps = configparser.ConfigParser()
    eps.read_string(dist_info(wheel, "entry_points.txt"))
    scripts = dict(eps["console_scripts"])
    assert {"stmot", "stmot_node"} <= set(scripts), scripts
    for script, target in scripts.items():
        module = target.split(":")[0].strip()
        parts = module.split(".")
        assert f"{'/'.join(parts)}.py" in names or f"{'/'.join(parts)}/__init__.py" in names, \
            f"console script {script} = {target}: module {module} is not in the wheel"
        for k in range(1, len(parts)):  # and every package on the way is a regular one
            assert f"{'/'.join(parts[:k])}/__init__.py" in names, f"{script}: {'.'.join(parts[:k])} has no __init__.py"


def test_data_files_are_in_the_wheel(wheel: zipfile.ZipFile) -> None:
    names = set(wheel.namelist())
    data = {n.split("/", 2)[2] for n in names if re.match(rf"{PACKAGE}-[^/]+\.data/data/", n)}
    missing = sorted(set(data_files()) - data)
    assert not missing, f"data files missing from the wheel: {missing} (it has {sorted(data)})"
    assert not any("presets" in n for n in names)
    missing = sorted(set(vision_msgs_definitions()) - names)
    assert not missing, f"vision_msgs definitions missing from the wheel: {missing}"


def test_declared_dependencies_cover_the_imports(wheel: zipfile.ZipFile) -> None:
    """Every third-party import of the installed code (package modules and launch files, lazy ones included) is
    a Requires-Dist of the wheel (PyPI) or an exec_depend of package.xml (ROS), as is every ROS message package
    named in a ``pkg/msg/Type`` string; and every Requires-Dist is imported."""
    imported: set[str] = set()
    msg_packages: set[str] = set()
    files = [REPO / m for m in source_modules()] + sorted((REPO / "launch").glob("*.py"))
    for path in files:
        text = path.read_text(encoding="utf-8")
        msg_packages |= set(re.findall(r"\b([a-z][a-z0-9_]*(?:_msgs|_interfaces))/(?:msg|srv|action)/[A-Z]", text))
        for node in ast.walk(ast.parse(text, str(path))):
            if isinstance(node, ast.Import):
                imported |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                imported.add(node.module.split(".")[0])
    third_party = imported - set(sys.stdlib_module_names) - set(SOURCE_PACKAGES)
    meta = email.parser.Parser().parsestr(dist_info(wheel, "METADATA"))
    requires = {re.split(r"[\s;<>=!~\[(]", r, maxsplit=1)[0].lower() for r in meta.get_all("Requires-Dist") or []}
    ros = exec_depends()
    undeclared = sorted(m for m in third_party if DIST_OF_IMPORT.get(m, m) not in requires and m not in ros)
    assert not undeclared, f"imported but in neither install_requires nor package.xml: {undeclared}"
    unused = sorted(requires - {DIST_OF_IMPORT.get(m, m) for m in third_party})
    assert not unused, f"install_requires that the installed code never imports: {unused}"
    assert not msg_packages - ros, f"message packages used but not exec_depend: {sorted(msg_packages - ros)}"
    assert {"rosbags", "threadpoolctl"} <= requires and {"tf2_msgs", "rosgraph_msgs", "rcl_interfaces"} <= ros


# --------------------------------------------------------------------------------------------------- colcon

def installed_env(claim: DomainClaim, ws: Path) -> dict[str, str]:
    """What ``source install/setup.bash`` gives the package (its site-packages first, its prefix on
    AMENT_PREFIX_PATH), on the claimed domain with discovery on this host only."""
    env = claim.env()
    prefix = ws / "install" / PACKAGE
    env["PYTHONPATH"] = os.pathsep.join([str(prefix / "lib" / PY_DIR / "site-packages"),
                                         *[p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]])
    env["AMENT_PREFIX_PATH"] = os.pathsep.join([str(prefix), *[p for p in env.get("AMENT_PREFIX_PATH", "").split(
        os.pathsep) if p]])
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)  # let the installed code choose its own profile
    env.pop("FASTDDS_DEFAULT_PROFILES_FILE", None)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def test_colcon_build_installs_a_node_that_publishes_tracks(tmp_path: Path) -> None:
    pytest.importorskip("colcon_core", reason="colcon is not installed (colcon-common-extensions, requirements.txt)")
    colcon = VENV_BIN / "colcon"
    assert colcon.is_file(), f"colcon_core is importable but {colcon} is missing"
    ws = tmp_path / "ws"
    copy_checkout(ws / "src" / PACKAGE)
    with claim_domain() as claim:
        build_env = claim.env()
        build_env["PATH"] = os.pathsep.join([str(VENV_BIN), build_env.get("PATH", "")])
        build_env["COLCON_HOME"] = str(tmp_path / "colcon_home")  # no user defaults (e.g. --symlink-install)
        run([colcon, "build", "--base-paths", "src", "--packages-select", PACKAGE, "--event-handlers",
             "console_cohesion+", "desktop_notification-"], env=build_env, cwd=ws, timeout=BUILD_TIMEOUT)

        prefix = ws / "install" / PACKAGE
        site = prefix / "lib" / PY_DIR / "site-packages"
        node_script = prefix / "lib" / PACKAGE / "stmot_node"
        stmot_script = prefix / "lib" / PACKAGE / "stmot"
        for script in (node_script, stmot_script):  # setup.cfg: scripts in lib/<package> (ros2 run)
            assert script.is_file() and os.access(script, os.X_OK), script
            shebang = script.read_text().splitlines()[0]
            assert shebang.startswith("#!") and Path(shebang[2:].split()[0]).parent == VENV_BIN, shebang
        python = shebang[2:].split()[0]  # the venv's python, as the scripts run it
        missing = [str(d) for d in package_dirs() if not (site / d / "__init__.py").is_file()]
        assert not missing, f"packages not installed into {site}: {missing}"
        missing = sorted(rel for rel in data_files() if not (prefix / rel).is_file())
        assert not missing, f"data files not installed under {prefix}: {missing}"
        missing = [rel for rel in vision_msgs_definitions() if not (site / rel).is_file()]
        assert not missing, f"vision_msgs definitions not installed into {site}: {missing}"

        env = installed_env(claim, ws)
        probe = run([python, "-c",
                     "import msg_adapters, stmot_ros, stmot_ros.node.node\n"
                     "from stmot_ros.replay.fastdds import shm_profile_path\n"
                     "print(stmot_ros.__file__, stmot_ros.node.node.__file__, msg_adapters.__file__, "
                     "shm_profile_path(), sep='\\n')"], env=env, cwd=ws, timeout=120).stdout.split("\n")
        paths = [Path(p) for p in probe if p]
        assert len(paths) == 4, probe
        assert all(p.is_relative_to(site) for p in paths[:3]), f"imported from outside the install space: {paths}"
        assert paths[3] == prefix / "share" / PACKAGE / "config" / "fastdds_shm.xml", paths[3]

        # a short generated drive (JPEG images, detections), written and played by the installed stmot
        bag = tmp_path / "drive"
        run([stmot_script, "synth", "-o", bag, "--duration", "2", "--size", "320x180", "--no-mot-images", "-q"],
            env=env, cwd=ws, timeout=BUILD_TIMEOUT)
        with BagReader(bag) as r:
            stamps = {header_ns(msg) for _t, msg in r.messages("/detections")}
        assert len(stamps) >= 20, len(stamps)

        rec = tmp_path / "rec"
        log = tmp_path / "node.log"
        with open(log, "wb") as out:
            node = subprocess.Popen([str(node_script)], env=env, cwd=ws,  # as ros2 run starts it: no arguments
                                    stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT)
            try:
                play = subprocess.run(
                    [str(stmot_script), "replay", str(bag), "--lockstep", "--rate", "0", "--wait-timeout", "60",
                     "--record", str(rec), "-q"],
                    env=env, cwd=ws, capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=PLAY_TIMEOUT)
                alive = node.poll() is None
            finally:
                stop_process(node)
        node_log = log.read_text(errors="replace")
        assert play.returncode == 0 and alive, (f"replay exited {play.returncode} (node alive: {alive}):\n"
                                                f"{play.stdout}\n{play.stderr}\nnode log:\n{node_log}")
    assert "using the Fast DDS defaults" not in node_log, node_log  # it found the installed profile
    with BagReader(rec) as r:
        assert r.topics.get("/tracks", ("", 0))[1] > 0, r.topics
        tracked = [header_ns(msg) for _t, msg in r.messages("/tracks")]
    assert sorted(tracked) == sorted(stamps), f"{len(tracked)} /tracks messages for {len(stamps)} frames"
