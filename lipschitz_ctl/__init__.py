"""lipschitz_ctl: adaptive output feedback control of nonlinear systems.

The design library (``lipschitz_ctl.design``) and the runtime algorithms
(``estimation``, ``controllers``) import no ROS; ``nodes`` and ``msg_utils``
are the thin ROS 2 adapters.
"""

__version__ = "0.1.0"
