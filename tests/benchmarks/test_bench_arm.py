"""`hairbot bench arm` runs to the end (issue 25: it crashed in 2 of 3 runs when the runs before left
the arm where no press passes the limits), its presses trip the force limit, and its stops end at rest."""

from __future__ import annotations

import json
import subprocess

from tests.conftest import REPO, hairbot


def test_bench_arm_completes_and_measures_every_run():
    done = subprocess.run(hairbot("bench", "arm", "--seconds", "1.5", "--json"), cwd=REPO, capture_output=True, text=True,
                          timeout=400)
    assert done.returncode == 0, done.stderr[-3000:]
    rows = {row["measure"]: row for row in json.loads(done.stdout)["rows"]}
    assert rows["stop: arm/stop sent -> zero velocity"]["runs"] == 3
    assert rows["watchdog: last heartbeat -> status stopping"]["p50_ms"] >= 500  # never before the rule's 500 ms
    assert rows["force: peak from the trip until at rest"]["runs"] == 3, "every press tripped the 5 N limit"
