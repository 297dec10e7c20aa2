"""Exceptions with one-line messages for the user, and the exit codes of the ``taichigran`` command."""

from enum import IntEnum


class ExitCode(IntEnum):
    """The exit codes of the ``taichigran`` command (the one place they are defined)."""

    OK = 0
    #: ``taichigran sweep``: some members failed (each is listed with its one-line error and log)
    FAILED = 1
    #: bad input, or a missing, damaged or unreadable file: one line on stderr naming it
    INPUT = 2
    #: the simulation left its valid domain; the last good checkpoint is kept
    SIMULATION = 3
    #: interrupted (SIGINT/SIGTERM); a checkpoint was written during shaking
    INTERRUPTED = 130


class InputError(ValueError):
    """Bad user input: a malformed preset, an unknown key, an unstable time step, a bad file."""


class DamagedFileError(InputError):
    """A file that exists but cannot be read back as it was written (truncated, overwritten, a
    checksum mismatch); the message starts with the file's path."""

    def __init__(self, path, detail: str = ""):
        self.path = str(path)
        super().__init__(f"{path}: damaged or unreadable" + (f" ({detail})" if detail else ""))


class SimulationError(RuntimeError):
    """The simulation left its valid domain (NaN, a particle outside the container, overflow)."""


class WriteError(OSError):
    """An output file could not be written (a full disk, a quota, an I/O error). Made as
    ``WriteError(errno, strerror, filename)``: ``filename`` names the file, ``strerror`` the
    cause. Whatever was written before is kept (the writers write through temporary files or
    flush in an order that leaves their files valid)."""
