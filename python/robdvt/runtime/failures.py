"""How a robdvt command fails, without importing anything heavy (cli.py maps these to exit codes).

Exit codes of every robdvt command: 0 done; 2 bad input or set-up (the message names the field,
file or channel); 3 the workflow failed (a fault, a refused path or command, a process that
ended, a timeout: the probe is not where it should be; or its results could not be written, as on
a full disk); 130 interrupted (SIGINT); 143 terminated (SIGTERM). On 3, 130 and 143 the controller was stopped before the command returned.
"""

from __future__ import annotations

EXIT_BAD_INPUT = 2
EXIT_WORKFLOW_FAILED = 3
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143


class WorkflowFailure(RuntimeError):
    """The controller did not do what was asked (the probe is not where it should be)."""


class ProcessEnded(WorkflowFailure):
    """A process the workflow needs (the controller, `seg serve`) ended: its status and its last
    stderr lines."""


def failure_record(failure: BaseException | None) -> dict | None:
    """What metrics.json says of a failure: its kind and message, and for the controller's own
    failures what it reported — the command during which it faulted, its mode and fault names
    (ControllerFault), the rejection kind (CommandRejected)."""
    if failure is None:
        return None
    record = {"kind": type(failure).__name__, "message": str(failure)}
    for attribute, key in (("commanded", "during"), ("mode", "mode"), ("names", "names"),
                           ("rejection_kind", "rejection_kind")):
        if hasattr(failure, attribute):
            record[key] = getattr(failure, attribute)
    return record


class Terminated(BaseException):
    """SIGTERM arrived: unwinds like KeyboardInterrupt so that every child is stopped."""
