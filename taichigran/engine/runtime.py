"""Taichi initialization: once per process, with the arch and thread count of the config.

Compilation: Taichi compiles the kernels of each new engine (a new N, box or neighbour grid) at
its first step. ``TAICHIGRAN_QUICK_COMPILE=1`` in the environment turns Taichi's advanced IR
optimization off: kernels compile about 3x faster and the step runs about 20-40 % slower, with
bitwise the same results (IEEE arithmetic either way, ``fast_math`` off). It serves short runs
(trying a preset, the sandbox) and the test suite, which builds hundreds of small engines; long
runs keep the default.
"""

from __future__ import annotations

import os

_current: dict | None = None

#: Taichi backends that cannot compile the engine: its f64 sin and cos (vulkan and the other
#: SPIR-V backends), any f64 (metal)
NO_ENGINE_BACKENDS = ("vulkan", "metal", "opengl", "gles", "dx11", "dx12")

_ARCH_NAMES = {"cpu": "cpu", "gpu": "gpu", "cuda": "cuda", "vulkan": "vulkan", "metal": "metal", "opengl": "opengl"}


def init_taichi(arch: str = "cpu", threads: int = 0, debug: bool = False) -> dict:
    """Initialize Taichi with f64 defaults if it is not initialized yet; return the settings in force.

    arch: one of cpu, gpu, cuda, vulkan, metal, opengl (gpu = the best available GPU backend);
    threads: CPU threads (0 = all cores; more than the cores: the cores). A second call with other settings keeps the first ones
    (Taichi can be initialized once per process without losing every field) and says so in the result.
    """
    global _current
    import taichi as ti

    if _current is not None:
        return dict(_current, reused=True, requested={"arch": arch, "threads": threads})
    kwargs = dict(
        arch=getattr(ti, _ARCH_NAMES[arch]),
        default_fp=ti.f64,
        default_ip=ti.i32,
        offline_cache=True,
        fast_math=False,  # IEEE arithmetic: bitwise-reproducible, the same in every kernel
        # Taichi's warnings (e.g. its offline cache's lock taken by a concurrent run: the cache is
        # then skipped, results do not change) would break our one-line errors; debug shows them
        log_level=ti.WARN if debug else ti.ERROR,
        debug=debug,
        advanced_optimization=not quick_compile(),
    )
    if threads:  # more threads than the cores run as many as the cores (Taichi's setting is an int32)
        kwargs["cpu_max_num_threads"] = min(int(threads), os.cpu_count() or 1)
    ti.init(**kwargs)
    actual = ti.lang.impl.current_cfg().arch
    _current = {"arch": arch, "threads": threads, "backend": str(actual).split(".")[-1], "quick_compile": quick_compile()}
    return dict(_current, reused=False)


def quick_compile() -> bool:
    """Whether TAICHIGRAN_QUICK_COMPILE asks for the quick compilation (module docstring)."""
    return os.environ.get("TAICHIGRAN_QUICK_COMPILE", "").strip().lower() in ("1", "true", "yes", "on")


def current() -> dict | None:
    """The settings Taichi was initialized with, or None."""
    return _current
