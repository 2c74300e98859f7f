"""A service runs at its configured CPU priority: every thread, and its session's scheduling group."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from common.bus import open_bus
from tests.conftest import REPO, hairbot


def _thread_nices(pid: int) -> set[int]:
    # Field 19 of /proc/PID/task/TID/stat; the command name (field 2) may hold spaces: split after it.
    nices = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            nices.add(int(Path(task, "stat").read_text().rsplit(")", 1)[1].split()[16]))
        except FileNotFoundError:  # a thread that ended meanwhile
            pass
    return nices


def test_a_service_runs_at_its_nice_value_threads_and_group(router_env, bus_settings):
    env = dict(router_env, HAIRBOT__PRIORITY__PLANNER="7")
    # As the launcher starts it: a session of its own, which is the kernel's scheduling group.
    proc = subprocess.Popen(hairbot("run", "planner"), cwd=REPO, env=env, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        with open_bus(bus_settings, "watcher", alive=False) as watcher:
            deadline = time.monotonic() + 60
            while "planner" not in watcher.alive_services(timeout=0.5):
                assert time.monotonic() < deadline and proc.poll() is None, "planner did not come up"
        assert _thread_nices(proc.pid) == {7}, "every thread, the bus's and the filters' included"
        group = Path(f"/proc/{proc.pid}/autogroup")
        if group.exists():
            assert group.read_text().split()[-1] == "7", group.read_text()
        assert os.getpriority(os.PRIO_PROCESS, 0) == 0, "the test itself is untouched"
    finally:
        proc.terminate()
        proc.wait(10)


def test_a_service_in_its_callers_session_leaves_the_sessions_group_alone(tmp_path):
    # `hairbot run` typed into a terminal shares the terminal's session: renicing that group would
    # slow the person's shell and everything else started from it.
    # The file is empty for a process in the kernel's root group (a session started by init, as in
    # some CI containers): "root" stands for that group's nice value, which nothing here may change.
    script = ("import os; from common.runtime import lower_priority; lower_priority(6); "
              "print(os.getpriority(os.PRIO_PROCESS, 0), (open('/proc/self/autogroup').read().split() or ['root'])[-1])")
    leader = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=60,
                            start_new_session=True)
    member = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=60)
    if not Path("/proc/self/autogroup").exists():
        pytest.skip("no autogroup in this kernel")
    assert leader.stdout.split() == ["6", "6"], leader.stderr
    mine = (Path("/proc/self/autogroup").read_text().split() or ["root"])[-1]
    assert member.stdout.split() == ["6", mine], member.stderr


def test_a_bad_priority_stops_the_service_with_the_key_named(router_env):
    env = dict(router_env, HAIRBOT__PRIORITY__SEGMENTER="-5")
    done = subprocess.run(hairbot("run", "segmenter"), cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "priority" in done.stderr and "segmenter" in done.stderr, done.stderr


def test_queued_time_is_the_time_a_thread_waited_for_a_core():
    if not Path("/proc/thread-self/schedstat").exists():
        pytest.skip("no schedstat in this kernel")
    # A busy process beside this one on the same core: about half of this thread's wall time is then
    # spent waiting for that core.
    cpu = min(os.sched_getaffinity(0))
    script = (f"import os, time\nos.sched_setaffinity(0, {{{cpu}}})\nfrom common.runtime import queued_ns\n"
              "q, t = queued_ns(), time.perf_counter()\nwhile time.perf_counter() - t < 0.6: pass\n"
              "print((queued_ns() - q) / 1e9, time.perf_counter() - t)")
    rival = subprocess.Popen([sys.executable, "-c", f"import os; os.sched_setaffinity(0, {{{cpu}}})\nwhile True: pass"])
    try:
        time.sleep(0.2)
        done = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=60)
    finally:
        rival.kill()
        rival.wait()
    queued_s, wall_s = (float(v) for v in done.stdout.split())
    assert 0.2 * wall_s < queued_s < wall_s, done.stdout
