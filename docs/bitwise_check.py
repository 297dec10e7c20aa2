"""Bitwise before/after check of a change that must not change any arithmetic.

Run each half with the package to check first on PYTHONPATH (a checkout of the code before,
then the code after), then compare::

    PYTHONPATH=BEFORE python3 docs/bitwise_check.py bench before-bench.npz
    PYTHONPATH=BEFORE python3 -m taichigran run quick --out before-quick --no-analyze --quiet \
        --set run.threads=1 [--set shaking.duration=0.2]
    (the same with AFTER)
    python3 docs/bitwise_check.py compare before-bench.npz after-bench.npz
    python3 docs/bitwise_check.py compare before-quick/trajectory.h5 after-quick/trajectory.h5

``bench`` writes the final engine states (every array of ``Simulation.get_state``) of the
benchmark's 20k packing after 1 + 300 shaken steps at the bench's dt, frictionless and with
xmu = 0.1, on one CPU thread (the trajectory is bitwise the same for any thread count; one
thread keeps a loaded machine from stalling the spin barriers). The packing is the bench's
own (settled once, cached under TAICHIGRAN_CACHE), so both halves start from the same bed.
``compare`` compares every array (npz) or every dataset (HDF5) bit for bit and prints one line
per difference; exit 0 when all are equal, 1 otherwise.
"""

import sys

import numpy as np


def bench_states(out: str) -> None:
    try:
        from taichigran.benchmark import speed as bench
    except ImportError:  # the code before the benchmark package
        from taichigran import bench
    import taichigran

    print(f"taichigran from {taichigran.__file__}")
    packing = bench.ordered(bench.packing_for(bench.PAPER_N, bench.PAPER_N, "cpu", 1, print), "sorted")
    arrays = {}
    for xmu in (0.0, 0.1):
        result = bench.time_engine(packing, xmu, 300, 1, "cpu", 1)
        for key, value in result["state"].items():
            arrays[f"xmu{xmu:g}/{key}"] = np.asarray(value)
        print(f"xmu = {xmu:g}: {result['steps_run']} steps, {result['ms_per_step']:.2f} ms/step")
    np.savez(out, **arrays)


def arrays_of(path: str) -> dict:
    if path.endswith(".npz"):
        with np.load(path) as data:
            return {k: data[k] for k in data.files}
    import h5py

    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]
        f.visititems(visit)
    return out


def same_bits(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    if a.dtype.kind in "OSUV":
        return a.tobytes() == b.tobytes() if a.dtype.kind != "O" else bool(np.all(a == b))
    return np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes()


def compare(path_a: str, path_b: str) -> int:
    a, b = arrays_of(path_a), arrays_of(path_b)
    bad = 0
    for name in sorted(set(a) | set(b)):
        if name not in a or name not in b:
            print(f"{name}: only in {path_a if name in a else path_b}")
            bad += 1
        elif not same_bits(a[name], b[name]):
            print(f"{name}: differs")
            bad += 1
    print(f"{len(set(a) & set(b))} arrays compared, {bad} differ")
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "bench":
        bench_states(sys.argv[2])
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    else:
        sys.exit(__doc__)
