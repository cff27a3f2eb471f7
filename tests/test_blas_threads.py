"""One BLAS thread inside every FMU by default (flexfmu/fmi/blas.py), FLEXFMU_BLAS_THREADS to change it.
Each case runs in a fresh Python process: the limit is process-wide."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

SCRIPT = """
import json, sys, threadpoolctl, fmpy
before = [i["num_threads"] for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"]
try:
    fmpy.simulate_fmu(sys.argv[1], stop_time=0.1)
    error = None
except Exception as e:
    error = str(e)
after = [i["num_threads"] for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"]
print(json.dumps({"before": before, "after": after, "error": error}))
"""


def blas_threads(fmu, value: str | None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "FLEXFMU_BLAS_THREADS"}
    if value is not None:
        env["FLEXFMU_BLAS_THREADS"] = value
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(fmu)], env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


def test_an_fmu_limits_blas_to_one_thread_by_default(project_fmus):
    seen = blas_threads(project_fmus["Sensor"], None)
    assert seen["error"] is None and seen["before"] and seen["after"] == [1] * len(seen["before"])


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="needs 2 cores to tell a limit from the default")
def test_the_variable_sets_or_lifts_the_limit(project_fmus):
    two = blas_threads(project_fmus["Sensor"], "2")
    assert two["after"] == [2] * len(two["before"])
    untouched = blas_threads(project_fmus["Sensor"], "0")
    assert untouched["after"] == untouched["before"] and max(untouched["before"]) > 1


def test_a_bad_value_is_named_with_its_fix(project_fmus):
    """As a user meets it: the run stops at initialization with the variable, its value and the fix."""
    env = {**os.environ, "FLEXFMU_BLAS_THREADS": "many"}
    done = subprocess.run(
        [sys.executable, "-m", "flexfmu", "run", "systems/demo/sensor_chain.ssd", "--stop-time", "0.1"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
    )
    assert done.returncode == 1
    assert (
        "FLEXFMU_BLAS_THREADS='many': give a number of BLAS threads (1 or more), or 0 to leave them as they "
        "are" in done.stderr
    )
