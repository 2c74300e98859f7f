"""Each service's process loads, and each machine installs, only what it runs: `hairbot run NAME` in a fresh interpreter
(`python -X importtime`, which lists every module the process imports), up and serving on a real
router, must not have imported another service, the studies, benchmarks or training, nor the
heavy libraries of other machines (for the arm driver on a real JACO: torch, OpenCV, the simulator).
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from common.bus import BusSettings, open_bus
from services import SERVICES
from tests.conftest import REPO, hairbot

NOT_A_SERVICE = ("benchmarks", "studies", "training", "playwright", "pytorch_kinematics")
# What a service may not load, besides the other services and NOT_A_SERVICE.
CASES = {
    "arm_jaco (jaco backend)": ("arm_jaco", ("torch", "cv2", "sim_world", "networkx", "aiohttp")),
    "arm_jaco (sim backend)": ("arm_jaco", ("torch", "networkx", "aiohttp")),
    "camera_kinect (sim source)": ("camera_kinect", ("torch", "networkx", "aiohttp", "ruckig")),
    "segmenter": ("segmenter", ("sim_world", "networkx", "aiohttp", "ruckig")),
    "planner": ("planner", ("torch", "sim_world", "aiohttp", "ruckig")),
    "trajectory": ("trajectory", ("torch", "sim_world", "networkx", "aiohttp")),
    "ui_bridge": ("ui_bridge", ("torch", "sim_world", "networkx", "ruckig")),
}
_IMPORTED = re.compile(r"^import time:\s+\d+ \|\s+\d+ \| (\s*)(\S+)$")


def imported_modules(stderr: str) -> set[str]:
    """Module names from `-X importtime` output (one line per module imported)."""
    return {m.group(2) for line in stderr.splitlines() if (m := _IMPORTED.match(line))}


def run_until_alive(name: str, env: dict, extra: list[str], port: str, log: Path,
                    timeout_s: float = 60.0, python: str = sys.executable) -> tuple[set[str], bool]:
    """Start `hairbot run NAME`, wait until its liveliness token is up (its loop runs), stop it with
    SIGINT; the modules it imported, and whether it came up. Its stderr goes to `log` (a pipe
    would fill with torch's ~1000 import lines and block the process)."""
    argv = hairbot("run", name, *extra)
    with log.open("w") as err:
        proc = subprocess.Popen([python, "-X", "importtime", *argv[1:]], env=env, cwd=REPO,
                                stdout=subprocess.DEVNULL, stderr=err, text=True)
    came_up = False
    try:
        with open_bus(BusSettings(connect=[f"tcp/127.0.0.1:{port}"], certs_dir=""), "import-test", alive=False) as bus:
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline and proc.poll() is None and not came_up:
                came_up = name in bus.alive_services(0.5)
        if came_up:
            time.sleep(1.0)  # a few cycles of its loop: what it imports on its first inputs
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return imported_modules(log.read_text()), came_up


def forbidden_loaded(service: str, modules: set[str], heavy: tuple[str, ...]) -> list[str]:
    others = [f"services.{s}" for s in SERVICES if s != service]
    banned = (*others, *NOT_A_SERVICE, *heavy)
    return sorted(m for m in modules if any(m == b or m.startswith(b + ".") for b in banned))


def test_the_parser_reads_importtime_lines():
    sample = ("import time: self [us] | cumulative | imported package\n"
              "import time:       120 |        340 |   cv2.data\n"
              "import time:        80 |         80 | services.arm_jaco.main\n")
    assert imported_modules(sample) == {"cv2.data", "services.arm_jaco.main"}
    assert forbidden_loaded("arm_jaco", {"cv2.data", "services.arm_jaco.main"}, ("cv2",)) == ["cv2.data"]
    assert forbidden_loaded("arm_jaco", {"services.trajectory.stroke_plan"}, ()) == ["services.trajectory.stroke_plan"]


@pytest.mark.parametrize("case", list(CASES))
def test_a_service_process_loads_only_what_it_runs(case, router_env, tmp_path):
    service, heavy = CASES[case]
    # Normal priority: at its default nice 10 a loaded test machine can starve it past the timeout.
    extra: list[str] = ["--set", "rerun.mode=off", "--set", f"priority.{service}=0"]
    if case == "arm_jaco (jaco backend)":
        from tests.mocks.kinova_stub import build_kinova_stub

        extra += ["--set", "arm_jaco.backend=jaco", "--set", f"arm_jaco.jaco_sdk_path={build_kinova_stub(tmp_path)}"]
    if service == "ui_bridge":
        from tests.conftest import free_port

        extra += ["--set", f"ui_bridge.port={free_port()}", "--set", f"ui_bridge.settings_file={tmp_path / 'ui.json'}"]
    log = tmp_path / "stderr.txt"
    modules, came_up = run_until_alive(service, router_env, extra, router_env["HAIRBOT_TEST_PORT"], log)
    assert came_up, f"{case} never came up on the bus:\n" + "\n".join(
        line for line in log.read_text().splitlines() if not line.startswith("import time:"))
    # importlib.import_module's own module is not listed by -X importtime, but what it imports is.
    assert any(m.startswith(f"services.{service}.") for m in modules), "the process loaded the service"
    assert forbidden_loaded(service, modules, heavy) == [], f"{case} loaded modules of other processes"


def test_the_arm_group_installs_and_runs_the_driver_without_torch(router_env, tmp_path):
    """A fresh venv with `pip install -e ".[arm]"`: the driver runs on a (stub) JACO, torch and
    OpenCV are not installed, the simulated backend is refused with the command that installs it;
    after `pip install -e ".[sim]"` the simulated arm runs, still without torch."""
    from tests.mocks.kinova_stub import build_kinova_stub

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = str(venv / "bin" / "python")

    def pip_install(group: str) -> None:
        done = subprocess.run([python, "-m", "pip", "install", "-q", "--disable-pip-version-check", "-e", f"{REPO}[{group}]"],
                              capture_output=True, text=True, timeout=900)
        assert done.returncode == 0, done.stderr[-3000:]

    def importable(module: str) -> bool:
        return subprocess.run([python, "-c", f"import {module}"], capture_output=True).returncode == 0

    pip_install("arm")
    assert not importable("torch") and not importable("cv2") and importable("ruckig")
    port = router_env["HAIRBOT_TEST_PORT"]
    jaco = ["--set", "arm_jaco.backend=jaco", "--set", f"arm_jaco.jaco_sdk_path={build_kinova_stub(tmp_path)}"]
    _, came_up = run_until_alive("arm_jaco", router_env, jaco, port, tmp_path / "jaco.txt", python=python)
    assert came_up, (tmp_path / "jaco.txt").read_text()[-2000:]
    refused = subprocess.run([python, "-m", "tools.cli", "run", "arm_jaco"], env=router_env, cwd=REPO,
                             capture_output=True, text=True, timeout=60)
    assert refused.returncode == 2 and "hairbot[sim]" in refused.stderr, refused.stderr[-2000:]
    offline = subprocess.run([python, "-m", "tools.cli", "segment", "--help"], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert offline.returncode == 2 and ".[bench]" in offline.stderr, offline.stderr[-2000:]
    pip_install("sim")
    assert not importable("torch")
    _, came_up = run_until_alive("arm_jaco", router_env, [], port, tmp_path / "sim.txt", python=python)
    assert came_up, (tmp_path / "sim.txt").read_text()[-2000:]
