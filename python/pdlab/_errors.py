"""pdlab's exceptions: one class per exit-code class of the command line.

str(error) is the one-line message the command line prints after "pdlab: error: " (bad input) or
"pdlab: <status>: " (a run that ended otherwise than completed); `exit_code` is the exit code
`pdlab run` gives for the same case, `status` the summary.json status.
"""


class Error(Exception):
    """Any pdlab failure. `result`: the run's (partial) Result where there is one, else None."""

    exit_code = 1
    status = "failed"

    def __init__(self, message, result=None, **attrs):
        super().__init__(message)
        self.message = message
        self.result = result
        for k, v in attrs.items():
            setattr(self, k, v)


class RunError(Error):
    """An I/O or internal failure (exit code 1)."""


class InputError(Error, ValueError):
    """Bad input: the experiment file, a --set override, a parameter (exit code 2). Names the
    file, the line (0 when unknown) and the key, as attributes too; nothing was written."""

    exit_code = 2
    status = "error"
    file = ""
    line = 0
    key = ""


class UnstableError(Error):
    """The run went unstable: NaN/Inf or an energy blow-up (exit code 3); the message says why."""

    exit_code = 3
    status = "unstable"


class InterruptedError(Error, KeyboardInterrupt):  # noqa: A001 (pdlab.InterruptedError, as the CLI's class)
    """The run stopped cleanly on Ctrl-C (SIGINT), SIGTERM or on request (exit code 130). A
    KeyboardInterrupt too, so that code which handles Ctrl-C handles this one."""

    exit_code = 130
    status = "interrupted"


BY_EXIT_CODE = {1: RunError, 2: InputError, 3: UnstableError, 130: InterruptedError}


def for_run(exit_code, message, result=None):
    """The exception for a run that ended with `exit_code`."""
    return BY_EXIT_CODE.get(exit_code, RunError)(message, result=result)
