"""The packages are real ament_python packages: colcon builds ros2_ws into a temp folder."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_colcon_builds_the_workspace_and_installs_plant_node(tmp_path):
    colcon = shutil.which("colcon", path=str(Path(sys.executable).parent))
    assert colcon, "colcon is installed from requirements.txt"
    proc = subprocess.run(
        [colcon, "--log-base", str(tmp_path / "log"), "build",
         "--base-paths", str(ROOT / "ros2_ws" / "src"),
         "--build-base", str(tmp_path / "build"), "--install-base", str(tmp_path / "install")],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
        env={**os.environ, "COLCON_HOME": str(tmp_path / "colcon_home")})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for pkg, exe in [("pkg_plant", "plant_node"), ("pkg_controllers", "controller_node"),
                     ("pkg_disturbance", "disturbance_node"), ("pkg_mcap", "recorder_node"),
                     ("pkg_mcap", "replay_node")]:
        script = tmp_path / "install" / pkg / "lib" / pkg / exe
        assert script.is_file(), f"{script} missing: {proc.stdout}"
    marker = tmp_path / "install" / "pkg_plant" / "share" / "ament_index" / \
        "resource_index" / "packages" / "pkg_plant"
    assert marker.is_file()
