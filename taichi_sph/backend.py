"""The one place that initialises Taichi.

Importing :mod:`taichi_sph` never calls ``ti.init``; :func:`init` does, once per
(arch, precision) choice.  Calling it again with the same choice is free, so several
simulations can be built one after another in one process.  A different choice resets
Taichi, which invalidates every field allocated before: simulations built earlier must
not be used after that (they check :func:`generation` and raise).
"""

from __future__ import annotations

import os

import taichi as ti

from .errors import BackendUnavailable

ARCHES = ("auto", "cpu", "gpu")
PRECISIONS = ("f32", "f64")

_current: dict = {"arch": None, "precision": None, "resolved": None, "generation": 0, "profiler": False}


VK_CPU_DEVICE = 4  # VkPhysicalDeviceType of a software rasteriser (lavapipe, SwiftShader)


def vulkan_device_types() -> list[int] | None:
    """VkPhysicalDeviceType of every Vulkan device (1 integrated, 2 discrete, 3 virtual GPU,
    4 CPU), asked of the Vulkan loader directly; None when there is no loader or it fails."""
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("vulkan")
    if name is None:
        return None
    try:
        vk = ctypes.CDLL(name)

        class InstanceInfo(ctypes.Structure):  # VkInstanceCreateInfo
            _fields_ = [("sType", ctypes.c_int), ("pNext", ctypes.c_void_p), ("flags", ctypes.c_uint32),
                        ("pApplicationInfo", ctypes.c_void_p), ("enabledLayerCount", ctypes.c_uint32),
                        ("ppEnabledLayerNames", ctypes.c_void_p), ("enabledExtensionCount", ctypes.c_uint32),
                        ("ppEnabledExtensionNames", ctypes.c_void_p)]

        info = InstanceInfo(1, None, 0, None, 0, None, 0, None)  # 1: VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO
        instance = ctypes.c_void_p()
        if vk.vkCreateInstance(ctypes.byref(info), None, ctypes.byref(instance)) != 0:
            return None
        try:
            count = ctypes.c_uint32(0)
            vk.vkEnumeratePhysicalDevices(instance, ctypes.byref(count), None)
            devices = (ctypes.c_void_p * count.value)()
            vk.vkEnumeratePhysicalDevices(instance, ctypes.byref(count), devices)
            types = []
            for dev in devices[: count.value]:
                props = (ctypes.c_uint32 * 1024)()  # VkPhysicalDeviceProperties fits in 4 KiB
                vk.vkGetPhysicalDeviceProperties(ctypes.c_void_p(dev), props)
                types.append(int(props[4]))  # apiVersion, driverVersion, vendorID, deviceID, deviceType
            return types
        finally:
            vk.vkDestroyInstance(instance, None)
    except (OSError, AttributeError):
        return None


SOFTWARE_VULKAN_ENV = "TAICHI_SPH_SOFTWARE_VULKAN"  # "1": gpu and auto run on Vulkan, software device or not


def _resolve_gpu() -> object | None:
    """The first GPU backend this Taichi build supports, or None.  Vulkan counts only with a
    hardware device: Mesa's software rasteriser (lavapipe) is slower than the CPU backend.
    With TAICHI_SPH_SOFTWARE_VULKAN=1 Vulkan is the GPU backend (of ``gpu`` and ``auto``),
    software device or not: the
    GPU code path (the same kernels and parallel binning as on a GPU) checked where no GPU
    is (tests/test_gpu_path.py)."""
    from taichi.lang.misc import is_arch_supported

    ti.set_logging_level(ti.ERROR)  # a missing driver is the expected answer, not a warning
    software = os.environ.get(SOFTWARE_VULKAN_ENV) == "1"
    for arch in ((ti.vulkan,) if software else (ti.cuda, ti.metal, ti.vulkan)):
        try:
            if arch == ti.vulkan and not software:
                types = vulkan_device_types()
                if types is not None and all(t == VK_CPU_DEVICE for t in types):
                    continue
            if is_arch_supported(arch):
                return arch
        except Exception:  # a backend that cannot even be queried is unavailable
            continue
    return None


def init(arch: str = "auto", precision: str = "f32", *, cpu_threads: int | None = None,
         kernel_profiler: bool | None = None) -> str:
    """Initialise Taichi; return the backend in use (``"x64"``, ``"cuda"``, ...).

    arch: ``"auto"`` (CUDA/Metal/Vulkan when present, else CPU), ``"cpu"`` or ``"gpu"``
    (error when no GPU backend works).  precision: ``"f32"`` (default) or ``"f64"``, the
    type of every real-valued field and literal.  kernel_profiler: Taichi's per-kernel
    timing (benchmarks only; it slows every launch); None keeps the current setting.
    """
    if arch not in ARCHES:
        raise ValueError(f"arch must be one of {ARCHES}, got {arch!r}")
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    if kernel_profiler is None:
        kernel_profiler = _current["profiler"]
    threads = cpu_threads or int(os.environ.get("TAICHI_SPH_CPU_THREADS", "0")) or None
    if (_current["arch"] == arch and _current["precision"] == precision and _current["profiler"] == kernel_profiler
            and _current.get("threads") == threads):
        return _current["resolved"]
    if arch == "cpu":
        target = ti.cpu
    else:
        target = _resolve_gpu()
        if target is None:
            if arch == "gpu":
                # refused before any reset: the runtime in use (and its simulations) stays valid
                raise BackendUnavailable("--arch gpu: expected a working GPU backend (CUDA, Metal or Vulkan), "
                                         "found none; use --arch cpu or auto")
            target = ti.cpu
    if _current["arch"] is not None:
        ti.reset()
    kwargs = dict(
        arch=target,
        default_fp=ti.f32 if precision == "f32" else ti.f64,
        default_ip=ti.i32,
        log_level=ti.WARN,
        offline_cache=True,
        kernel_profiler=kernel_profiler,
    )
    if threads and target == ti.cpu:
        kwargs["cpu_max_num_threads"] = threads
    ti.init(**kwargs)
    _current.update(arch=arch, precision=precision, resolved=str(target).split(".")[-1], profiler=kernel_profiler,
                    threads=threads)
    _current["generation"] += 1
    return _current["resolved"]


def resolve(arch: str = "auto") -> str:
    """The backend :func:`init` would start (``"x64"``, ``"cuda"``, ...) without starting it;
    BackendUnavailable for ``"gpu"`` without one."""
    if arch not in ARCHES:
        raise ValueError(f"arch must be one of {ARCHES}, got {arch!r}")
    target = ti.cpu if arch == "cpu" else _resolve_gpu()
    if target is None:
        if arch == "gpu":
            raise BackendUnavailable("--arch gpu: expected a working GPU backend (CUDA, Metal or Vulkan), "
                                     "found none; use --arch cpu or auto")
        target = ti.cpu
    return str(target).split(".")[-1]


def is_initialised() -> bool:
    return _current["arch"] is not None


def generation() -> int:
    """Counter that changes whenever Taichi is re-initialised."""
    return _current["generation"]


def precision() -> str:
    return _current["precision"] or "f32"


def real_dtype():
    return ti.f32 if precision() == "f32" else ti.f64


def numpy_real():
    import numpy as np

    return np.float32 if precision() == "f32" else np.float64
