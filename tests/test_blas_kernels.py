"""One system under two OpenBLAS kernels: the answer moves only in its last digits.

OpenBLAS picks a kernel for the processor, or the one OPENBLAS_CORETYPE names (set on some
machines). Kernels sum in other orders, so the linear algebra of ESPRIT, the LQG and the designs
made at run time differs in its last bits. What the suite compares bit for bit runs under one
kernel (tests/conftest.py's BLAS_KERNEL goes to every C host); this test holds what a user on
another kernel sees: every signal of paper A's adaptive drop within KERNEL_TOLERANCE of its own
largest magnitude, and the same detection, identification and settling.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

PROJECT = Path(__file__).resolve().parent.parent
SYSTEM = PROJECT / "systems" / "paper_a" / "adaptive_drop.ssd"
KERNEL_TOLERANCE = 1e-7  # relative to each signal's largest magnitude (2.4e-9 seen on x86_64: ESPRIT's damping)
KERNEL_VARIABLES = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")
KERNEL_OF = "import numpy, threadpoolctl; print([i.get('architecture') for i in threadpoolctl.threadpool_info()])"

pytestmark = pytest.mark.integration


def environments() -> tuple[dict[str, str], dict[str, str]]:
    """This process's environment, and one with another kernel: without the variables where they are
    set, else with OPENBLAS_CORETYPE=Prescott (SSE3, which every x86_64 processor runs)."""
    here = dict(os.environ)
    other = {k: v for k, v in here.items() if k not in KERNEL_VARIABLES}
    if not any(k in here for k in KERNEL_VARIABLES):
        other["OPENBLAS_CORETYPE"] = "Prescott"
    return here, other


def run(env: dict[str, str], out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "flexfmu",
            "run",
            str(SYSTEM),
            "--output",
            str(out),
            "--settle",
            "arm.pendulum_angle=0.0873",
        ],
        env=env,
        cwd=PROJECT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.skipif(platform.machine() != "x86_64", reason="the other kernel is chosen by an x86_64 core type")
def test_the_adaptive_drop_under_two_blas_kernels_differs_only_in_last_digits(tmp_path, project_fmus):
    here, other = environments()
    kernels = [
        subprocess.run([sys.executable, "-c", KERNEL_OF], env=env, capture_output=True, text=True, check=True).stdout
        for env in (here, other)
    ]
    assert kernels[0] != kernels[1], f"both environments run the same kernel: {kernels[0]}"
    procs = [run(env, tmp_path / f"{k}.csv") for k, env in enumerate((here, other))]
    outputs = [p.communicate(timeout=300) for p in procs]
    for p, (_, stderr) in zip(procs, outputs):
        assert p.returncode == 0, stderr
    a, b = (np.genfromtxt(tmp_path / f"{k}.csv", delimiter=",", names=True) for k in range(2))
    assert a.dtype.names == b.dtype.names and len(a) == len(b) > 4000
    worst = {
        name: float(np.nanmax(np.abs(a[name] - b[name])) / max(float(np.nanmax(np.abs(a[name]))), 1e-300))
        for name in a.dtype.names
    }
    assert max(worst.values()) <= KERNEL_TOLERANCE, sorted(worst.items(), key=lambda kv: -kv[1])[:3]
    events = [[line for line in out.splitlines() if ":" in line and " at " in line] for out, _ in outputs]
    assert events[0] == events[1] and any("first true at" in line for line in events[0]), outputs[0][0]
