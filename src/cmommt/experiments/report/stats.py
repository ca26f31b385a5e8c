"""Statistics of a store's rows: per point, paired against a baseline, per solve size."""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from cmommt.experiments.store import DEFAULTS, KEYS

#: A point of a sweep (or a model size of ``fig2``): the store's key without the index
#: of the run (or sample) within the point.
POINT_KEY = tuple(c for c in KEYS["runs"] if c != "run_index")


def _get(r: Mapping[str, Any], k: str) -> Any:
    """Column ``k`` of a run row; a row without a column schema 2 added has its default."""
    return r[k] if k in r else DEFAULTS["runs"][k]


def _point_of(r: Mapping[str, Any], keys: Sequence[str] = POINT_KEY) -> tuple[Any, ...]:
    return tuple(_get(r, k) for k in keys)


def _without_empty_overrides(stats: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Drop the ``overrides`` column from stats where no point has any, so that tables and
    CSVs of sweeps without overrides stay as they were."""
    if all(s.get("overrides", "{}") == "{}" for s in stats):
        for s in stats:
            s.pop("overrides", None)
    return stats


SOLVE_KEY = tuple(c for c in KEYS["solves"] if c != "sample_index")


#: The controller whose gap to the bound the others' shares refer to (the seed's baseline).
BASELINE = "acmommt"


#: A mean gap to the bound below this is none (e.g. every run at 1.000): no share.
GAP_MIN = 1e-9


#: Absolute tolerance on the team-averaged curve for calling it a plateau.
PLATEAU_TOL = 0.02


def gap_share(a: Sequence[float], base: Sequence[float],
              bound: Sequence[float]) -> tuple[float, float]:
    """Share of the baseline -> bound gap that ``a`` closes, on paired seeds.

    ``share = mean(a - base) / mean(bound - base)``, a ratio of means over the seeds both
    controllers ran; its standard error by the delta method on the per-seed pairs,
    ``sqrt(sum((d_i - share g_i)^2) / (n (n - 1))) / mean(g)`` with ``d = a - base`` and
    ``g = bound - base``.  Returns ``(nan, nan)`` when there is no seed or the mean gap is
    below :data:`GAP_MIN`; the standard error is NaN for one seed.
    """
    d = np.asarray(a, dtype=float) - np.asarray(base, dtype=float)
    g = np.asarray(bound, dtype=float) - np.asarray(base, dtype=float)
    if d.size == 0 or not g.mean() >= GAP_MIN:
        return math.nan, math.nan
    share = float(d.mean() / g.mean())
    if d.size < 2:
        return share, math.nan
    resid = d - share * g
    return share, float(math.sqrt(float(resid @ resid) / (d.size * (d.size - 1))) / g.mean())


def _bound_lookup(bounds: Mapping[tuple[Any, ...], float] | None
                  ) -> Callable[[Mapping[str, Any]], float | None]:
    if not bounds:
        return lambda r: None
    from cmommt.experiments.bounds import run_key

    return lambda r: bounds.get(run_key(r))


def point_stats(rows: Iterable[Mapping[str, Any]],
                bounds: Mapping[tuple[Any, ...], float] | None = None,
                baseline: str = BASELINE) -> list[dict[str, Any]]:
    """Mean A-metric and its standard error per point, sorted by point.

    With ``bounds`` (``{bounds key: a_bound}``, see :mod:`cmommt.experiments.bounds`):
    ``bound_mean`` over the point's runs that have a bound (``bound_n`` of them) and, for
    every controller but ``baseline``, ``gap_closed`` ± ``gap_closed_se``
    (:func:`gap_share`) on the ``gap_n`` seeds it shares with ``baseline``.
    """
    rows = list(rows)
    bound_of = _bound_lookup(bounds)
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[_point_of(r)].append(r)
    base_runs: dict[tuple[Any, ...], dict[int, float]] = defaultdict(dict)
    for r in rows:
        if r["controller"] == baseline:
            base_runs[_point_no_ctrl(r)][int(r["run_index"])] = float(r["a_metric"])
    out = []
    for key in sorted(groups):
        g = groups[key]
        b = [v for v in map(bound_of, g) if v is not None]
        base = base_runs.get(_point_no_ctrl(g[0]), {})
        pairs = [(float(r["a_metric"]), base[int(r["run_index"])], v) for r in g
                 if int(r["run_index"]) in base and (v := bound_of(r)) is not None]
        share, share_se = (gap_share(*zip(*pairs)) if pairs and g[0]["controller"] != baseline
                           else (math.nan, math.nan))
        a = np.array([r["a_metric"] for r in g], dtype=float)
        sd = float(a.std(ddof=1)) if a.size > 1 else math.nan
        walls = [r["wall_time"] for r in g if r["wall_time"] is not None]
        calls = sum(int(r["solver_calls"] or 0) for r in g)
        meds = [r["solve_time_median"] for r in g if r["solve_time_median"] is not None]
        maxs = [r["solve_time_max"] for r in g if r["solve_time_max"] is not None]
        out.append({
            **dict(zip(POINT_KEY, key)), "n": int(a.size), "a_mean": float(a.mean()),
            "a_sd": sd, "a_se": sd / math.sqrt(a.size) if a.size > 1 else math.nan,
            "wall_time_mean": float(np.mean(walls)) if walls else math.nan,
            "solver_calls": calls,
            "solve_time_median": float(np.median(meds)) if meds else math.nan,
            "solve_time_max": float(np.max(maxs)) if maxs else math.nan,
            "time_limit_hits": sum(int(r["time_limit_hits"] or 0) for r in g),
            "bound_mean": float(np.mean(b)) if b else math.nan, "bound_n": len(b),
            "gap_closed": share, "gap_closed_se": share_se,
            "gap_n": len(pairs) if g[0]["controller"] != baseline else 0,
        })
    return _without_empty_overrides(out)


def _point_no_ctrl(r: Mapping[str, Any]) -> tuple[Any, ...]:
    return _point_of(r, tuple(k for k in POINT_KEY if k != "controller"))


def paired_stats(rows: Iterable[Mapping[str, Any]], baseline: str,
                 bounds: Mapping[tuple[Any, ...], float] | None = None) -> list[dict[str, Any]]:
    """Each controller against ``baseline`` on the runs both have, point by point.

    Runs pair by ``run_index`` (the same seed for every controller at a point), so the
    difference is a mean of per-seed differences and its standard error is that of the
    paired sample -- the honest comparison when one controller has far fewer runs.
    With ``bounds``: the mean bound of those seeds and the share of the ``baseline`` ->
    bound gap closed (:func:`gap_share`), on the ``gap_n`` paired seeds with a bound.
    """
    bound_of = _bound_lookup(bounds)
    by_point: dict[tuple[Any, ...], dict[str, dict[int, float]]] = defaultdict(dict)
    seed_bound: dict[tuple[Any, ...], dict[int, float]] = defaultdict(dict)
    key_no_ctrl = tuple(k for k in POINT_KEY if k != "controller")
    for r in rows:
        point = _point_of(r, key_no_ctrl)
        by_point[point].setdefault(r["controller"], {})[int(r["run_index"])] = float(r["a_metric"])
        v = bound_of(r)
        if v is not None:
            seed_bound[point][int(r["run_index"])] = v
    out = []
    for point in sorted(by_point):
        ctrls = by_point[point]
        base = ctrls.get(baseline)
        if base is None:
            continue
        for name in sorted(c for c in ctrls if c != baseline):
            common = sorted(set(base) & set(ctrls[name]))
            if not common:
                continue
            a = np.array([ctrls[name][i] for i in common])
            b = np.array([base[i] for i in common])
            d = a - b
            se = float(d.std(ddof=1) / math.sqrt(d.size)) if d.size > 1 else math.nan
            with_bound = [i for i in common if i in seed_bound[point]]
            bnd = [seed_bound[point][i] for i in with_bound]
            share, share_se = gap_share([ctrls[name][i] for i in with_bound],
                                        [base[i] for i in with_bound], bnd)
            out.append({**dict(zip(key_no_ctrl, point)), "controller": name,
                        "baseline": baseline, "n": int(d.size), "a_mean": float(a.mean()),
                        "baseline_mean": float(b.mean()), "diff_mean": float(d.mean()),
                        "diff_se": se,
                        "gain": float(a.mean() / b.mean() - 1.0) if b.mean() > 0 else math.nan,
                        "bound_mean": float(np.mean(bnd)) if bnd else math.nan,
                        "gap_closed": share, "gap_closed_se": share_se,
                        "gap_n": len(with_bound)})
    return _without_empty_overrides(out)


#: Statuses whose solve time is a real solve time (a time-limit hit is capped, but real).
TIMED_STATUSES = ("optimal", "time_limit")


def solve_stats(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Solve-time summary per (backend, N, n_R, n_T)."""
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[tuple(r[k] for k in SOLVE_KEY)].append(r)
    out = []
    for key in sorted(groups):
        # A solve that failed (e.g. over a size-limited licence) has no solve time worth
        # reporting: its few microseconds would pose as the fastest solver.
        t = np.array([r["solve_time"] for r in groups[key] if r["status"] in TIMED_STATUSES],
                     dtype=float)
        nan = math.nan
        out.append({**dict(zip(SOLVE_KEY, key)), "n": len(groups[key]),
                    "median_s": float(np.median(t)) if t.size else nan,
                    "p90_s": float(np.percentile(t, 90)) if t.size else nan,
                    "max_s": float(t.max()) if t.size else nan,
                    "not_optimal": sum(r["status"] != "optimal" for r in groups[key]),
                    "failed": len(groups[key]) - int(t.size)})
    return out


def bound_curves(stats: Sequence[Mapping[str, Any]]) -> dict[tuple[int, int],
                                                               tuple[np.ndarray, np.ndarray]]:
    """Mean bound vs R_work per team ``(n_R, n_T)``: per radius, from the controller row
    with the most seeds with a bound (every controller's scenarios share their bounds)."""
    best: dict[tuple[int, int, float], Mapping[str, Any]] = {}
    for s in stats:
        if s.get("bound_n", 0) > 0:
            key = (s["n_robots"], s["n_targets"], s["work_radius"])
            if key not in best or s["bound_n"] > best[key]["bound_n"]:
                best[key] = s
    out = {}
    for team in sorted({k[:2] for k in best}):
        radii = sorted(k[2] for k in best if k[:2] == team)
        out[team] = (np.array(radii), np.array([best[(*team, r)]["bound_mean"]
                                                for r in radii]))
    return out


def _runs_per_point(stats: Sequence[Mapping[str, Any]], controller: str,
                    team: tuple[int, int] | None = None) -> str:
    """``"250"`` or ``"3-4"``: the runs per point of a controller (at one team)."""
    n = [s["n"] for s in stats if s["controller"] == controller
         and (team is None or (s["n_robots"], s["n_targets"]) == team)]
    return f"{min(n)}" if min(n) == max(n) else f"{min(n)}-{max(n)}"


def curve_summary(stats: Sequence[Mapping[str, Any]], controller: str,
                  level_from: float) -> dict[str, float]:
    """Team-averaged curve of one controller: its level beyond ``level_from`` and the
    smallest radius from which it stays within :data:`PLATEAU_TOL` of that level."""
    per_r: dict[float, list[float]] = defaultdict(list)
    for s in stats:
        if s["controller"] == controller:
            per_r[s["work_radius"]].append(s["a_mean"])
    radii = sorted(per_r)
    curve = {r: float(np.mean(per_r[r])) for r in radii}
    tail = [curve[r] for r in radii if r > level_from]
    level = float(np.mean(tail)) if tail else math.nan
    onset = math.nan
    if tail:
        for r in radii:
            if all(abs(curve[q] - level) <= PLATEAU_TOL for q in radii if q >= r):
                onset = r
                break
    return {"level": level, "plateau_from": onset}
