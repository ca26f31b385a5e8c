"""How the CMOMMT MILP is written: exact speed-ups and tighter formulations.

A :class:`Formulation` never changes what the model means (the feasible plans and the
optimal value of (18)); :class:`~cmommt.mld.cmommt_model.params.CmommtModelParams` holds
what it means.  Each flag is proved exact by a case in ``tests/mld/test_formulations.py``;
``docs/results/bench_solve.md`` measures what each one buys.
"""

from __future__ import annotations

from dataclasses import dataclass

from cmommt.validation import check_bool_fields

__all__ = ["EXACT_FORMULATION", "EXACT_SPEEDUPS", "SEED_FORMULATION", "Formulation"]


@dataclass(frozen=True)
class Formulation:
    """How the CMOMMT MILP is written; all off = the seed's plain formulation.

    Hashable (it keys the model bank with the model parameters).  Every flag keeps the
    optimal value of (18).
    """

    fixed_targets: bool = False
    """Fix every predicted target state ``x_t(k)``, ``k = 0..N``, by column bounds written per
    call (eq. (3) is deterministic), instead of only ``x_t(0)``; presolve then removes the
    target columns and folds them into the rows of (8)."""
    reach_bounds: bool = False
    """Per call, bound each robot's ``x(k)`` by the set reachable in ``k`` steps from its
    measured state under ``u_max``/``v_max``, ``d_rt(k)`` and ``h_rt(k)`` by the polygonal
    distance between that set and the predicted target, and fix ``b_rt(k) = 0`` where even the
    nearest reachable point is beyond ``R1``: the work-area big-M constants become per-pair,
    per-step ones through the solver's coefficient tightening.  Column bounds only."""
    continuous_s: bool = False
    """Declare ``s_t(k)`` continuous in [0, 1].  For integral ``b`` the rows (12) and the
    minimisation put ``s`` at ``1`` if no robot observes ``t`` and at ``0`` otherwise (lowering
    ``s`` never costs: it loosens ``h >= d - M (1 - s)``), so the optimum is unchanged."""
    drop_nonbinding_rows: bool = False
    """Leave out the rows that only bound minimised variables from above and so never bind at
    an optimum: the ``epsilon`` row of (12) (an upper bound on ``s``) and ``h <= M s``,
    ``h <= d`` of (14).  :meth:`CmommtMILPModel.decode` then rebuilds ``s = [sum_r b = 0]`` and
    ``h = s d`` from ``b`` and ``d``."""
    call_big_m: bool = False
    """Per call, write the big-M constant of every big-M row as that row's coefficient, from
    the bounds ``d_hi`` of the polygonal distance that the reachable sets of this state give
    (see ``reach_bounds``): ``M = d_hi - R1`` in (10), ``M = d_hi`` in (14) and the centring
    row, per pair and step, instead of the work-area constants of :class:`BigM`.  The LP
    relaxation then has the tight constants without the solver's coefficient tightening.
    Exact: an optimal ``d`` is the polygonal distance, which is at most ``d_hi``."""
    envelope_cuts: bool = False
    """Add the rows ``h_rt(k) >= d_lo s_t(k)`` and, with centring, ``g_rt(k) >= d_lo b_rt(k)``,
    with the per-call lower bound ``d_lo`` of the polygonal distance as coefficient: the
    lower McCormick envelopes of ``h = s d`` and ``g = b d``, which cut fractional ``s`` and
    ``b`` from the LP relaxation.  Valid for every feasible plan with ``d >= d_lo``."""
    one_observer: bool = False
    """Add ``sum_r b_rt(k) <= 1``: one robot at most counts as observing a target.  Exact:
    ``b`` enters (18) only through ``s >= 1 - sum_r b`` and the centring rows, so keeping one
    of several ``b = 1`` keeps ``s`` and never raises the cost; it removes solutions that
    differ only in which further robots count as observers."""
    compact_model: bool = False
    """Per call, hand the solver a compact copy of the model for this state instead of
    writing the state into a live session: every column the call fixes (``x(0)``, with
    ``fixed_targets`` the predicted targets, with ``reach_bounds`` the ``b`` out of reach) is
    substituted into the row bounds, every row that the call's column bounds make redundant
    (with ``reach_bounds``: work-area rows the reachable box cannot touch, distance rows
    dominated by ``d >= d_lo``) is left out, and so is every free column left without rows
    (at its cheapest bound).  The compact model has the same feasible plans and optimum; the
    solver session is rebuilt from it at every call (``Backend.reload``)."""

    def __post_init__(self) -> None:
        check_bool_fields(self)

    @property
    def canonical_s_h(self) -> bool:
        """Whether decoded ``s`` and ``h`` are rebuilt from ``b`` and ``d``."""
        return self.continuous_s or self.drop_nonbinding_rows


#: The flags that keep the optimum and pay on every size measured (bench_solve.md): the
#: fast exact path, on by default in ``cmommt solve``, ``fig2`` and ``mpc``.
EXACT_SPEEDUPS = ("fixed_targets", "reach_bounds", "continuous_s", "drop_nonbinding_rows")
#: The seed's plain formulation.
SEED_FORMULATION = Formulation()
#: The fast exact path: :data:`EXACT_SPEEDUPS` on.
EXACT_FORMULATION = Formulation(**dict.fromkeys(EXACT_SPEEDUPS, True))
