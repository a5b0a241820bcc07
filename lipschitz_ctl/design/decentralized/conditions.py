"""A checked sufficient condition with its numbers, as reported by the designs."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from ...errors import AssumptionError

Relation = Literal["<", ">", "<=", ">="]


@dataclass(frozen=True)
class ConditionCheck:
    """``lhs relation rhs`` for one subsystem, e.g. (3.64): δ(…) > √(2(γ² + ηᵢ)).

    Attributes
    ----------
    name
        Thesis label, e.g. ``"(3.64)"``, ``"(3.71')"``, ``"Lemma 3.7"``.
    subsystem
        Number i of the subsystem, 1-based as in the thesis.
    lhs, rhs
        The two numbers compared.
    relation
        How they must compare for the condition to hold.
    statement
        The condition in words/symbols with the numbers.
    required
        Whether the design depends on it (``False`` for conditions reported
        for information only, e.g. the printed form of (3.71)).
    """

    name: str
    subsystem: int
    lhs: float
    rhs: float
    relation: Relation
    statement: str
    required: bool = True

    @property
    def satisfied(self) -> bool:
        """Whether ``lhs relation rhs`` holds."""
        if self.relation == "<":
            return self.lhs < self.rhs
        if self.relation == "<=":
            return self.lhs <= self.rhs
        if self.relation == ">":
            return self.lhs > self.rhs
        return self.lhs >= self.rhs

    @property
    def slack(self) -> float:
        """How far inside the condition: ``rhs - lhs`` for < and ``lhs - rhs`` for >."""
        return self.rhs - self.lhs if self.relation in ("<", "<=") else self.lhs - self.rhs

    def as_dict(self) -> dict[str, Any]:
        """JSON-able form (what ``design --json`` prints under ``conditions``)."""
        return {
            "name": self.name,
            "subsystem": self.subsystem,
            "lhs": self.lhs,
            "relation": self.relation,
            "rhs": self.rhs,
            "satisfied": self.satisfied,
            "slack": self.slack,
            "statement": self.statement,
            "required": self.required,
        }

    def require(self) -> None:
        """Raise :class:`AssumptionError` naming the condition and its numbers if it fails."""
        if not self.satisfied:
            raise AssumptionError(
                self.name,
                f"subsystem {self.subsystem}: {self.statement} does not hold "
                f"({self.lhs:.6g} {self.relation} {self.rhs:.6g} is false)",
                subsystem=self.subsystem,
                lhs=self.lhs,
                rhs=self.rhs,
            )
