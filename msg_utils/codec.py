"""One codec for the suite's labelled arrays: estimates, observer states and commands, read by name.

Every per-tick array the nodes exchange is a ``std_msgs/Float64MultiArray`` whose single
``layout.dim[0].label`` names its elements, comma-separated, the last one ``stamp`` (the stamp of
the joint-state sample it belongs to; :func:`msg_utils.conversions.make_array`). A
:class:`Layout` is the schema of one such message: its element names, in the order the
algorithm produces them. :meth:`Layout.decode` reads a message **by name**: the labels it
carries may come in any order, the values are returned in the layout's order; a missing or an
unknown label is an error naming both lists. Consumers then take fields by name
(:meth:`Layout.field`, :meth:`Layout.fields`), never by a position they assume.

(A custom ``.msg`` would need rosidl's code generators, which come with a ROS installation, not
with the Jazzy wheels this project installs; docs/decisions.md, "Wire format".)
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .conversions import STAMP_LABEL, _deserialize, array_cdr, array_labels, make_array, read_array, read_array_cdr
from .errors import MalformedMessageError

FloatArray = NDArray[np.float64]

__all__ = ["Layout"]


@dataclass(frozen=True)
class Layout:
    """The element names of one labelled-array message type.

    Parameters
    ----------
    name
        What the message holds (used in error messages), e.g. ``"base-link estimate"``.
    labels
        Element names in the producer's order (no ``stamp``, no commas, no duplicates).
    """

    name: str
    labels: tuple[str, ...]
    _index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        labels = tuple(str(v) for v in self.labels)
        if len(set(labels)) != len(labels):
            raise MalformedMessageError(f"{self.name}: duplicate labels in {list(labels)}")
        if STAMP_LABEL in labels or any("," in lab for lab in labels):
            raise MalformedMessageError(f"{self.name}: labels must not contain ',' or {STAMP_LABEL!r}: {list(labels)}")
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "_index", {lab: i for i, lab in enumerate(labels)})

    def __len__(self) -> int:
        return len(self.labels)

    def index(self, name: str) -> int:
        """Position of element ``name`` in this layout's order.

        Raises
        ------
        MalformedMessageError
            If the layout has no element ``name``.
        """
        try:
            return self._index[name]
        except KeyError:
            raise MalformedMessageError(f"{self.name} has no element {name!r}; it has {list(self.labels)}") from None

    def indices(self, names: Iterable[str]) -> list[int]:
        """Positions of ``names`` (for reading several fields of many rows at once)."""
        return [self.index(n) for n in names]

    def field(self, values: Sequence[float] | FloatArray, name: str) -> float:
        """Element ``name`` of ``values`` (an array in this layout's order)."""
        return float(values[self.index(name)])

    def fields(self, values: FloatArray, names: Sequence[str]) -> FloatArray:
        """Elements ``names`` of ``values`` (rows in this layout's order: last axis), as a new array."""
        return np.asarray(values, dtype=float)[..., self.indices(names)].copy()

    def pack(self, named: dict[str, float]) -> FloatArray:
        """The values of ``named`` in this layout's order (every label exactly once)."""
        if set(named) != set(self.labels):
            raise MalformedMessageError(
                f"{self.name}: got elements {sorted(named)}, expected {list(self.labels)}")
        return np.array([float(named[k]) for k in self.labels])

    def encode(self, values: Sequence[float] | FloatArray, stamp: float) -> object:
        """A labelled ``Float64MultiArray`` of ``values`` (this layout's order) with ``stamp``."""
        return make_array(self.labels, values, stamp)

    def encode_cdr(self, values: Sequence[float] | FloatArray, stamp: float) -> bytes:
        """The CDR bytes of :meth:`encode` (``Publisher.publish(bytes)``; same labels, dims, data and stamp)."""
        return array_cdr(self.labels, values, stamp)

    def decode_cdr(self, data: bytes) -> tuple[FloatArray, float]:
        """:meth:`decode` of the CDR bytes of a ``raw=True`` subscription.

        The labels in this layout's order (every message this suite publishes) are read straight from the
        bytes; anything else (other order, missing labels, a corrupt message) is deserialized and goes
        through :meth:`decode`, so the values, the drops and the error messages are exactly those of
        :meth:`decode`.

        Raises
        ------
        MalformedMessageError
            As :meth:`decode`, and for bytes that are not a Float64MultiArray.
        """
        try:
            return read_array_cdr(data, self.labels)
        except MalformedMessageError:
            return self.decode(_deserialize(data, "Float64MultiArray"))

    def decode(self, msg: object) -> tuple[FloatArray, float]:
        """``(values, stamp)`` of a labelled array, the values in this layout's order, matched by name.

        Raises
        ------
        MalformedMessageError
            Labels missing or unknown (both lists named), size/offset inconsistent, NaN/Inf.
        """
        got = array_labels(msg)
        want = (*self.labels, STAMP_LABEL)
        if got == want:
            return read_array(msg, self.labels)
        if set(got) != set(want) or len(got) != len(want):
            missing = [k for k in want if k not in got]
            extra = [k for k in got if k not in want]
            raise MalformedMessageError(
                f"{self.name}: labels {list(got)} do not match {list(want)} (missing {missing}, unknown {extra})")
        values, stamp = read_array(msg, got[:-1]) if got[-1] == STAMP_LABEL else self._reordered(msg, got)
        names = [k for k in got if k != STAMP_LABEL]
        order = [names.index(k) for k in self.labels]
        return values[order].copy(), stamp

    def _reordered(self, msg: object, got: tuple[str, ...]) -> tuple[FloatArray, float]:
        """Values of a message whose ``stamp`` is not the last element (in the message's order, stamp moved last)."""
        data = np.array(list(msg.data), dtype=np.float64)  # type: ignore[attr-defined]
        if data.size != len(got) or msg.layout.data_offset != 0:  # type: ignore[attr-defined]
            raise MalformedMessageError(f"{self.name}: {data.size} data for {len(got)} labels")
        if not np.all(np.isfinite(data)):
            raise MalformedMessageError(f"{self.name} holds NaN/Inf: {data.tolist()}")
        s = got.index(STAMP_LABEL)
        return np.delete(data, s), float(data[s])
