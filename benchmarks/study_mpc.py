"""Screening of candidate MPC options on paired seeds (issue 4; results in docs/mpc.md).

Each variant is a controller name plus parameter overrides.  Run ``i`` of every variant and
point uses the scenario seed ``run_seed(base, i)`` of :mod:`cmommt.experiments.seeding`, the
same seeds ``cmommt experiment`` gives run ``i``, so screening numbers are paired with each
other and with the full study's first runs.  Finished runs are appended to a JSON-lines
file and skipped when the command is repeated (resumable).

Usage::

    python -m benchmarks.study_mpc --variants seed,margin,mem10 --points 2x8@20000 \\
        --runs 8 --workers 2 --out benchmarks/results/screen.jsonl
    python -m benchmarks.study_mpc --table --out benchmarks/results/screen.jsonl --ref seed
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from cmommt.experiments.definitions import parse_point, point_name

#: Candidate variants: name -> (controller, parameter overrides).
VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "acmommt": ("acmommt", {}),
    "seed": ("mpc-seed", {}),
    # the two fixes of the earlier implementation, the old "mpc" defaults
    "fix": ("mpc-seed", {"velocity_constraint": "polygon", "observation_margin": True}),
    "slack300": ("mpc-seed", {"velocity_constraint": "polygon", "observation_margin": True,
                              "observation_slack": 300.0}),
    "slack600": ("mpc-seed", {"velocity_constraint": "polygon", "observation_margin": True,
                              "observation_slack": 600.0}),
    "slack1000": ("mpc-seed", {"velocity_constraint": "polygon", "observation_margin": True,
                               "observation_slack": 1000.0}),
    "mem5": ("mpc-seed", {"velocity_constraint": "polygon", "observation_margin": True,
                          "memory_steps": 5}),
    "mem10": ("mpc-seed", {"velocity_constraint": "polygon", "observation_margin": True,
                           "memory_steps": 10}),
    "mem20": ("mpc-seed", {"velocity_constraint": "polygon", "observation_margin": True,
                           "memory_steps": 20}),
    "mem40": ("mpc-seed", {"velocity_constraint": "polygon", "observation_margin": True,
                           "memory_steps": 40}),
    "seed+mem20": ("mpc-seed", {"memory_steps": 20}),
}


def _combo(**extra: Any) -> tuple[str, dict[str, Any]]:
    base = {"velocity_constraint": "polygon", "observation_margin": True}
    base.update(extra)
    return "mpc-seed", base


def register_combos() -> None:
    """Variants built on a chosen base (edited as the screening goes)."""
    base: dict[str, Any] = {"memory_steps": 20}
    combos: dict[str, dict[str, Any]] = {
        "B": {},
        "B+noignore": {"ignore_rule": False},
        "B+follow1": {"follow_min_targets": 1},
        "B+qz1e-3": {"q_z": 1e-3},
        "B+rho0.8": {"rho": 0.8},
        "B+rho1": {"rho": 1.0},
        "B+nT5": {"n_targets_max": 5, "time_limit": 0.3},
        "B+nT4": {"n_targets_max": 4, "time_limit": 0.3},
        "B+N8": {"horizon": 8, "time_limit": 0.3},
        "B+N3": {"horizon": 3},
        "B+tl0.2": {"time_limit": 0.2},
    }
    for name, extra in combos.items():
        VARIANTS[name] = _combo(**base, **extra)
    # "mpc" is the mpc of issue 4, before the centring cost was adopted (pinned, so the
    # rows of benchmarks/results/screen_center.jsonl keep their meaning); "mpc-now" is the
    # registered controller with its current defaults.
    VARIANTS["mpc"] = ("mpc", {"q_center": 0.0})
    VARIANTS["mpc-now"] = ("mpc", {})
    # larger local models on top of the current mpc (terminal centring makes calls cheap)
    for n in (4, 5):
        VARIANTS[f"mpc-now+nT{n}"] = ("mpc", {"n_targets_max": n})
    # centring cost of the model (q_center, docs/mpc.md "Centring cost"), on top of mpc
    for q in ("1e-5", "1e-4", "3e-4", "1e-3"):
        # pinned to "uniform", the default when these rows were run (now "terminal")
        VARIANTS[f"mpc+qc{q}"] = ("mpc", {"q_center": float(q), "center_weighting": "uniform"})
        VARIANTS[f"mpc+qc{q}+term"] = ("mpc", {"q_center": float(q),
                                               "center_weighting": "terminal"})
        VARIANTS[f"mpc+qc{q}+lin"] = ("mpc", {"q_center": float(q),
                                              "center_weighting": "linear"})
        VARIANTS[f"mpc+qc{q}+rho1"] = ("mpc", {"q_center": float(q), "rho": 1.0,
                                               "center_weighting": "uniform"})

    register_coop()


def register_coop() -> None:
    """Screening variants of ``mpc-coop`` (docs/mpc_coop.md).

    "coop" is the registered defaults.  The screens ran on three bases, pinned here so
    that their rows keep their meaning: "p0" (tie rule "priority", a solve every step),
    "c4" (the same with 4 steps of plan reuse) and "n4" (tie rule "nearest", 4 steps of
    reuse); "X+name" is base X plus one option.  No held-target shadowing in any base
    ("n4+seekheld" is the defaults).
    """
    VARIANTS["coop"] = ("mpc-coop", {})
    bases = {
        "p0": {"tie_rule": "priority", "reuse_steps": 0, "seek_held": False},
        "c4": {"tie_rule": "priority", "reuse_steps": 4, "seek_held": False},
        "n4": {"tie_rule": "nearest", "reuse_steps": 4, "seek_held": False},
    }
    options: dict[str, dict[str, Any]] = {
        "seq": {"update": "sequential"},
        "r0": {"reuse_steps": 0}, "r1": {"reuse_steps": 1}, "r2": {"reuse_steps": 2},
        "r3": {"reuse_steps": 3}, "r4": {"reuse_steps": 4},
        "sticky": {"sticky": True},
        "notie": {"tie_rule": "none"},
        "nearest": {"tie_rule": "nearest"},
        "noexchange": {"message_range": 1e-9},
        "cw0.2": {"coverage_weight": 0.2},
        "nopersist": {"persist": False},
        "noshare": {"share_targets": False},
        "follow": {"search": "follow"},
        "random": {"search": "random"},
        "seekheld": {"seek_held": True},
        "goal1": {"goal_weight": 1.0},
        "goal5": {"goal_weight": 5.0},
        "nT3": {"n_targets_max": 3}, "nT6": {"n_targets_max": 6},
        "nT7": {"n_targets_max": 7}, "nT8": {"n_targets_max": 8},
        "rho1": {"model.rho": 1.0},
        "N8b": {"horizon": 8, "model.input_blocks": [1, 1, 2, 4]},
        "N12b": {"horizon": 12, "model.input_blocks": [1, 1, 2, 4, 4]},
        "ignore": {"ignore_rule": True},
        "qc2e-4": {"model.q_center": 2e-4},
        "qc5e-5": {"model.q_center": 5e-5},
        "qclin": {"model.center_weighting": "linear"},
        "slack300": {"observation_slack": 300.0},
        "mem10": {"memory_steps": 10},
        "mem40": {"memory_steps": 40},
    }
    coop_variants: dict[str, dict[str, Any]] = {"noplanshared": {"plan_shared": False},
                        "noplanshared+r2": {"plan_shared": False, "reuse_steps": 2},
                        "noshare": {"share_targets": False},
                        "tol30": {"reuse_tolerance": 30.0},
                        "tol50": {"reuse_tolerance": 50.0},
                        "tol75": {"reuse_tolerance": 75.0},
                        "tol100": {"reuse_tolerance": 100.0},
                        "r2+tol30": {"reuse_steps": 2, "reuse_tolerance": 30.0},
                        "r1": {"reuse_steps": 1}, "r2": {"reuse_steps": 2},
                        "r0": {"reuse_steps": 0}, "r3": {"reuse_steps": 3}}
    for name, extra in coop_variants.items():
        VARIANTS[f"coop+{name}"] = ("mpc-coop", extra)
    for base, fixed in bases.items():
        VARIANTS[base] = ("mpc-coop", dict(fixed))
        for name, extra in options.items():
            VARIANTS[f"{base}+{name}"] = ("mpc-coop", {**fixed, **extra})


register_combos()

#: The second round's base: the defaults of the first study store, with every option added
#: since pinned off (so its rows keep their meaning when the defaults change).
VARIANTS["k0"] = ("mpc-coop", {"group_steps": 0, "group_other_weight": 1.0,
                               "group_yield": False, "group_covered": True,
                               "group_goal_weight": 0.0, "merge_radius": 0.0,
                               "group_reports": False, "claim_radius": 0.0,
                               "keep_reports": False})
#: Options of the second round of mpc-coop screens: a variant ``k0+a+b`` is the base plus
#: the options ``a`` and ``b`` of this table (resolved by :func:`variant`), e.g.
#: ``k0+g30+w0.3``.
COOP_OPTIONS: dict[str, dict[str, Any]] = {
    **{f"g{n}": {"group_steps": n} for n in (10, 15, 20, 30, 40, 50, 60)},
    **{f"w{w:g}": {"group_other_weight": w} for w in (0.0, 0.1, 0.3, 0.5, 0.7)},
    "y": {"group_yield": True},
    "nc": {"group_covered": False},
    "gr": {"group_reports": True},
    **{f"ca{f:g}": {"claim_radius": f} for f in (0.5, 0.7, 0.85, 1.0)},
    "kr": {"keep_reports": True},
    **{f"gg{w:g}": {"group_goal_weight": w} for w in (0.3, 1.0, 3.0, 10.0)},
    **{f"m{r}": {"merge_radius": float(r)} for r in (100, 150, 200, 300)},
    **{f"nT{n}": {"n_targets_max": n} for n in (4, 6, 7, 8, 10)},
    **{f"N{n}b": {"horizon": n, "model.input_blocks": b}
       for n, b in ((8, [1, 1, 2, 4]), (10, [1, 1, 2, 2, 4]), (12, [1, 1, 2, 4, 4]))},
    # third round (on top of "coop", the registered defaults)
    **{f"keep{r:g}": {"group_keep": r} for r in (0.6, 0.7, 0.8, 0.9, 0.95)},
    **{f"disc{g:g}": {"group_discount": g} for g in (0.9, 0.93, 0.95, 0.97)},
    **{f"mem{n}": {"memory_steps": n} for n in (10, 30, 40, 60)},
    "as": {"group_assign": True},
    "rel": {"release_others": True},
    # cost (on top of "coop")
    "lp": {"lp_first": True},
    # fourth round: finer distance polygon (in-model R1 = R1 cos(pi / n_d))
    **{f"nd{n}": {"model.n_d": n} for n in (12, 16, 24)},
}


def knowledge_of(name: str) -> tuple[str, str]:
    """``"coop~global"`` -> ``("coop", "global")``: a variant run under another knowledge
    rule (``cmommt.config.KNOWLEDGE_RULES``; default ``seed-4.2``)."""
    from cmommt.config import KNOWLEDGE_RULES

    base, sep, rule = name.partition("~")
    if sep and rule not in KNOWLEDGE_RULES:
        raise KeyError(name)
    return base, rule or "seed-4.2"


def variant(name: str) -> tuple[str, dict[str, Any]]:
    """A registered variant, or ``base+opt+...`` with options of :data:`COOP_OPTIONS`,
    optionally ``~RULE`` for a knowledge rule (:func:`knowledge_of`)."""
    name = knowledge_of(name)[0]
    if name in VARIANTS:
        return VARIANTS[name]
    base, *opts = name.split("+")
    if base not in VARIANTS or not opts or any(o not in COOP_OPTIONS for o in opts):
        raise KeyError(name)
    ctrl, params = VARIANTS[base]
    params = dict(params)
    for o in opts:
        params.update(COOP_OPTIONS[o])
    return ctrl, params


def run_one(name: str, point: tuple[int, int, float], index: int, base: int,
            steps: int) -> dict[str, Any]:
    from cmommt.config import Scenario
    from cmommt.controllers import make_controller
    from cmommt.experiments.seeding import run_seed
    from cmommt.sim.simulator import simulate

    ctrl, params = variant(name)
    n_r, n_t, radius = point
    sc = Scenario(n_robots=n_r, n_targets=n_t, work_radius=radius, steps=steps,
                  knowledge=knowledge_of(name)[1], seed=run_seed(base, index))
    res = simulate(sc, make_controller(ctrl, params))
    summ = res.summary()
    stats = res.solver_stats()
    row = {"variant": name, "point": f"{n_r}x{n_t}@{radius:g}", "index": index,
           "seed": sc.seed, "steps": steps, "a": float(res.a_metric),
           "wall": float(res.wall_time), "calls": stats.get("calls", 0),
           "tl_hits": stats.get("time_limit_hits", 0),
           "fallbacks": stats.get("fallbacks", 0), "roles": summ.get("roles", {})}
    if stats:
        row["call_hist"] = call_histogram(res.solve_times)
    return row


#: Upper edges [s] of the per-call time histogram: 0.1 ms to 10 s, 20 bins per decade.
HIST_EDGES = [1e-4 * 10 ** (i / 20) for i in range(101)]


def call_histogram(solve_times: Any) -> list[int]:
    """Counts of per-call times in the bins of :data:`HIST_EDGES` (last bin: above)."""
    import numpy as np

    st = np.asarray(solve_times, dtype=float)
    st = st[np.isfinite(st)]
    bins = np.searchsorted(np.asarray(HIST_EDGES), st)
    return np.bincount(bins, minlength=len(HIST_EDGES) + 1).tolist()


def hist_quantile(counts: list[int], q: float) -> float:
    """Upper bin edge [s] below which a share ``q`` of the calls of ``counts`` lies."""
    total = sum(counts)
    acc = 0
    for i, c in enumerate(counts):
        acc += c
        if acc >= q * total:
            return HIST_EDGES[min(i, len(HIST_EDGES) - 1)]
    return HIST_EDGES[-1]


def _done(out: Path) -> set[tuple[str, str, int, int]]:
    if not out.exists():
        return set()
    keys = set()
    for line in out.read_text().splitlines():
        if line.strip():
            r = json.loads(line)
            keys.add((r["variant"], r["point"], r["index"], r["steps"]))
    return keys


def run(variants: list[str], points: list[str], runs: int, workers: int, out: Path,
        base: int, steps: int) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    done = _done(out)
    jobs = []
    for i in range(runs):  # seed-major, so a partial sweep is balanced across variants
        for pt in points:
            for v in variants:
                p = parse_point(pt)
                if (v, point_name(*p), i, steps) not in done:
                    jobs.append((v, p, i))
    print(f"{len(jobs)} runs to do", file=sys.stderr, flush=True)
    with ProcessPoolExecutor(max_workers=workers) as pool, out.open("a") as fh:
        futs = [pool.submit(run_one, v, p, i, base, steps) for v, p, i in jobs]
        for k, f in enumerate(as_completed(futs), 1):
            r = f.result()
            fh.write(json.dumps(r) + "\n")
            fh.flush()
            print(f"[{k}/{len(jobs)}] {r['variant']} {r['point']} #{r['index']}: "
                  f"A={r['a']:.3f} ({r['wall']:.0f} s)", file=sys.stderr, flush=True)


def table(out: Path, ref: str, steps: int) -> str:
    rows: dict[tuple[str, str], dict[int, float]] = defaultdict(dict)
    walls: dict[tuple[str, str], list[float]] = defaultdict(list)
    for line in out.read_text().splitlines():
        if line.strip():
            r = json.loads(line)
            if r["steps"] == steps:
                rows[(r["point"], r["variant"])][r["index"]] = r["a"]
                walls[(r["point"], r["variant"])].append(r["wall"])
    lines = ["| point | variant | runs | A mean ± s.e. | paired Δ vs " + ref
             + " ± s.e. | s/run |", "|---|---|---|---|---|---|"]
    for (pt, v) in sorted(rows):
        a = rows[(pt, v)]
        vals = list(a.values())
        m, se = _mean_se(vals)
        r = rows.get((pt, ref), {})
        common = sorted(set(a) & set(r))
        if v != ref and common:
            dm, dse = _mean_se([a[i] - r[i] for i in common])
            delta = f"{dm:+.3f} ± {dse:.3f} (n={len(common)})"
        else:
            delta = "–"
        w = walls[(pt, v)]
        lines.append(f"| {pt} | {v} | {len(vals)} | {m:.3f} ± {se:.3f} | {delta} | "
                     f"{sum(w) / len(w):.1f} |")
    return "\n".join(lines)


def compact_table(outs: list[Path], ref: str, steps: int, variants: list[str] | None = None,
                  points: list[str] | None = None) -> str:
    """Variants as rows, points as columns: mean A and the paired difference vs ``ref``.

    Rows of several files are pooled (a run is keyed by variant, point and index).
    """
    rows: dict[tuple[str, str], dict[int, float]] = defaultdict(dict)
    for out in outs:
        for line in out.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                if r["steps"] == steps:
                    rows[(r["point"], r["variant"])][r["index"]] = r["a"]
    pts = points or sorted({p for p, _ in rows})
    names = variants or sorted({v for _, v in rows})
    short = [p.replace("x", "/").replace("@20000", "") for p in pts]
    head = "| variant | " + " | ".join(f"{p}: A | Δ vs {ref}" for p in short) + " |"
    lines = [head, "|---|" + "---|---|" * len(pts)]
    for v in names:
        cells = []
        for pt in pts:
            a, r = rows.get((pt, v), {}), rows.get((pt, ref), {})
            if not a:
                cells += ["–", "–"]
                continue
            m, _ = _mean_se(list(a.values()))
            common = sorted(set(a) & set(r))
            if v != ref and len(common) > 1:
                dm, dse = _mean_se([a[i] - r[i] for i in common])
                cells += [f"{m:.3f}", f"{dm:+.3f} ± {dse:.3f}"]
            else:
                cells += [f"{m:.3f}", "–"]
        lines.append(f"| {v} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


#: What a store's label ``name[...]`` says of a controller run with mpc's model options.
MODEL_OPTIONS = "mpc model options"
#: Longest short name of a controller in the study tables (their rows fit 80 columns).
SHORT_MAX = 16


def _model_options() -> dict[str, Any]:
    """The options of ``mpc``'s defaults that apply to a centralized MILP (dotted names).

    Memory and local-model size do not apply to one MILP over the team, and the solver's
    settings are not part of the model.
    """
    from cmommt.controllers.mpc import MPC_DEFAULTS

    return {k: v for k, v in MPC_DEFAULTS.items()
            if k not in ("memory_steps", "n_targets_max", "solver_tuning")}


def _store_labels(con: Any) -> dict[str, str]:
    """Controller -> label for one store: the name, plus the parameters the store's
    definition gives it (e.g. ``mpc[n_targets_max=5]``), so variants get their own rows."""
    from cmommt.controllers.base import get_controller, normalize_params

    row = con.execute("select value from meta where key = 'definition'").fetchone()
    params = json.loads(row[0]).get("controller_params", {}) if row else {}
    model_options = _model_options()
    out = {}
    for c, given in params.items():
        # Stores written before the MPC's model options were nested use their flat names.
        p = normalize_params(get_controller(c), given)
        if p == model_options:
            out[c] = c + "[" + MODEL_OPTIONS + "]"
        elif p:
            out[c] = c + "[" + ",".join(f"{k}={v}" for k, v in sorted(p.items())) + "]"
    return out


def _split_label(label: str) -> tuple[str, str]:
    """``name[inner]`` -> ``(name, inner)``; a plain name -> ``(name, "")``."""
    base, _, rest = label.partition("[")
    return base, rest[:-1]


def short_names(labels: list[str]) -> dict[str, str]:
    """Label -> the short name the study tables print, unique among ``labels``.

    A plain controller keeps its name.  ``X[mpc model options]`` is ``X+opts``; one
    parameter, ``X[key=value]``, is ``X+`` the initials of the key's words and the value
    (``mpc[n_targets_max=5]``: ``mpc+ntm5``); anything else, or a name longer than
    :data:`SHORT_MAX` characters or already taken, is ``X+v1``, ``X+v2``, ... in the order
    of ``labels`` (longer than :data:`SHORT_MAX` only if ``X`` itself is that long).
    """
    out: dict[str, str] = {}
    taken = {label for label in labels if "[" not in label}
    count: dict[str, int] = defaultdict(int)
    for label in labels:
        base, inner = _split_label(label)
        if not inner:
            out[label] = label
            continue
        key, eq, value = inner.partition("=")
        if inner == MODEL_OPTIONS:
            name = base + "+opts"
        elif eq and "," not in inner:
            words = key.rsplit(".", 1)[-1].split("_")
            name = base + "+" + "".join(w[:1] for w in words) + value
        else:
            name = ""
        if not name or len(name) > SHORT_MAX or name in taken:
            name = ""
            while not name or name in taken:
                count[base] += 1
                name = f"{base}+v{count[base]}"
        taken.add(name)
        out[label] = name
    return out


def _legend(short: dict[str, str]) -> list[str]:
    """Markdown list lines (at most 80 columns) that define each short name."""
    import textwrap

    lines = []
    for label, name in short.items():
        base, inner = _split_label(label)
        if not inner:
            continue
        if inner == MODEL_OPTIONS:
            opts = ", ".join(f"{k}={v}" for k, v in _model_options().items())
            text = f"`{name}`: `{label}`, {base} with the model options of mpc ({opts})"
        else:
            text = f"`{name}`: {base} with " + ", ".join(inner.split(","))
        lines += textwrap.wrap(text, 80, initial_indent="* ", subsequent_indent="  ",
                               break_long_words=False, break_on_hyphens=False)
    return lines


def store_table(dbs: list[Path]) -> str:
    """The study tables of ``cmommt experiment`` stores (docs/mpc.md, "The study").

    Long Markdown tables, one row per point or per point and controller, each row within
    80 columns: 1. the mean static bound of the point's scenarios (the stores' ``bounds``
    tables; ``cmommt results DB --bound`` fills them) and the ``acmommt`` -> bound gap;
    2. mean A ± s.e. (runs) and the paired difference − ``acmommt`` on shared seeds;
    3. that difference relative to ``acmommt``'s mean (gain) and the share of the gap
    closed (docs/experiments.md); 4. the other paired differences (every variant
    ``X[...]`` − ``X``, ``mpc`` − ``mpc-seed``) with their gain; 5. cost: median wall time
    per run, solver calls per run and time-limit hits per call.  A controller run with
    parameters (``--param``) has rows of its own, under a short name that a legend under
    the second table defines (:func:`short_names`).
    """
    import statistics
    import textwrap

    from cmommt.experiments import report
    from cmommt.experiments.bounds import bounds_by_key, run_key

    rows: list[dict[str, Any]] = []
    bounds: dict[tuple[Any, ...], float] = {}
    for db in dbs:
        from cmommt.experiments.store import connect_read_only

        # Read-only without leaving -wal/-shm beside the committed stores.
        with connect_read_only(db) as con:
            labels = _store_labels(con)
            cur = con.execute("select * from runs where steps = 200")
            names = [d[0] for d in cur.description]
            for values in cur:
                r = dict(zip(names, values))
                r["base"] = r["controller"]
                r["controller"] = labels.get(r["controller"], r["controller"])
                rows.append(r)
            if con.execute("select 1 from sqlite_master where name = 'bounds'").fetchone():
                cur = con.execute("select * from bounds")
                names = [d[0] for d in cur.description]
                bounds.update(bounds_by_key(dict(zip(names, v)) for v in cur))
    base_order = ("mpc", "mpc-seed", "mpc-central", "acmommt")
    found = {r["controller"] for r in rows}

    def order(label: str) -> tuple[int, str]:
        base = label.split("[")[0]
        return (base_order.index(base) if base in base_order else len(base_order), label)

    ctrls = sorted(found, key=order)
    short = short_names(ctrls)
    points = sorted({(r["n_robots"], r["n_targets"], r["work_radius"]) for r in rows})
    means: dict[tuple[Any, ...], dict[str, Any]] = {
        (s["n_robots"], s["n_targets"], s["work_radius"], s["controller"]): s
        for s in report.point_stats(rows)}
    point_bound: dict[tuple[Any, ...], list[float]] = defaultdict(list)
    seen: set[tuple[Any, ...]] = set()
    for r in rows:
        key = run_key(r)
        if key in bounds and key not in seen:
            seen.add(key)
            point_bound[(r["n_robots"], r["n_targets"], r["work_radius"])].append(bounds[key])

    def bound_cell(point: tuple[Any, ...]) -> str:
        b = point_bound.get(point)
        if not b:
            return "–"
        se = statistics.stdev(b) / math.sqrt(len(b)) if len(b) > 1 else math.nan
        return f"{statistics.fmean(b):.3f} ± {se:.3f} ({len(b)})"

    def gap_cell(point: tuple[Any, ...]) -> str:
        base = means.get((*point, "acmommt"))
        if not base or not point_bound.get(point):
            return "–"
        return f"{statistics.fmean(point_bound[point]) - base['a_mean']:.3f}"

    def at(nr: int, nt: int, rw: float) -> str:
        return f"| {nr}/{nt} | {rw:g} | "

    out = ["| n_R/n_T | R_work | bound ± s.e. (seeds) | acmommt → bound |",
           "|---|---|---|---|"]
    out += [at(*p) + f"{bound_cell(p)} | {gap_cell(p)} |" for p in points]

    # Each (point, controller) that ran, in the order of the points, then of ``ctrls``.
    ran = [(p, c) for p in points for c in ctrls if (*p, c) in means]
    pairs = [(c, "acmommt") for c in ctrls if c != "acmommt" and "acmommt" in found]
    pairs += [(c, c.split("[")[0]) for c in ctrls if "[" in c and c.split("[")[0] in found]
    if {"mpc", "mpc-seed"} <= found:
        pairs.append(("mpc", "mpc-seed"))
    diffs = {(s["n_robots"], s["n_targets"], s["work_radius"], s["controller"], b): s
             for b in {b for _, b in pairs} for s in report.paired_stats(rows, b)}

    def paired(key: tuple[Any, ...]) -> str:
        d = diffs.get(key)
        if d is None or d["n"] < 2:
            return "–"
        return f"{d['diff_mean']:+.3f} ± {d['diff_se']:.3f} ({d['n']})"

    def gain(key: tuple[Any, ...]) -> str:
        d = diffs.get(key)
        if d is None or d["n"] < 2 or not d["baseline_mean"] > 0:
            return "–"
        return f"{100 * d['gain']:+.1f} %"

    out += ["", "| n_R/n_T | R_work | controller | A ± s.e. (runs) | "
            "Δ vs acmommt ± s.e. (n) |", "|---|---|---|---|---|"]
    for p, c in ran:
        m = means[(*p, c)]
        out.append(at(*p) + f"{short[c]} | {m['a_mean']:.3f} ± {m['a_se']:.3f} ({m['n']}) | "
                   + ("–" if c == "acmommt" else paired((*p, c, "acmommt"))) + " |")
    legend = _legend(short)
    if legend:
        out += ["", "Controllers run with parameters:", "", *legend]

    shares = {(s["n_robots"], s["n_targets"], s["work_radius"], s["controller"]): s
              for s in report.paired_stats(rows, "acmommt", bounds)}

    def share_cell(key: tuple[Any, ...]) -> str:
        s = shares.get(key)
        if not bounds or s is None or not s["gap_n"]:
            return "–"
        if not math.isfinite(s["gap_closed"]):
            return f"— ({s['gap_n']}, no gap)"
        se = s["gap_closed_se"]
        se_text = f" ± {100 * se:.1f}" if math.isfinite(se) else ""
        return f"{100 * s['gap_closed']:+.1f}{se_text} % ({s['gap_n']})"

    if "acmommt" in found:
        out += ["", "| n_R/n_T | R_work | controller | gain vs acmommt | "
                "gap closed ± s.e. (n) |", "|---|---|---|---|---|"]
        out += [at(*p) + f"{short[c]} | {gain((*p, c, 'acmommt'))} | "
                f"{share_cell((*p, c))} |" for p, c in ran if c != "acmommt"]

    others = [(a, b) for a, b in pairs if b != "acmommt"]
    if others:
        out += ["", "| n_R/n_T | R_work | controller | vs | Δ ± s.e. (n) | gain |",
                "|---|---|---|---|---|---|"]
        out += [at(*p) + f"{short[a]} | {short[b]} | {paired((*p, a, b))} | "
                f"{gain((*p, a, b))} |"
                for p in points for a, b in others if (*p, a, b) in diffs]

    cost: dict[tuple[Any, ...], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r["controller"] != "acmommt":
            cost[(r["n_robots"], r["n_targets"], r["work_radius"], r["controller"])].append(r)
    out += ["", "| n_R/n_T | R_work | controller | s/run | calls/run | limit hits / calls |",
            "|---|---|---|---|---|---|"]
    for (nr, nt, rw, c) in sorted(cost, key=lambda k: (k[0], k[1], k[2], order(k[3]))):
        g = cost[(nr, nt, rw, c)]
        calls = sum(r["solver_calls"] or 0 for r in g)
        # mpc-central stores its one status per step for every robot: count calls.
        hits = sum((r["time_limit_hits"] or 0) // (nr if r["base"] == "mpc-central" else 1)
                   for r in g)
        out.append(at(nr, nt, rw) + f"{short[c]} | "
                   f"{statistics.median(r['wall_time'] or 0.0 for r in g):.1f} | "
                   f"{calls / len(g):.0f} | {hits} / {calls} |")
    out += ["", *textwrap.wrap("s/run: median wall time of a run; calls/run: mean solver "
                               "calls per run; limit hits: calls that hit the time limit.", 80)]
    return "\n".join(out)


def _mean_se(vals: list[float]) -> tuple[float, float]:
    n = len(vals)
    m = sum(vals) / n
    if n < 2:
        return m, float("nan")
    var = sum((x - m) ** 2 for x in vals) / (n - 1)
    return m, math.sqrt(var / n)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", default="seed,fix,acmommt")
    ap.add_argument("--points", default="2x8@20000")
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--seed", type=int, default=0, help="base seed (as cmommt experiment)")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/screen.jsonl"))
    ap.add_argument("--table", action="store_true", help="print the table only")
    ap.add_argument("--ref", default="seed")
    ap.add_argument("--list", action="store_true", help="list the variants")
    ap.add_argument("--compact", type=Path, nargs="+",
                    help="print a variants x points table of these JSON-lines files "
                         "(with --variants and --points to choose and order) and exit")
    ap.add_argument("--stores", type=Path, nargs="+",
                    help="print the study table of these cmommt experiment stores and exit")
    args = ap.parse_args(argv)
    missing = [p for p in [*(args.stores or []), *(args.compact or [])] if not p.is_file()]
    if missing:
        ap.error(f"--{'stores' if args.stores else 'compact'}: no such file: {missing[0]}")
    if args.stores:
        print(store_table(args.stores))
        return 0
    if args.compact:
        print(compact_table(args.compact, args.ref, args.steps,
                            args.variants.split(",") if args.variants != "seed,fix,acmommt"
                            else None, args.points.split(",")))
        return 0
    if args.list:
        for k, (c, p) in VARIANTS.items():
            print(f"{k:12s} {c} {p}")
        return 0
    if not args.table:
        variants = args.variants.split(",")
        unknown = []
        for v in variants:
            try:
                variant(v)
            except KeyError:
                unknown.append(v)
        if unknown:
            ap.error(f"unknown variants {unknown}; see --list")
        run(variants, args.points.split(","), args.runs, args.workers, args.out, args.seed,
            args.steps)
    print(table(args.out, args.ref, args.steps))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
