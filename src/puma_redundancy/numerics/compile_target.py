"""The CPU model numba compiles the project's kernels for.

numba compiles for the host CPU by default: its instruction set and LLVM's cost model of
that CPU. The kernels here are loops over arrays of a few to a few hundred entries (up to
7 joints, 6 task rows), and on some hosts, compiled with LLVM's model of the CPU, they run
up to 2–3 times slower than compiled with LLVM's generic x86-64 model and the same
instruction set (measured on an AMD Zen 5 host:
``docs/benchmark.md``, "The compiled kernels' CPU model"). So, unless the user names a CPU
(``NUMBA_CPU_NAME``), the project asks numba for the generic model. The setting is
numba's, for the whole process: it applies to every function numba compiles after the
package is imported, the user's too; a process that compiled numba code before importing
the package keeps the model it compiled with.

**Inlining.** A call from one compiled function to another that allocates arrays updates
the reference count of each array argument on entry and on exit, atomically, where numba
cannot prove the updates cancel. For the functions of a control step that take a dozen
arrays and do little else (the capsule penalty's pieces, the extended system's assembly)
those updates cost about as much as the body, so they are compiled with numba's
``inline="always"``: their body is merged into each compiled caller, and the argument
updates with it. The large kernels they call stay separate functions (inlining those
multiplies the compile time for little further gain: ``docs/benchmark.md``).
"""

from __future__ import annotations

import os

import numba

#: numba's CPU name where the user sets none: LLVM's generic model of the host's
#: architecture (the host's instruction-set features are kept, numba's default).
CPU_NAME = "generic"


def choose_cpu_model() -> str:
    """Set numba's CPU name to :data:`CPU_NAME` where neither ``NUMBA_CPU_NAME`` nor
    ``numba.config.CPU_NAME`` names one; the CPU name in effect ("" or None: the host's)."""
    if os.environ.get("NUMBA_CPU_NAME") is None and numba.config.CPU_NAME is None:
        numba.config.CPU_NAME = CPU_NAME
    return numba.config.CPU_NAME


choose_cpu_model()
