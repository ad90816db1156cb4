"""Peer benchmark: lbmpy's generated D2Q9 kernel (pull, SoA) on a periodic box.

Usage: python lbmpy_kernel.py [--nx 200 --ny 200 --method trt|bgk --precision f64|f32
                               --steps N --json]

Times the generated stream-collide kernel alone (`kernel_mlups`) and together with the
ghost-layer copies that make the box periodic (`mlups`, what `rheosweep bench kernel` measures:
a full periodic step). Needs Python >= 3.12 and `pip install lbmpy` (docs/performance.md).
"""
import argparse
import json
import platform
import sys
import time

import numpy as np
import pystencils as ps
from lbmpy import LBMConfig, LBMOptimisation, LBStencil, Method, Stencil, create_lb_function


def vector_target():
    flags = open("/proc/cpuinfo").read()
    if " avx512f " in flags:
        return ps.Target.X86_AVX512
    if " avx2 " in flags:
        return ps.Target.X86_AVX
    return ps.Target.GenericCPU


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--nx", type=int, default=200)
    p.add_argument("--ny", type=int, default=200)
    p.add_argument("--method", choices=["trt", "bgk"], default="trt")
    p.add_argument("--precision", choices=["f64", "f32"], default="f64")
    p.add_argument("--steps", type=int, default=0, help="0: as many as fit in ~1 s")
    p.add_argument("--json", action="store_true")
    p.add_argument("--scalar", action="store_true", help="no explicit vectorisation")
    p.add_argument("--ieee", action="store_true",
                   help="compile with -O3 instead of pystencils' default -Ofast (no -ffast-math)")
    a = p.parse_args()

    dtype = np.float64 if a.precision == "f64" else np.float32
    stencil = LBStencil(Stencil.D2Q9)
    omega = 1.0 / 0.8  # tau = 0.8, like `bench kernel`
    if a.method == "trt":
        cfg = LBMConfig(stencil=stencil, method=Method.TRT, relaxation_rate=omega,
                        compressible=True, streaming_pattern="pull")
    else:
        cfg = LBMConfig(stencil=stencil, method=Method.SRT, relaxation_rate=omega,
                        compressible=True, streaming_pattern="pull")
    gl = 1
    shape = (a.nx + 2 * gl, a.ny + 2 * gl, 9)
    src = np.zeros(shape, dtype=dtype, order="F")  # SoA: x fastest, q slowest
    dst = np.zeros_like(src)
    w = np.array([4 / 9] + [1 / 9] * 4 + [1 / 36] * 4, dtype=dtype)
    src[...] = w
    src_f = ps.Field.create_from_numpy_array("src", src, index_dimensions=1)
    dst_f = ps.Field.create_from_numpy_array("dst", dst, index_dimensions=1)
    opt = LBMOptimisation(symbolic_field=src_f, symbolic_temporary_field=dst_f)
    # Explicit AVX-512 vectorisation (pystencils' intrinsics, fixed unit stride in x) when the
    # CPU has it, as lbmpy's own benchmarks do; --scalar leaves it to the C compiler.
    kcfg = ps.CreateKernelConfig(default_dtype=("float64" if a.precision == "f64" else "float32"))
    if not a.scalar:
        kcfg = ps.CreateKernelConfig(
            target=vector_target(),
            default_dtype=("float64" if a.precision == "f64" else "float32"),
            cpu=ps.codegen.config.CpuOptions(
                vectorize=ps.codegen.config.VectorizationOptions(
                    enable=True, assume_inner_stride_one=True)))
    if a.ieee:
        # pystencils' JIT compiles with -Ofast by default (`CompilerInfo.optlevel = "fast"`):
        # -ffast-math lets the compiler reassociate sums and, in f32, replace the division by
        # ρ with an approximate reciprocal (vrcpps and a Newton step). -O3 keeps IEEE
        # arithmetic, as rheosweep's kernel does (its results are reproducible to the bit).
        from pystencils.jit import CpuJit
        from pystencils.jit.cpu import CompilerInfo
        kcfg.jit = CpuJit(compiler_info=CompilerInfo.get_default(optlevel="3"))
    kernel = create_lb_function(lbm_config=cfg, lbm_optimisation=opt, config=kcfg)

    def periodic(f):
        f[0, :, :] = f[-2, :, :]
        f[-1, :, :] = f[1, :, :]
        f[:, 0, :] = f[:, -2, :]
        f[:, -1, :] = f[:, 1, :]

    def run(n, with_ghosts):
        nonlocal src, dst
        t0 = time.perf_counter()
        for _ in range(n):
            if with_ghosts:
                periodic(src)
            kernel(src=src, dst=dst)
            src, dst = dst, src
        return time.perf_counter() - t0

    run(20, True)
    steps = a.steps
    if steps == 0:
        t = run(50, True)
        steps = max(50, int(1.0 / max(t / 50, 1e-9)))
    cells = a.nx * a.ny
    t_full = run(steps, True)
    t_kernel = run(steps, False)
    out = {
        "peer": "lbmpy",
        "lbmpy": __import__("lbmpy").__version__,
        "pystencils": ps.__version__,
        "python": platform.python_version(),
        "nx": a.nx, "ny": a.ny, "method": a.method, "precision": a.precision,
        "steps": steps, "vectorised": not a.scalar, "fast_math": not a.ieee,
        "mlups": cells * steps / t_full / 1e6,
        "kernel_mlups": cells * steps / t_kernel / 1e6,
        "wall_s": t_full,
    }
    if a.json:
        print(json.dumps(out))
    else:
        print(f"lbmpy {out['lbmpy']} {a.method} {a.precision} {a.nx}x{a.ny}: "
              f"{out['mlups']:.1f} MLUPS with periodic copies, {out['kernel_mlups']:.1f} kernel only "
              f"({steps} steps)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
