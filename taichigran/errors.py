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


def one_line(exc) -> str:
    """An exception's message (ours: whole sentences) on one line: its lines joined by spaces."""
    return " ".join(str(exc).split())


def first_line(exc: BaseException) -> str:
    """The first line of an error's message (a library's, which may run on), else its type's
    name: for the one-line messages that quote it."""
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


#: the exceptions a command reports in one line with an exit code (:func:`exit_status`); any
#: other one is a bug and shows its traceback
REPORTED = (InputError, OSError, ImportError, SimulationError, KeyboardInterrupt)


def exit_status(exc: BaseException) -> tuple[ExitCode, str]:
    """The one error-to-exit-code map, of the ``taichigran`` command and of a sweep's members:
    (exit code, one-line message) of an exception of :data:`REPORTED`. Bad input, a missing,
    damaged or unreadable file and a missing dependency exit 2 ("error: ..."), a simulation that
    failed 3 ("simulation failed ..."), an interruption 130 ("interrupted")."""
    if isinstance(exc, InputError):
        return ExitCode.INPUT, f"error: {one_line(exc)}"
    if isinstance(exc, OSError):  # a file that cannot be read or written, outside the readers' own checks
        where = f"{exc.filename}: " if exc.filename else ""
        return ExitCode.INPUT, f"error: {where}{one_line(exc.strerror or exc)}"
    if isinstance(exc, ImportError):
        return ExitCode.INPUT, f"error: the command is not available in this installation: {one_line(exc)}"
    if isinstance(exc, SimulationError):
        return ExitCode.SIMULATION, f"simulation failed {one_line(exc)}"
    if isinstance(exc, KeyboardInterrupt):
        return ExitCode.INTERRUPTED, "interrupted"
    raise TypeError(f"{type(exc).__name__} is not an exception the commands report (a bug)") from exc
