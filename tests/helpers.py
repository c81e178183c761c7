"""Import-able copies of the conftest helpers (``from helpers import ...``)."""

import signal

from conftest import PAPER_TARGET, assert_finite, finite_difference_jacobian

__all__ = ["PAPER_TARGET", "assert_finite", "default_sigint", "finite_difference_jacobian"]


def default_sigint() -> None:
    """``preexec_fn`` of a child that a test interrupts with SIGINT (Ctrl-C).

    A shell without job control starts background commands with SIGINT ignored, and
    an ignored signal stays ignored across exec: Python then installs no
    KeyboardInterrupt handler and the child never sees the test's Ctrl-C. Resetting
    the disposition makes the test independent of how its runner was started.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)
