"""The ament_python package: colcon sees it as ROS, builds it, and the installed command finds the share."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

COLCON = Path(sys.executable).with_name("colcon")


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    if not COLCON.exists():
        pytest.skip("colcon is not installed in this environment (scripts/setup.sh installs it)")
    ws = tmp_path_factory.mktemp("ws")
    shutil.copytree(ROOT, ws / "src" / "floating_body_node",
                    ignore=shutil.ignore_patterns(".git", ".venv", "out", "build", "install", "log",
                                                  "__pycache__", "*.egg-info", ".pytest_cache"))
    env = dict(os.environ, PATH=f"{COLCON.parent}:{os.environ.get('PATH', '')}")
    return ws, env


def test_colcon_lists_an_ament_python_package(workspace):
    ws, env = workspace
    out = subprocess.run([str(COLCON), "list"], cwd=ws, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "floating_body_node" in out.stdout and "(ros.ament_python)" in out.stdout


def test_colcon_build_installs_the_command_and_the_share(workspace):
    ws, env = workspace
    build = subprocess.run([str(COLCON), "build"], cwd=ws, env=env, capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    prefix = ws / "install" / "floating_body_node"
    exe = prefix / "lib" / "floating_body_node" / "floating-body"
    assert exe.is_file()
    assert (prefix / "share" / "floating_body_node" / "config" / "crane_barge.npz").is_file()
    site = next(prefix.glob("lib/python3*/site-packages"))
    run_env = dict(env, PYTHONPATH=str(site),
                   AMENT_PREFIX_PATH=f"{prefix}{os.pathsep}{sys.prefix}")
    # from outside the source tree, the bundled database comes from the package share
    out = subprocess.run([sys.executable, str(exe), "rao", "--omega-min", "0.5", "--omega-max", "0.52"],
                         cwd=ws, env=run_env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("omega_rad_s,heading_deg,surge_amp")
    assert len(out.stdout.strip().splitlines()) == 3


def test_installed_node_executable_starts_and_stops(workspace):
    """``install/floating_body_node/lib/floating_body_node/floating_body_node`` is what ``ros2 run`` runs."""
    import signal
    import time

    ws, env = workspace
    prefix = ws / "install" / "floating_body_node"
    exe = prefix / "lib" / "floating_body_node" / "floating_body_node"
    if not exe.is_file():
        build = subprocess.run([str(COLCON), "build"], cwd=ws, env=env, capture_output=True, text=True,
                               timeout=300)
        assert build.returncode == 0, build.stdout + build.stderr
    assert exe.is_file()
    site = next(prefix.glob("lib/python3*/site-packages"))
    run_env = dict(env, PYTHONPATH=str(site), AMENT_PREFIX_PATH=f"{prefix}{os.pathsep}{sys.prefix}",
                   ROS_DOMAIN_ID="151", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    # a bad database: one line, exit 2, before any DDS traffic
    bad = subprocess.run([sys.executable, str(exe), "--ros-args", "-p", "database:=/no/such.npz"], cwd=ws,
                         env=run_env, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "such.npz" in bad.stderr, bad.stderr
    # the default (bundled database from the share, default parameters): starts, then stops on SIGINT
    proc = subprocess.Popen([sys.executable, str(exe), "--ros-args", "-p", "record:=false"], cwd=ws, env=run_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    t_end = time.monotonic() + 90
    while time.monotonic() < t_end:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if "floating_body: 8 modes" in line:
            break
    proc.send_signal(signal.SIGINT)
    code = proc.wait(30)
    out = "".join(lines) + proc.stdout.read()
    assert "floating_body: 8 modes" in out and "share/floating_body_node/config/crane_barge.npz" in out, out
    assert code == 0, out


#: The rosdep key of each distribution in setup.py's install_requires: the distribution's
#: python3-* key where rosdep has one, else the pip convention python3-<name>-pip.
ROSDEP_KEY = {"setuptools": "python3-setuptools", "numpy": "python3-numpy", "scipy": "python3-scipy",
              "pyyaml": "python3-yaml", "matplotlib": "python3-matplotlib", "sympy": "python3-sympy",
              "mcap": "python3-mcap-pip", "zstandard": "python3-zstandard-pip",
              "threadpoolctl": "python3-threadpoolctl-pip", "dask": "python3-dask-pip",
              "distributed": "python3-distributed-pip"}


def test_package_xml_lists_every_install_requires_as_exec_depend():
    """Each runtime dependency that setup.py installs is an <exec_depend> of package.xml."""
    import ast
    import re
    import xml.etree.ElementTree as ET

    tree = ast.parse((ROOT / "setup.py").read_text(encoding="utf-8"))
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "setup")
    requires = ast.literal_eval(next(k.value for k in call.keywords if k.arg == "install_requires"))
    names = {re.match(r"[A-Za-z0-9_.-]+", r).group(0).lower() for r in requires}
    assert names <= set(ROSDEP_KEY), f"no rosdep key known for {sorted(names - set(ROSDEP_KEY))}"
    package = ET.parse(ROOT / "package.xml").getroot()
    exec_depends = {e.text for e in package.findall("exec_depend")}
    assert {ROSDEP_KEY[n] for n in names} <= exec_depends
    maintainer = package.find("maintainer")
    assert re.fullmatch(r"[^@\s]+@[^@\s]+\.[A-Za-z]+", maintainer.get("email"))
