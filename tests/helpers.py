"""Import-able copies of the conftest helpers (``from helpers import ...``)."""

from conftest import PAPER_TARGET, assert_finite, finite_difference_jacobian

__all__ = ["PAPER_TARGET", "assert_finite", "finite_difference_jacobian"]
