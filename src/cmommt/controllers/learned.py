"""``learned``: a trained, parameter-shared policy that runs on numpy alone.

Every robot runs the same small network on what it knows under the scenario's knowledge
rule (its :class:`~cmommt.sim.views.LocalView`): its own state, the ``k_targets``
nearest targets it knows and the ``k_teammates`` nearest teammates within R3, relative
to itself, padded and masked.  The network is a *deep set of force terms*: one small MLP
per kind of entity (target, teammate, the robot itself) maps rotation-invariant features
of that entity to two coefficients along a frame that the entity defines, and the robot
adds up the resulting vectors,

``F = sum_j a_j d_j + b_j d_j^perp  +  sum_k c_k e_k + e'_k e_k^perp  +  s_1 (-p^) + s_2 v^``

(``d_j`` the unit vector to target ``j``, ``e_k`` to teammate ``k``, ``p^`` the unit
vector of its own position, ``v^`` of its velocity).  So the policy works for any team
size and any number of targets, is invariant to the order of the padded rows and to
rotations of the work area, and has a few hundred parameters.  The robot then tracks the
velocity ``v_max F / max(1, |F|)`` as fast as the acceleration bound allows, so the
command respects the scenario's limits (the world step enforces them anyway).

Scales are the scenario's own (lengths by R1, speeds by the robot's maximum speed, the
distance from the centre by R_work), so one policy serves every work radius.

A policy is a ``.npz`` file (read with ``allow_pickle=False``) holding
``format_version`` (:data:`FORMAT_VERSION`), ``spec`` (JSON: the sizes, the feature names
and the normalisation; see :class:`PolicySpec`), ``theta`` (the flat parameter vector)
and ``provenance`` (JSON: the command and configuration that trained it).  The default
file ships in the package (``cmommt/controllers/data/learned.npz``); ``cmommt train``
writes new ones.  The features are computed for all robots of a step at once.
"""

from __future__ import annotations

import hashlib
import json
import math
import zipfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from cmommt.config import Scenario
from cmommt.controllers.base import DecentralizedController, RobotController, register_controller
from cmommt.errors import ConfigError, UsageError
from cmommt.fileio import atomic_write
from cmommt.sim.batch import BatchViews
from cmommt.sim.interface import Command, Decision, Observation, RobotCommand
from cmommt.sim.network import Message
from cmommt.sim.views import LocalView
from cmommt.validation import check_int

#: Version of the ``.npz`` layout and of the feature definitions below.
FORMAT_VERSION = 1

#: Inputs of the three networks, in order (part of the file's spec, checked on load).
SELF_FEATURES = ("rim", "speed", "outward_speed", "has_target", "teammate_slots")
TARGET_FEATURES = ("distance", "closing_speed", "lateral_speed", "observed_by_self",
                   "observed_by_teammate", "rank", "rim", "speed", "outward_speed")
TEAMMATE_FEATURES = ("distance", "closing_speed", "lateral_speed", "teammate_observes",
                     "self_observes", "rank")

#: What the features are divided by: scenario fields (part of the file's spec).
NORMALIZATION = {"distance": "observation_range", "speed": "robot_max_speed",
                 "rim": "work_radius"}

#: The default policy, shipped as package data.
DEFAULT_WEIGHTS = "data/learned.npz"

_KEYS = ("format_version", "spec", "theta", "provenance")


@dataclass(frozen=True)
class PolicySpec:
    """Sizes of the observation and of the networks (stored in the weights file)."""

    k_targets: int = 6
    """Target rows per observation: the nearest known targets (>= 1)."""
    k_teammates: int = 3
    """Teammate rows per observation: the nearest teammates within R3 (>= 0)."""
    hidden_target: int = 8
    """Hidden units of the per-target network (tanh, >= 1)."""
    hidden_teammate: int = 6
    """Hidden units of the per-teammate network (tanh, >= 1)."""
    hidden_self: int = 4
    """Hidden units of the robot's own network (tanh, >= 1)."""

    def __post_init__(self) -> None:
        check_int("k_targets", self.k_targets, 1, 64)
        check_int("k_teammates", self.k_teammates, 0, 64)
        check_int("hidden_target", self.hidden_target, 1, 256)
        check_int("hidden_teammate", self.hidden_teammate, 1, 256)
        check_int("hidden_self", self.hidden_self, 1, 256)

    def layers(self) -> dict[str, tuple[int, int]]:
        """``{net: (inputs, hidden)}``; every net has 2 outputs."""
        return {"target": (len(TARGET_FEATURES), self.hidden_target),
                "teammate": (len(TEAMMATE_FEATURES), self.hidden_teammate),
                "self": (len(SELF_FEATURES), self.hidden_self)}

    @property
    def n_params(self) -> int:
        """Length of the flat parameter vector ``theta``."""
        return sum(i * h + h + 2 * h + 2 for i, h in self.layers().values())

    def to_json(self) -> str:
        return json.dumps({
            "k_targets": self.k_targets, "k_teammates": self.k_teammates,
            "hidden_target": self.hidden_target, "hidden_teammate": self.hidden_teammate,
            "hidden_self": self.hidden_self, "activation": "tanh",
            "features": {"self": list(SELF_FEATURES), "target": list(TARGET_FEATURES),
                         "teammate": list(TEAMMATE_FEATURES)},
            "normalization": NORMALIZATION}, sort_keys=True)

    @classmethod
    def from_json(cls, text: str, field_name: str = "weights") -> PolicySpec:
        """Parse a file's spec; anything this code does not implement is a ConfigError."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ConfigError(field_name, f"spec is not JSON ({exc.msg})") from None
        if not isinstance(data, dict):
            raise ConfigError(field_name, "spec must be a JSON object")
        expect = {"activation": "tanh", "normalization": NORMALIZATION,
                  "features": {"self": list(SELF_FEATURES), "target": list(TARGET_FEATURES),
                               "teammate": list(TEAMMATE_FEATURES)}}
        for key, value in expect.items():
            if data.get(key) != value:
                raise ConfigError(field_name, f"spec.{key} is not the one this version of "
                                  f"cmommt implements (format {FORMAT_VERSION}: "
                                  f"{json.dumps(value)[:60]}...)")
        sizes: dict[str, Any] = {k: data.get(k) for k in (
            "k_targets", "k_teammates", "hidden_target", "hidden_teammate", "hidden_self")}
        try:
            return cls(**sizes)
        except ConfigError as exc:
            raise ConfigError(field_name, f"spec.{exc.field}: {exc.message}") from None


@dataclass(frozen=True, eq=False)
class Policy:
    """A :class:`PolicySpec` with its parameters; :meth:`act` is the whole policy."""

    spec: PolicySpec
    theta: np.ndarray
    provenance: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        theta = np.asarray(self.theta, dtype=np.float64).reshape(-1)
        if theta.size != self.spec.n_params:
            raise ConfigError("theta", f"must have {self.spec.n_params} entries for this "
                              f"spec, got {theta.size}")
        if not np.all(np.isfinite(theta)):
            raise ConfigError("theta", "must be finite (no NaN or infinity)")
        theta = theta.copy()
        theta.flags.writeable = False
        object.__setattr__(self, "theta", theta)
        nets: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
        at = 0
        for name, (n_in, h) in self.spec.layers().items():
            parts = []
            for shape in ((n_in, h), (h,), (h, 2), (2,)):
                n = math.prod(shape)
                parts.append(theta[at:at + n].reshape(shape))
                at += n
            nets[name] = (parts[0], parts[1], parts[2], parts[3])
        object.__setattr__(self, "_nets", nets)

    # ------------------------------------------------------------------ the policy
    def _net(self, name: str, x: np.ndarray) -> np.ndarray:
        w0, b0, w1, b1 = self._nets[name]  # type: ignore[attr-defined]
        # einsum, not matmul: BLAS may sum in an order that depends on the batch size,
        # and a robot's command must not depend on how many robots are computed with it.
        h = np.tanh(np.einsum("...i,ih->...h", x, w0) + b0)
        return np.einsum("...h,hc->...c", h, w1) + b1

    def act(self, obs: EncodedViews, scenario: Scenario) -> np.ndarray:
        """Requested accelerations ``(n, 2)`` [units/s^2] for the encoded views of a step."""
        sc = scenario
        f_self = self._net("self", obs.self_features)                          # (n, 2)
        force = f_self[:, 0:1] * obs.self_frame[:, 0] + f_self[:, 1:2] * obs.self_frame[:, 1]
        for name, feats, frame, mask in (
                ("target", obs.target_features, obs.target_frame, obs.target_mask),
                ("teammate", obs.teammate_features, obs.teammate_frame, obs.teammate_mask)):
            if feats.shape[1] == 0:
                continue
            out = self._net(name, feats) * mask[..., None]                     # (n, k, 2)
            force = force + np.einsum("nkc,nkcd->nd", out, frame)
        norm = np.sqrt(np.einsum("nd,nd->n", force, force))
        v_des = force * (sc.robot_max_speed / np.maximum(1.0, norm))[:, None]
        return np.clip((v_des - obs.velocity) / sc.dt, -sc.robot_max_accel, sc.robot_max_accel)

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path, field_name: str = "out") -> Path:
        """Write the policy as a ``.npz`` file (atomically)."""
        arrays = {"format_version": np.array(FORMAT_VERSION, dtype=np.int64),
                  "spec": np.array(self.spec.to_json()),
                  "theta": np.asarray(self.theta, dtype=np.float64),
                  "provenance": np.array(json.dumps(dict(self.provenance), sort_keys=True,
                                                    default=str))}

        def write(tmp: str) -> None:
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays)  # type: ignore[arg-type]

        return atomic_write(path, write, suffix=".npz", field=field_name)

    def digest(self) -> str:
        """First 16 hex digits of the SHA-256 of spec and parameters (names a policy)."""
        h = hashlib.sha256(self.spec.to_json().encode())
        h.update(np.ascontiguousarray(self.theta).tobytes())
        return h.hexdigest()[:16]


def load_policy(path: str | Path, field_name: str = "weights") -> Policy:
    """Read a policy file; any problem is one :class:`ConfigError` line naming ``field_name``."""
    p = Path(path)
    try:
        if p.is_file() and not zipfile.is_zipfile(p):
            raise ConfigError(field_name, f"{p} is not a .npz policy file (not a zip archive)")
        with np.load(p, allow_pickle=False) as data:
            missing = [k for k in _KEYS if k not in data.files]
            if missing:
                raise ConfigError(field_name, f"{p} is not a cmommt policy file (missing "
                                  f"{', '.join(missing)})")
            arrays = {k: data[k] for k in _KEYS}
    except ConfigError:
        raise
    except FileNotFoundError:
        raise ConfigError(field_name, f"file not found: {p}") from None
    except IsADirectoryError:
        raise ConfigError(field_name, f"{p} is a directory; give a .npz file") from None
    except OSError as exc:
        raise ConfigError(field_name, f"cannot read {p}: {exc.strerror or exc}") from None
    except (ValueError, EOFError) as exc:
        # np.load: not a zip/npy file, or an object array that needs pickle.
        raise ConfigError(field_name, f"{p} is not a readable .npz policy file "
                          f"({str(exc).splitlines()[0][:80] if str(exc) else type(exc).__name__})"
                          ) from None
    version = arrays["format_version"]
    if version.shape != () or not np.issubdtype(version.dtype, np.integer) \
            or int(version) != FORMAT_VERSION:
        raise ConfigError(field_name, f"{p} has format_version {version.tolist()!r}; this "
                          f"version of cmommt reads {FORMAT_VERSION}")
    for key in ("spec", "provenance"):
        if arrays[key].shape != () or arrays[key].dtype.kind != "U":
            raise ConfigError(field_name, f"{p}: {key} must be a JSON string")
    spec = PolicySpec.from_json(str(arrays["spec"]), field_name)
    theta = arrays["theta"]
    if theta.ndim != 1 or not np.issubdtype(theta.dtype, np.floating):
        raise ConfigError(field_name, f"{p}: theta must be a 1-D float array, got "
                          f"{theta.dtype} of shape {theta.shape}")
    try:
        provenance = json.loads(str(arrays["provenance"]))
    except json.JSONDecodeError:
        raise ConfigError(field_name, f"{p}: provenance is not JSON") from None
    try:
        return Policy(spec, theta, provenance if isinstance(provenance, dict) else {})
    except ConfigError as exc:
        raise ConfigError(field_name, f"{p}: {exc}") from None


def default_weights_path() -> Path:
    """Path of the policy shipped with the package."""
    return Path(str(resources.files("cmommt.controllers").joinpath(DEFAULT_WEIGHTS)))


@lru_cache(maxsize=16)
def _cached_policy(path: str, mtime_ns: int, size: int) -> Policy:
    return load_policy(path)


def _load_shown(path: Path) -> Policy:
    """Load through the cache; messages name the path as the user gave it."""
    st = path.stat()
    try:
        return _cached_policy(str(path.resolve()), st.st_mtime_ns, st.st_size)
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.message.replace(str(path.resolve()), str(path))) from None


def policy_from_file(path: str | Path | None) -> Policy:
    """The policy in ``path`` (``None``: the shipped default), cached while the file is unchanged."""
    p = default_weights_path() if path is None else Path(path)
    try:
        # Keyed by the resolved path: a relative name means another file in another folder.
        return _load_shown(p)
    except FileNotFoundError:
        raise ConfigError("weights", f"file not found: {p}") from None
    except OSError as exc:
        raise ConfigError("weights", f"cannot read {p}: {exc.strerror or exc}") from None


# ---------------------------------------------------------------------- observations

@dataclass(frozen=True, eq=False)
class EncodedViews:
    """The padded, normalised observation of every robot of one step (``n`` robots).

    ``*_frame[i, j]`` holds the two unit vectors ``(2, 2)`` along which row ``j``'s
    network outputs act; padded rows have zero features, zero mask and zero frame.
    """

    velocity: np.ndarray            # (n, 2) own velocity [units/s]
    self_features: np.ndarray       # (n, len(SELF_FEATURES))
    self_frame: np.ndarray          # (n, 2, 2): -p^ and v^
    target_features: np.ndarray     # (n, K_t, len(TARGET_FEATURES))
    target_frame: np.ndarray        # (n, K_t, 2, 2): d^ and d^perp
    target_mask: np.ndarray         # (n, K_t) 1.0 for a real row
    teammate_features: np.ndarray   # (n, K_r, len(TEAMMATE_FEATURES))
    teammate_frame: np.ndarray      # (n, K_r, 2, 2)
    teammate_mask: np.ndarray       # (n, K_r)

    def rows(self, index: slice) -> EncodedViews:
        """The observation of the robots ``index`` (a slice of the rows)."""
        return EncodedViews(*(getattr(self, f.name)[index] for f in fields(self)))


def encode_views(views: Sequence[LocalView], scenario: Scenario, spec: PolicySpec) -> EncodedViews:
    """Features of every robot's view, vectorised over robots and rows (see module docstring).

    One pass over the views copies their rows into padded arrays; everything after is
    array arithmetic on all robots and rows at once (targets and teammates together).
    """
    sc = scenario
    n, kt, kr = len(views), spec.k_targets, spec.k_teammates
    k = kt + kr
    state = np.empty((n, 4))
    rel = np.zeros((n, k, 4))       # targets in [:kt], teammates in [kt:]
    mask = np.zeros((n, k))
    flags = np.zeros((n, k, 2))     # targets: observed by self / teammate; mates: count
    n_known = np.empty(n)
    n_seen = np.empty(n)
    for i, v in enumerate(views):
        state[i] = v.state
        m = min(kt, v.target_ids.shape[0])
        rel[i, :m] = v.targets[:m]
        mask[i, :m] = 1.0
        flags[i, :m, 0] = v.observed_by_self[:m]
        flags[i, :m, 1] = v.observed_by_teammate[:m]
        c = min(kr, v.teammate_ids.shape[0])
        rel[i, kt:kt + c] = v.teammates[:c]
        mask[i, kt:kt + c] = 1.0
        flags[i, kt:kt + c, 0] = v.teammate_observed_counts[:c]
        n_known[i] = v.target_ids.shape[0]
        n_seen[i] = np.count_nonzero(v.observed_by_self)
    return _encode_rows(state, rel, mask, flags, n_known, n_seen, np.full(n, sc.observation_range),
                        sc.robot_max_speed, np.full(n, sc.work_radius), spec)


def _encode_rows(state: np.ndarray, rel: np.ndarray, mask: np.ndarray, flags: np.ndarray,
                 n_known: np.ndarray, n_seen: np.ndarray, L: np.ndarray, V: float,
                 R: np.ndarray, spec: PolicySpec) -> EncodedViews:
    """The features of ``n`` robots' padded rows (``rel`` absolute states, zero where
    ``mask`` is 0); ``L`` and ``R`` are each robot's R1 and R_work ``(n,)``, ``V`` the
    robots' maximum speed.  Shared by :func:`encode_views` and :func:`encode_batch`."""
    n, kt, kr = state.shape[0], spec.k_targets, spec.k_teammates
    rel -= state[:, None, :]
    rel *= mask[..., None]          # padded rows stay zero
    pos, vel = state[:, 0:2], state[:, 2:4]

    # Own frame: -p^ (inwards) and v^.
    p_norm = np.hypot(pos[:, 0], pos[:, 1])
    speed = np.hypot(vel[:, 0], vel[:, 1])
    p_hat = pos / np.where(p_norm > 0.0, p_norm, 1.0)[:, None]
    v_hat = vel / np.where(speed > 0.0, speed, 1.0)[:, None]
    rim = p_norm / R
    outward = (vel[:, 0] * p_hat[:, 0] + vel[:, 1] * p_hat[:, 1]) / V
    self_feats = np.empty((n, len(SELF_FEATURES)))
    self_feats[:, 0] = rim
    self_feats[:, 1] = speed / V
    self_feats[:, 2] = outward
    self_feats[:, 3] = n_known > 0
    self_feats[:, 4] = mask[:, kt:].sum(axis=1) / kr if kr else 0.0
    self_frame = np.stack([-p_hat, v_hat], axis=1)

    # Row frames: d^ towards the row's entity and its left perpendicular.
    dist = np.hypot(rel[..., 0], rel[..., 1])
    d_hat = rel[..., 0:2] / np.where(dist > 0.0, dist, 1.0)[..., None]
    frame = np.empty((n, kt + kr, 2, 2))
    frame[..., 0, :] = d_hat
    frame[..., 1, 0] = -d_hat[..., 1]
    frame[..., 1, 1] = d_hat[..., 0]
    closing = (rel[..., 2] * d_hat[..., 0] + rel[..., 3] * d_hat[..., 1]) / V
    lateral = (rel[..., 3] * d_hat[..., 0] - rel[..., 2] * d_hat[..., 1]) / V

    tf = np.empty((n, kt, len(TARGET_FEATURES)))
    tf[..., 0] = dist[:, :kt] / L[:, None]
    tf[..., 1] = closing[:, :kt]
    tf[..., 2] = lateral[:, :kt]
    tf[..., 3:5] = flags[:, :kt]
    tf[..., 5] = np.arange(kt) / kt
    tf[..., 6] = rim[:, None]
    tf[..., 7] = (speed / V)[:, None]
    tf[..., 8] = outward[:, None]
    tf *= mask[:, :kt, None]

    rf = np.empty((n, kr, len(TEAMMATE_FEATURES)))
    count = flags[:, kt:, 0]
    rf[..., 0] = dist[:, kt:] / L[:, None]
    rf[..., 1] = closing[:, kt:]
    rf[..., 2] = lateral[:, kt:]
    rf[..., 3] = count / (1.0 + count)
    rf[..., 4] = (n_seen / (1.0 + n_seen))[:, None]
    rf[..., 5] = np.arange(kr) / max(1, kr)
    rf *= mask[:, kt:, None]
    return EncodedViews(vel, self_feats, self_frame, tf, frame[:, :kt], mask[:, :kt],
                        rf, frame[:, kt:], mask[:, kt:])


def encode_batch(views: BatchViews, spec: PolicySpec) -> EncodedViews:
    """:func:`encode_views` of every robot of a batch at once (``n = B n_R`` rows, scenario
    major): row ``b n_R + i`` is what :func:`encode_views` gives robot ``i``'s view in
    scenario ``b``, to the bit (the same row features from the same numbers, gathered
    from the :class:`~cmommt.sim.batch.BatchViews` arrays instead of a loop over views).
    """
    batch = views.batch
    n_b, n_r, n_t = views.robots.shape[0], views.robots.shape[1], views.targets.shape[1]
    kt, kr = spec.k_targets, spec.k_teammates
    n = n_b * n_r
    b_idx = np.arange(n_b)[:, None, None]
    # Target rows: the kt nearest known targets (the fill beyond n_targets is masked).
    mt = min(kt, n_t)
    t_ids = views.target_ids[..., :mt]
    t_mask = np.arange(mt) < views.n_targets[..., None]                    # (B, nR, mt)
    mr = min(kr, n_r)
    m_ids = views.teammate_ids[..., :mr]
    m_mask = np.arange(mr) < views.n_teammates[..., None]
    rel = np.zeros((n_b, n_r, kt + kr, 4))
    mask = np.zeros((n_b, n_r, kt + kr))
    flags = np.zeros((n_b, n_r, kt + kr, 2))
    rel[:, :, :mt] = np.where(t_mask[..., None], views.targets[b_idx, t_ids], 0.0)
    mask[:, :, :mt] = t_mask
    flags[:, :, :mt, 0] = views.observed_by_self[..., :mt] & t_mask
    flags[:, :, :mt, 1] = views.observed_by_teammate[..., :mt] & t_mask
    rel[:, :, kt:kt + mr] = np.where(m_mask[..., None], views.robots[b_idx, m_ids], 0.0)
    mask[:, :, kt:kt + mr] = m_mask
    flags[:, :, kt:kt + mr, 0] = np.where(m_mask, views.teammate_observed_counts[..., :mr], 0)
    return _encode_rows(views.robots.reshape(n, 4).copy(), rel.reshape(n, kt + kr, 4),
                        mask.reshape(n, kt + kr), flags.reshape(n, kt + kr, 2),
                        views.n_targets.reshape(n).astype(float),
                        views.observed_counts.reshape(n).astype(float),
                        np.repeat(batch.per_scenario("observation_range"), n_r),
                        batch.first.robot_max_speed,
                        np.repeat(batch.per_scenario("work_radius"), n_r), spec)


def batch_policy(policies: Policy | Sequence[Policy],
                 groups: Sequence[int] | None = None) -> Callable[[BatchViews], np.ndarray]:
    """The ``learned`` controller as a batched policy for :func:`~cmommt.sim.batch.simulate_batch`.

    Parameters
    ----------
    policies : Policy or sequence of Policy
        One policy for the whole batch, or one per consecutive group of scenarios (the
        candidates of an evolution strategy, for example); all share one spec.
    groups : sequence of int, optional
        With several policies: how many scenarios each one drives, in batch order.

    Every row's command is what the ``learned`` controller computes for that robot in
    ``simulate``: the policy's arithmetic is row by row (:meth:`Policy.act`).
    """
    pols = [policies] if isinstance(policies, Policy) else list(policies)
    sizes = list(groups) if groups is not None else None
    if not pols:
        raise UsageError("policies: give at least one policy")
    if any(p.spec != pols[0].spec for p in pols):
        raise UsageError("policies: every policy of a batch must have the same spec")
    if len(pols) > 1 and (sizes is None or len(sizes) != len(pols)):
        raise UsageError("groups: give one group size per policy")

    def act(views: BatchViews) -> np.ndarray:
        sc = views.batch.first
        n_b, n_r = views.robots.shape[0], views.robots.shape[1]
        enc = encode_batch(views, pols[0].spec)
        if len(pols) == 1:
            return pols[0].act(enc, sc).reshape(n_b, n_r, 2)
        assert sizes is not None
        if sum(sizes) != n_b:
            raise UsageError(f"groups: sizes add up to {sum(sizes)}, the batch has {n_b} "
                             f"scenarios")
        out, at = np.empty((n_b * n_r, 2)), 0
        for pol, size in zip(pols, sizes, strict=True):
            rows = slice(at * n_r, (at + size) * n_r)
            out[rows] = pol.act(enc.rows(rows), sc)
            at += size
        return out.reshape(n_b, n_r, 2)

    return act


# ---------------------------------------------------------------------- controller

@dataclass(frozen=True)
class LearnedParams:
    """Parameters of ``learned``."""

    weights: str | None = None
    """Policy file (.npz written by `cmommt train`); None uses the one shipped with cmommt."""

    policy: str | None = None
    """Fingerprint the policy file must have (16 hex digits, what a stored run records);
    None: no check.  Lets stored parameters be fed back to rerun a run exactly."""

    def __post_init__(self) -> None:
        if self.weights is not None and (not isinstance(self.weights, str) or not self.weights):
            raise ConfigError("weights", f"must be a path to a .npz policy file or null, "
                              f"got {self.weights!r}")
        loaded = policy_from_file(self.weights)  # a bad file fails here, before any run
        if self.policy is not None:
            if not (isinstance(self.policy, str) and len(self.policy) == 16
                    and all(c in "0123456789abcdef" for c in self.policy)):
                raise ConfigError("policy", "must be 16 lowercase hex digits (a policy "
                                  f"fingerprint) or null, got {self.policy!r}")
            if loaded.digest() != self.policy:
                raise ConfigError("policy", f"the weights have fingerprint {loaded.digest()}, "
                                  f"not {self.policy} (a different policy file)")


class LearnedRobot(RobotController):
    """One robot of ``learned``: the shared policy on its own view (it sends no messages)."""

    def __init__(self, params: LearnedParams, scenario: Scenario, robot: int,
                 rng: np.random.Generator, policy: Policy) -> None:
        super().__init__(params, scenario, robot, rng)
        self.policy = policy

    def act(self, view: LocalView, inbox: Sequence[Message]) -> Decision:
        u = self.policy.act(encode_views([view], self.scenario, self.policy.spec),
                            self.scenario)[0]
        return Decision(RobotCommand(accel=u, role="learned"))


@register_controller
class LearnedController(DecentralizedController):
    """A trained policy shared by all robots; each robot decides from its own view."""

    name = "learned"
    description = ("trained policy shared by all robots (a deep set of force terms over "
                   "its nearest known targets and teammates), numpy only")
    Params: ClassVar[type] = LearnedParams
    Robot = LearnedRobot

    def __init__(self, params: Any = None, policy: Policy | None = None) -> None:
        super().__init__(params)
        self.policy = policy if policy is not None else policy_from_file(self.params.weights)

    def make_robot(self, robot: int) -> RobotController:
        return LearnedRobot(self.params, self.scenario, robot, self.rngs[robot], self.policy)

    def compute(self, obs: Observation) -> Command:
        # The team's commands in one batch, only to vectorise (training runs many
        # episodes): the robots read and send no messages, and every row of
        # encode_views and Policy.act depends on its own view alone, so this is what
        # the robots' own controllers decide (tests/controllers/test_team.py holds it).
        u = self.policy.act(encode_views(obs.views, self.scenario, self.policy.spec),
                            self.scenario)
        n = u.shape[0]
        return Command(accelerations=u, roles=("learned",) * n,
                       solve_times=np.full(n, np.nan), statuses=("",) * n,
                       deadline_missed=np.zeros(n, dtype=bool))

    def params_dict(self) -> dict[str, Any]:
        return {"weights": self.params.weights, "policy": self.policy.digest()}
