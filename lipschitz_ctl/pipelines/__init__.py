"""Tick pipelines: the scenarios' algorithms behind the uniform ``update(t, period, inputs)`` interface.

Each class wraps the pure library classes of one algorithm (estimator, observer, control law)
as a :class:`~lipschitz_ctl.runtime.ticks.TickAlgorithm` or
:class:`~lipschitz_ctl.runtime.ticks.ControlLaw`. The same objects run offline, behind the
nodes and in the bag replay; a scenario's runtime declaration builds them.
"""
