"""The modified form (4.14)-(4.15) of a system of class (4.13), with reduction.

(4.15) stacks p+1 copies of z: copy k ≤ p pairs z with θ_k (entries
``g_z,kj``), copy p+1 pairs z with the known 1 (entries ``f_z,j``), so that
``θᵀG_z z + f_zᵀz = ZᵀGΘ`` with G diagonal. Each entry ``(k, j)`` of Z, Θ, a,
B, f, G is one *component* here. A component whose G entry is identically
zero (declared in :class:`~lipschitz_ctl.design.adaptive.system.AdaptiveSystem`
or zero on every sampled state) is dropped, as in Example 4.1, unless

* it is needed to close the z-dynamics of its copy (B_z couples it to a kept
  entry), or
* it is named in ``keep`` (e.g. to reproduce the thesis's Example 4.2 layout),

in which case its Z entry is still propagated by the observer. When every
entry of a copy k ≤ p is dropped but ``f_θk`` is not identically zero, one
*parameter carrier* component stays: Θ holds θ_k, its Z entry is not
estimated (its G entry is zero), as Z₃ in Example 4.3. The trailing Θ entries
(the known 1s) are never estimated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import ValidationError
from .system import AdaptiveSystem

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True)
class Component:
    """One entry of the modified form (4.15).

    Attributes
    ----------
    block
        Copy index k (0-based); ``k == p`` is the copy paired with the known 1s.
    j
        Index of the z entry (0-based).
    observed
        Whether Ẑ of this entry is propagated by the observer (4.38).
    role
        ``"coupled"`` (G entry not identically zero), ``"kept"`` (named in
        ``keep``), ``"closure"`` (needed by B_z coupling) or ``"carrier"``
        (carries θ_k only; Z not estimated).
    """

    block: int
    j: int
    observed: bool
    role: str

    def z_label(self) -> str:
        return f"z{self.j + 1}"

    def theta_label(self, p: int) -> str:
        return "1" if self.block == p else f"theta{self.block + 1}"

    def label(self, p: int) -> str:
        return f"{self.theta_label(p)}*{self.z_label()}"


@dataclass(frozen=True)
class ModifiedTerms:
    """The modified-form functions evaluated at one state.

    ``f`` and ``g`` (the diagonal of G) have length q; ``a`` and ``B`` are
    restricted to the observed components (length q_z).
    """

    d: float
    f: FloatArray
    g: FloatArray
    a: FloatArray
    B: FloatArray


@dataclass(frozen=True)
class ModifiedForm:
    """The reduced modified form (4.14) of an :class:`AdaptiveSystem`.

    Build it with :func:`build_modified_form`.
    """

    system: AdaptiveSystem
    components: tuple[Component, ...]
    dropped: tuple[dict[str, Any], ...]
    zero_report: dict[str, Any]
    _g_index: IntArray = field(repr=False)
    _g_mask: FloatArray = field(repr=False)
    _f_index: IntArray = field(repr=False)
    _f_mask: FloatArray = field(repr=False)
    _obs: IntArray = field(repr=False)
    _obs_j: IntArray = field(repr=False)
    _same_block: FloatArray = field(repr=False)

    @property
    def q(self) -> int:
        """Dimension of Θ (and of the full Z) after reduction."""
        return len(self.components)

    @property
    def q_z(self) -> int:
        """Number of observed Z entries (Ẑ's dimension)."""
        return int(self._obs.size)

    @property
    def observed(self) -> IntArray:
        """Indices (into the q components) of the observed Z entries."""
        return self._obs.copy()

    @property
    def estimated(self) -> IntArray:
        """Indices of the Θ entries that are estimated (those that are not known 1s)."""
        p = self.system.p
        return np.array([i for i, c in enumerate(self.components) if c.block < p], dtype=np.intp)

    @property
    def known(self) -> IntArray:
        """Indices of the Θ entries equal to the known 1 (not estimated)."""
        p = self.system.p
        return np.array([i for i, c in enumerate(self.components) if c.block == p], dtype=np.intp)

    def theta_vector(self, theta: Any) -> FloatArray:
        """Θ of (4.15b) for a given θ (reduced): θ_k for copy k, 1 for the last copy."""
        th = np.asarray(theta, dtype=float).reshape(-1)
        if th.shape[0] != self.system.p:
            raise ValidationError(f"theta must have p={self.system.p} entries, got {th.shape[0]}")
        p = self.system.p
        return np.array([1.0 if c.block == p else th[c.block] for c in self.components])

    def sign_vector(self) -> FloatArray:
        """sgn(Θ) of (4.38) (A4.6'): sgn(θ_k) for copy k, +1 for the known 1s."""
        p = self.system.p
        return np.array([1.0 if c.block == p else float(self.system.theta_sign[c.block]) for c in self.components])

    def lift_z(self, z: Any) -> FloatArray:
        """Z of (4.15a) restricted to the observed components, for a given z."""
        zz = np.asarray(z, dtype=float).reshape(-1)
        if zz.shape[0] != self.system.m:
            raise ValidationError(f"z must have m={self.system.m} entries, got {zz.shape[0]}")
        return zz[self._obs_j]

    def block_matrix(self, P_z: Any) -> FloatArray:
        """P_Z = diag(P_z restricted to each copy) on the observed components (A4.5')."""
        P = np.asarray(P_z, dtype=float)
        if P.shape != (self.system.m, self.system.m):
            raise ValidationError(f"P_z must be {self.system.m}x{self.system.m}, got shape {P.shape}")
        return P[np.ix_(self._obs_j, self._obs_j)] * self._same_block

    def evaluate(self, x: FloatArray, *, check: bool = False) -> ModifiedTerms:
        """d, f, G, a, B of (4.14)-(4.15), reduced, at the state ``x``.

        Implements (4.15c)-(4.15f): ``f`` holds f_θk at the first component of
        copy k, ``g`` the G_z / f_z entries, ``a`` and ``B`` the copies of
        a_z and B_z on the observed components.
        """
        v = self.system.evaluate(x, check=check)
        g_ext = np.concatenate([v["G_z"].reshape(-1), v["f_z"]])
        return ModifiedTerms(
            d=float(v["d"]),
            f=v["f_theta"][self._f_index] * self._f_mask,
            g=g_ext[self._g_index] * self._g_mask,
            a=v["a_z"][self._obs_j],
            B=v["B_z"][self._obs_j[:, None], self._obs_j[None, :]] * self._same_block,
        )

    def describe(self) -> dict[str, Any]:
        """JSON-able summary: q, the kept components of Z and Θ, what was dropped and why."""
        p = self.system.p
        return {
            "q": self.q,
            "q_z": self.q_z,
            "Z": [c.z_label() for c in self.components],
            "Theta": [c.theta_label(p) for c in self.components],
            "components": [c.label(p) for c in self.components],
            "roles": [c.role for c in self.components],
            "Z_estimated": [c.label(p) for c in self.components if c.observed],
            "Theta_estimated": [self.components[i].label(p) for i in self.estimated],
            "dropped": list(self.dropped),
            "zeros": self.zero_report,
        }


def _zero_entries(
    system: AdaptiveSystem, atol: float
) -> tuple[dict[str, NDArray[np.bool_]], dict[str, NDArray[np.bool_]], dict[str, Any]]:
    """Which entries of G_z, f_z, f_θ and the off-diagonal of B_z are identically zero."""
    p, m = system.p, system.m
    peak = {
        "G_z": np.zeros((p, m)),
        "f_z": np.zeros(m),
        "f_theta": np.zeros(p),
        "B_z": np.zeros((m, m)),
    }
    samples = system.samples
    for x in samples:
        v = system.evaluate(x)
        for key in peak:
            np.maximum(peak[key], np.abs(v[key]), out=peak[key])
    declared = {
        "G_z": np.zeros((p, m), dtype=bool),
        "f_z": np.zeros(m, dtype=bool),
        "f_theta": np.zeros(p, dtype=bool),
        "B_z": np.zeros((m, m), dtype=bool),
    }
    for i, j in system.gz_zero:
        declared["G_z"][i, j] = True
    for j in system.fz_zero:
        declared["f_z"][j] = True
    for i in system.f_theta_zero:
        declared["f_theta"][i] = True
    zero: dict[str, NDArray[np.bool_]] = {}
    report: dict[str, Any] = {"n_samples": int(samples.shape[0]), "atol": atol, "declared": [], "sampled": []}
    for key, pk in peak.items():
        scale = max(1.0, float(np.max(pk)))
        sampled = pk <= atol * scale
        zero[key] = declared[key] | sampled
        for idx in zip(*np.nonzero(declared[key]), strict=False):
            report["declared"].append(f"{key}[{','.join(str(int(i) + 1) for i in idx)}]")
        for idx in zip(*np.nonzero(sampled & ~declared[key]), strict=False):
            if key == "B_z" and idx[0] == idx[1]:
                continue
            report["sampled"].append(f"{key}[{','.join(str(int(i) + 1) for i in idx)}]")
    return zero, declared, report


def build_modified_form(
    system: AdaptiveSystem, *, keep: tuple[str, ...] | list[str] = (), atol: float = 1e-12
) -> ModifiedForm:
    """Cast a system of class (4.13) in the modified form (4.14)-(4.15), reduced.

    Parameters
    ----------
    system
        The validated system description.
    keep
        Component labels (``"theta1*z2"``, ``"1*z2"``; 1-based indices) kept
        even though their G entry is identically zero (their Ẑ is then an
        open-loop copy of the z entry).
    atol
        An entry is zero on samples when its largest magnitude over the sampled
        states is at most ``atol * max(1, largest magnitude of its family)``.

    Returns
    -------
    ModifiedForm
        With q = m(p+1) when nothing is zero (4.15), less after reduction
        (Example 4.1).

    Raises
    ------
    ValidationError
        An unknown label in ``keep``, or a reduction that leaves nothing to
        estimate or control.
    """
    p, m = system.p, system.m
    zero, declared, report = _zero_entries(system, atol)
    n_s = report["n_samples"]

    def how(key: str, idx: tuple[int, ...]) -> str:
        return "declared" if declared[key][idx] else f"zero on {n_s} sampled states"

    all_labels = {f"{'1' if k == p else f'theta{k + 1}'}*z{j + 1}": (k, j) for k in range(p + 1) for j in range(m)}
    unknown = [lab for lab in keep if lab not in all_labels]
    if unknown:
        raise ValidationError(f"keep names unknown components {unknown}; known: {sorted(all_labels)}")
    keep_set = {all_labels[lab] for lab in keep}
    coupling = ~zero["B_z"]
    np.fill_diagonal(coupling, False)

    components: list[Component] = []
    dropped: list[dict[str, Any]] = []
    for k in range(p + 1):
        g_zero = zero["f_z"] if k == p else zero["G_z"][k]
        def src(j: int, k: int = k) -> str:
            if k == p:
                return f"f_z[{j + 1}] ≡ 0 ({how('f_z', (j,))})"
            return f"G_z[{k + 1},{j + 1}] ≡ 0 ({how('G_z', (k, j))})"

        roles: dict[int, str] = {}
        for j in range(m):
            if not g_zero[j]:
                roles[j] = "coupled"
            elif (k, j) in keep_set:
                roles[j] = "kept"
        # Close the copy under the coupling of B_z: ż_j needs z_l when B_z[j, l] ≢ 0.
        changed = True
        while changed:
            changed = False
            for j in list(roles):
                for ell in np.nonzero(coupling[j])[0]:
                    if int(ell) not in roles:
                        roles[int(ell)] = "closure"
                        changed = True
        if k < p and not roles and not zero["f_theta"][k]:
            components.append(Component(block=k, j=0, observed=False, role="carrier"))
            roles_dropped = list(range(1, m))
        else:
            roles_dropped = [j for j in range(m) if j not in roles]
        for j in sorted(roles):
            components.append(Component(block=k, j=j, observed=True, role=roles[j]))
        theta_lab = "1" if k == p else f"theta{k + 1}"
        for j in roles_dropped:
            dropped.append(
                {"component": f"{theta_lab}*z{j + 1}", "reason": src(j)}
            )
        if k < p and not roles and zero["f_theta"][k]:
            dropped[-1]["reason"] += f"; theta{k + 1} does not appear (f_theta[{k + 1}] ≡ 0 too)"
            dropped[-1]["theta_dropped"] = True
    if not components:
        raise ValidationError("the reduction leaves no component: θ and z do not enter (4.13a) at all")

    q = len(components)
    g_index = np.array([p * m + c.j if c.block == p else c.block * m + c.j for c in components], dtype=np.intp)
    g_mask = np.array(
        [0.0 if (zero["f_z"][c.j] if c.block == p else zero["G_z"][c.block, c.j]) else 1.0 for c in components]
    )
    f_index = np.zeros(q, dtype=np.intp)
    f_mask = np.zeros(q)
    seen: set[int] = set()
    for i, c in enumerate(components):
        if c.block < p and c.block not in seen:
            seen.add(c.block)
            f_index[i] = c.block
            f_mask[i] = 0.0 if zero["f_theta"][c.block] else 1.0
    obs = np.array([i for i, c in enumerate(components) if c.observed], dtype=np.intp)
    obs_j = np.array([components[i].j for i in obs], dtype=np.intp)
    blocks = np.array([components[i].block for i in obs])
    same_block = (blocks[:, None] == blocks[None, :]).astype(float) if obs.size else np.zeros((0, 0))
    return ModifiedForm(
        system=system,
        components=tuple(components),
        dropped=tuple(dropped),
        zero_report=report,
        _g_index=g_index,
        _g_mask=g_mask,
        _f_index=f_index,
        _f_mask=f_mask,
        _obs=obs,
        _obs_j=obs_j,
        _same_block=same_block,
    )
