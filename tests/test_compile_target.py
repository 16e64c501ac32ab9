"""The compiled kernels' CPU model (numerics/compile_target.py): LLVM's generic model unless
the user names a CPU, in the compiled code itself."""

import os
import subprocess
import sys

#: Imports the package, compiles one kernel, prints numba's CPU name and the CPU name the
#: compiled code's codegen carries (its cache key's).
_PROBE = """
import numpy as np
import puma_redundancy, numba
from puma_redundancy.numerics.linalg import closest_solution
from numba.core.registry import cpu_target
closest_solution(np.eye(2, 3), np.ones(2), np.zeros(3))
print(numba.config.CPU_NAME, cpu_target.target_context.codegen().magic_tuple()[1])
"""


def _probe(env_cpu=None, before=""):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CPU_NAME"}
    if env_cpu is not None:
        env["NUMBA_CPU_NAME"] = env_cpu
    out = subprocess.run([sys.executable, "-c", before + _PROBE], env=env, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def test_the_kernels_compile_for_the_generic_model_by_default():
    assert _probe() == ["generic", "generic"]


def test_a_cpu_named_in_the_environment_is_kept():
    assert _probe("haswell") == ["haswell", "haswell"]


def test_a_cpu_set_in_numba_before_the_import_is_kept():
    assert _probe(before="import numba\nnumba.config.CPU_NAME = 'skylake'\n") == ["skylake", "skylake"]
