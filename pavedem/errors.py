"""The exception tree of pavedem and the exit code each maps to."""

# Standard library only: imported by engine-side code as well.

__all__ = [
    "PavedemError",
    "InputError",
    "SetupError",
    "EngineMissingError",
    "RunFailedError",
    "OutputUnreadableError",
]


class PavedemError(Exception):
    """Base of every error pavedem raises on purpose."""

    exit_code = 1


class InputError(PavedemError):
    """User input refused before any work starts (exit code 2).

    The message names the field, the value and what was expected.
    """

    exit_code = 2

    def __init__(self, field: str, value, expected: str):
        # a NumPy scalar reads as its number ("nan", not "np.float64(nan)"); numpy is not imported here
        if type(value).__module__ == "numpy" and hasattr(value, "item") and getattr(value, "ndim", 1) == 0:
            value = value.item()
        self.field = field
        self.value = value
        self.expected = expected
        super().__init__(f"{field} = {value!r}: expected {expected}")


class SetupError(PavedemError):
    """The machine is not set up for the run (exit code 3)."""

    exit_code = 3


class EngineMissingError(SetupError):
    """An engine executable is not on this machine (exit code 3)."""

    def __init__(self, engine: str, install_hint: str, where: str = "on PATH"):
        self.engine = engine
        if where == "on PATH":
            super().__init__(f"{engine} was not found on PATH; install it with: {install_hint}")
        else:  # an override variable named a missing file: ``install_hint`` says what to do
            super().__init__(f"{engine} was not found {where}: {install_hint}")


class RunFailedError(PavedemError):
    """An engine run ended without its expected results (exit code 1).

    Carries the run directory, the command, the exit code and the tail of the log.
    """

    exit_code = 1

    def __init__(self, message: str, run_dir=None, command=None, returncode=None, log_tail: str = ""):
        self.run_dir = run_dir
        self.command = command
        self.returncode = returncode
        self.log_tail = log_tail
        text = message
        if run_dir is not None:
            text += f" (run directory {run_dir})"
        if log_tail:
            text += "\n--- end of the engine log ---\n" + log_tail
        super().__init__(text)


class OutputUnreadableError(PavedemError):
    """An engine ran but its outputs are missing, truncated or malformed (exit code 1)."""

    exit_code = 1
