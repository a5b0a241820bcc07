"""Pure (rclpy-free) runtime pieces shared by the nodes, the harness and the offline loops.

What keeps the actuator safe and the loop honest lives here, testable without ROS:
:mod:`.admission` (which stamped inputs a node accepts), :mod:`.command_policy`
(what effort the plant applies each period: fresh, late, held, ramped to zero,
soft restart, saturation), :mod:`.health` (REP-107 style frequency and
staleness status), :mod:`.ring` (bounded logs and a latency histogram) and
:mod:`.origin` (the experiment's time origin shared by every node).

How a scenario reaches the nodes: :mod:`.spec` (the :class:`~.spec.ScenarioRuntime` a scenario
declares once), :mod:`.registry` (runtimes by name, from the entry-point group
``lipschitz_ctl.runtimes``) and :mod:`.ticks` (the ``update(t, period, inputs)`` interface of
every algorithm behind a node; docs/architecture.md).
"""
