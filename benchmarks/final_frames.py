"""Run every shipped scene (configs/*.yaml, configs/paper, configs/validation)
with the sphrun checkout at SRC and store each run's final frame and its
observables in one .npz, to compare two checkouts bit for bit:

    git worktree add /tmp/old <commit>
    SPHRUN_CACHE_DIR=/tmp/old-cache python benchmarks/final_frames.py /tmp/old /tmp/old.npz
    python benchmarks/final_frames.py . /tmp/new.npz
    python benchmarks/final_frames.py --compare /tmp/old.npz /tmp/new.npz

The comparison prints, per scene, whether every array is identical (not
close: identical) and exits 1 if any differs.
"""
import sys
import tempfile
import time
from pathlib import Path


def collect(src: Path, out: Path) -> None:
    sys.path.insert(0, str(src))
    import h5py
    import numpy as np

    import sphrun

    root = src / "configs"
    paths = sorted(root.glob("*.yaml")) + sorted((root / "paper").glob("*.yaml")) \
        + sorted((root / "validation").glob("*.yaml"))
    arrays = {}
    with tempfile.TemporaryDirectory() as tmp:
        for p in paths:
            key = f"{p.parent.name}/{p.stem}"
            t0 = time.perf_counter()
            res = sphrun.run(sphrun.load_config(p), Path(tmp) / key.replace("/", "_"))
            with h5py.File(res.outdir / "trajectory.h5", "r") as f:
                for name, grp in f["particles/fluid"].items():
                    if isinstance(grp, h5py.Group) and "value" in grp:
                        arrays[f"{key}:{name}"] = np.asarray(grp["value"][-1])
                for name, grp in f["observables"].items():
                    if isinstance(grp, h5py.Group) and "value" in grp:
                        arrays[f"{key}:obs:{name}"] = np.asarray(grp["value"][:])
            print(f"{key}: {res.status}, {res.steps} steps, {time.perf_counter() - t0:.1f} s", flush=True)
    np.savez(out, **arrays)


def compare(a: Path, b: Path) -> int:
    import numpy as np

    A, B = np.load(a), np.load(b)
    bad = 0
    for key in sorted(set(A.files) | set(B.files)):
        if key not in A.files or key not in B.files:
            print(f"{key}: only in {'first' if key in A.files else 'second'}")
            bad += 1
        elif A[key].shape != B[key].shape or not np.array_equal(A[key], B[key], equal_nan=True):
            print(f"{key}: differs")
            bad += 1
    scenes = sorted({k.split(":")[0] for k in A.files})
    print(f"{len(scenes)} scenes, {len(A.files)} arrays, {bad} differ")
    return 1 if bad else 0


if __name__ == "__main__":
    if sys.argv[1] == "--compare":
        sys.exit(compare(Path(sys.argv[2]), Path(sys.argv[3])))
    collect(Path(sys.argv[1]).resolve(), Path(sys.argv[2]))
