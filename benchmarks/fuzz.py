"""The fuzzing of tests/test_fuzz.py at its nightly size: FLEXFMU_FUZZ=nightly (2,000 examples a
reader), then, per reader, the examples run and what they found (a failing example is a finding: a
reader that raised something else than the project's own errors).

    python benchmarks/fuzz.py            # about 15 minutes on 2 cores
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

PROJECT = Path(__file__).resolve().parent.parent


def main() -> int:
    started = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "tests/test_fuzz.py", "-q", "-p", "no:cacheprovider",
         "--hypothesis-show-statistics"],
        cwd=PROJECT, env={**os.environ, "FLEXFMU_FUZZ": "nightly"}, capture_output=True, text=True,
    )  # fmt: skip
    wall = time.perf_counter() - started
    test = None
    for line in done.stdout.splitlines():
        header = re.match(r"tests/test_fuzz\.py::([\w\[\]-]+):", line.strip())
        if header:
            test = header.group(1)
        counts = re.search(r"(\d+) passing, (\d+) failing, and (\d+) invalid test cases", line)
        if counts and test:
            passing, failing, invalid = counts.groups()
            print(f"{test}: {passing} examples passed, {failing} failed (findings), {invalid} discarded as unwritable")
    print(f"pytest exit status {done.returncode} ({'no finding' if done.returncode == 0 else 'findings above'}), "
          f"{wall:.0f} s")  # fmt: skip
    if done.returncode != 0:
        print(done.stdout[-4000:])
    return done.returncode


if __name__ == "__main__":
    sys.exit(main())
