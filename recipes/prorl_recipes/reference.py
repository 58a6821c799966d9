"""The classical reference controllers by their config name (``controller=``), which
``recipes/reference.py`` validates as the learned controllers are (:mod:`torchrl_prorl.controllers`)."""
from __future__ import annotations

from torchrl_prorl.controllers import lqr_policy, swing_up_policy

CONTROLLERS = {"lqr": lqr_policy, "swing_up": swing_up_policy}
