"""The numeric code paths every pushlab process uses, pinned so that an episode's
``trajectory_sha256`` does not depend on which x86-64 CPU it ran on.

numpy picks its SIMD kernels at run time (AVX-512 ones where the CPU has them, with other
last-bit roundings for sin, cos, exp and reductions) and so does OpenBLAS (a kernel per core
family, with its own order of fused multiply-adds in small matrix products). Both are fixed here
to the AVX2 level every current x86-64 server has: numpy's AVX-512 targets are switched off and
OpenBLAS runs its Haswell kernels. The settings are environment variables read when numpy loads,
so :func:`pin_numeric_paths` must run before the first ``import numpy`` of a process (the
``pushlab`` command line and the test suite call it first thing); child processes inherit them.
Nothing is changed where the CPU lacks AVX2 or is not x86-64, or where a variable is already set.
"""

from __future__ import annotations

import os
import platform
import sys

#: What is pinned, as the environment variables numpy and OpenBLAS read at load time.
NUMERIC_ENV: dict[str, str] = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
    "OPENBLAS_CORETYPE": "Haswell",
}


def _has_avx2() -> bool:
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("flags"):
                    return " avx2" in line and " fma" in line
    except OSError:
        return False
    return False


def pin_numeric_paths() -> bool:
    """Set :data:`NUMERIC_ENV` (unless already set) for this process and its children. False when
    it cannot take effect here: numpy is already loaded, or the CPU is not an AVX2 x86-64."""
    if not _has_avx2():
        return False
    for name, value in NUMERIC_ENV.items():
        os.environ.setdefault(name, value)
    return "numpy" not in sys.modules
