"""XLA's CPU options for aerosid's large estimation kernels (filter error, frequency-domain OE).

LLVM's level-1 optimisation and XLA's classic loop emitters compile the
differentiated filter and the frequency-domain estimation loop in about half the
time and run them no slower (HFB-320 filter error: the sensitivity kernel 2.4 ->
1.5 s CPU to compile, 11 -> 5 ms a call; frequency-domain example 7.1: 1.9 -> 1.0 s).
They change the program's rounding (the order of some reductions), not what it
computes. Compiling the kernel as one LLVM module instead of parts compiled in
parallel (``xla_cpu_parallel_codegen_split_count``) saves each part's set-up, CPU
time that parallel threads do not win back (HFB-320 filter error's three kernels:
1.22 -> 0.98 s CPU to compile), and gives the same machine code.
"""

from __future__ import annotations

from functools import cache

from aerosid.models._jax import cpu_options

__all__ = ["cpu_compiler_options"]

_CPU_COMPILE = {"xla_backend_optimization_level": 1, "xla_cpu_use_fusion_emitters": False,
                "xla_cpu_parallel_codegen_split_count": 1}


@cache
def cpu_compiler_options() -> dict | None:
    """The options above on the CPU backend, else None (an XLA that lacks one of them compiles
    without them: :func:`aerosid.models._jax.known_options`)."""
    return cpu_options(_CPU_COMPILE)
