"""Every dataset of an HDF5 file (or of one group of it) as numpy arrays: the tests' one dump of
a file's tree, for bitwise comparisons of trajectories."""

import h5py


def h5_tree(path, group: str = "/") -> dict:
    """name (relative to ``group``) -> array of every dataset under ``group``, in h5py's visiting
    order (by name). Opened without HDF5's file lock (a test may read a copy a run still holds),
    or with it where this process holds the file open already (HDF5 refuses a second open with
    another locking flag)."""
    out = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            out[name] = obj[()]

    try:
        f = h5py.File(path, "r", locking=False)
    except OSError as exc:
        if "locking flag values don't match" not in str(exc):
            raise
        f = h5py.File(path, "r")
    with f:
        f[group].visititems(visit)
    return out
