"""Writing files safely (io/files.py): the failed write named from an OSError or from HDF5's
report inside h5py's errors, and a file written whole or not at all."""

import errno
import os

import pytest

from taichigran.errors import WriteError
from taichigran.io.files import is_out_of_space, write_failure, written

HDF5_FLUSH = ("Unable to synchronously flush file (file write failed: time = Thu Dec 24 05:49:44 2026\n, filename = "
              "'/x/trajectory.h5', file descriptor = 5, errno = 28, error message = 'No space left on device', "
              "buf = 0x559c60cc3fc6, total write size = 630, bytes this sub-write = 630, offset = 2727936)")


def test_a_failed_write_is_named_with_its_file_and_cause():
    w = write_failure(RuntimeError(HDF5_FLUSH), "/run/trajectory.h5")
    assert isinstance(w, WriteError) and isinstance(w, OSError)
    assert (w.errno, w.strerror, w.filename) == (errno.ENOSPC, "No space left on device", "/run/trajectory.h5")
    assert is_out_of_space(w)
    w = write_failure(OSError(errno.EDQUOT, "Disk quota exceeded"), "/run/a.png")
    assert (w.errno, w.filename) == (errno.EDQUOT, "/run/a.png") and is_out_of_space(w)
    w = write_failure(OSError(errno.EIO, "Input/output error"), "p")
    assert w.strerror == "Input/output error" and not is_out_of_space(w)
    # not a failed write: a bug, a read failure, an OSError without errno
    assert write_failure(RuntimeError("Can't open object"), "p") is None
    assert write_failure(OSError("file read failed: errno = 5, error message = 'Input/output error'"), "p") is None
    assert write_failure(ValueError("x"), "p") is None


def test_written_replaces_the_file_whole_or_leaves_it_as_it_was(tmp_path):
    path = tmp_path / "summary.json"
    with written(path) as tmp:
        open(tmp, "w").write("first")
    assert path.read_text() == "first" and os.listdir(tmp_path) == ["summary.json"]
    with pytest.raises(WriteError) as err:
        with written(path) as tmp:
            open(tmp, "w").write("half of the sec")
            raise OSError(errno.ENOSPC, "No space left on device")
    assert err.value.filename == str(path) and err.value.strerror == "No space left on device"
    assert path.read_text() == "first" and os.listdir(tmp_path) == ["summary.json"]
    with pytest.raises(KeyError):  # anything else passes through, the file kept all the same
        with written(path) as tmp:
            open(tmp, "w").write("x")
            raise KeyError("bug")
    assert path.read_text() == "first" and os.listdir(tmp_path) == ["summary.json"]
