"""Pinocchio's ``Data`` for a model, created only within the memory budget.

``model.createData()`` allocates, besides the kinematics, the second-order derivative
tensors of the dynamics (``d2tau_dqdq`` and its kin, each n × n × n doubles): about
64 n³ bytes, measured on chains of 50–300 joints (10 MiB at n = 50, 512 MiB at n = 200,
1.7 GiB at n = 300) and about 3 s per GiB. smm_pin uses only the kinematics, but there is
no smaller ``Data``; so a :class:`~smm_pin.kinematics.robot.Robot` creates its data on
first use (``smm info`` never does) and every creation is checked against
:func:`smm_pin.validation.memory_budget` first.
"""

from __future__ import annotations

import pinocchio as pin

from ..validation import check_memory

__all__ = ["data_bytes", "new_data"]


def data_bytes(nv: int) -> float:
    """Estimated size [bytes] of Pinocchio's ``Data`` for ``nv`` velocity coordinates."""
    return 64.0 * nv**3 + 4096.0 * nv**2 + 65536.0 * nv


def new_data(model: pin.Model) -> pin.Data:
    """``model.createData()`` after checking its size against the memory budget.

    Raises:
        MemoryBudgetExceeded: the estimate of :func:`data_bytes` is over the budget.
    """
    check_memory(
        f"Pinocchio's data for a model with {model.nv} joints (its derivative tensors grow as n³)",
        data_bytes(int(model.nv)),
        "lock joints (--lock) to make the model smaller",
    )
    return model.createData()
