"""The leaderboard: per agent and task statistics over the episodes, and the ranking.

Statistics over the plants of one agent and task (µm, kV, as in the cells):

- ``e_rms_mean``, ``e_rms_std`` (population std over the plants), ``e_rms_worst`` (largest) and
  ``e_rms_calibrated`` (the calibrated instance, plant 0): rms error of the true displacement;
- ``e_rms_meas_mean``: rms error of the measured displacement (what the sensor saw);
- ``max_abs_e_worst``: largest |e| on any plant; ``rel_e_rms_mean``: e_rms in % of the task's range;
- ``v_rms_mean`` (rms voltage, kV) and ``dv_rms_mean`` (rms voltage change per period, kV): effort;
- ``failures``: episodes ended by a physical failure (their errors cover the time before it);
- ``experiment_s_mean``: seconds of open-loop experiments (``AgentContext.run_open_loop``) on a
  copy of the evaluation plant per episode, as the cells measured them;
- ``<metric>_mean`` for every other numeric metric (per-stair errors, agent stats).

The ranking has one row per agent, and one per RL algorithm trained with several seeds
(``ppo@seed0`` .. ``ppo@seed4`` are the row ``ppo``): its unit of replication is the training seed,
its score the IQM over seeds of each seed's mean e_rms, with a 95 % interval over whole seeds
(:func:`dea_gym.benchmark.seed_stats.over_seeds`); each seed's own row is in ``seed_ranking``. It
orders them by mean e_rms (over tasks and plants); those with a failure on any plant come after all
those without one. ``p_better`` is rliable's probability of improvement over the feedforward: the
chance that a run (a seed) has the lower e_rms on a cell, averaged over the cells. The statistics
and ranking are over every evaluation plant of every profile of the grid (the ensemble of twins, by
default); ``profiles`` holds the same for each profile alone, and ``agreement`` Kendall's tau
between the profiles' rankings and whether their top three agree. ``vs_feedforward`` is that mean
divided by the paper's feedforward's, and ``tasks_better`` counts the tasks where the agent's
``e_rms_mean`` is lower.

What each agent knows, per agent in the ranking: ``trials`` (earlier attempts of the same task on
the same plant it declares), ``experiment_s`` (the mean over tasks of ``experiment_s_mean``) and
``knowledge``, its declaration (:class:`dea_gym.agents.Knowledge`: the model it is built on, what
it identifies on the plant and whether that family is the simulator's own, whether it reads the
reference ahead).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from dea_gym.agents.base import NOT_DECLARED
from dea_gym.benchmark.grid import BenchmarkSpec
from dea_gym.benchmark.seed_stats import SEED_MARK, iqm, over_seeds, probability_of_improvement, seed_groups
from dea_gym.tables import markdown_table

REFERENCE_AGENT = "feedforward"
"""The agent every other is compared with: the paper's Eq. (2) feedforward."""

TRIALS_MARK = "†"
"""Appended to the names of agents that use earlier trials of the task on the same plant."""

ORACLE_ROW = "reference optimum"
"""The row of the reference optimum in the per-task table."""

SIMULATOR_FAMILY_MARK = "‡"
"""Appended to the model of agents that identify a model family that is the simulator's own."""

_SPECIAL = {"e_rms", "e_rms_meas", "max_abs_e", "rel_e_rms", "v_rms", "dv_rms", "steps", "failure", "experiment_s"}


@dataclass
class Leaderboard:
    """What ``OUT/leaderboard.json`` holds (:meth:`to_json`, :meth:`from_json`), from which
    ``leaderboard.md`` (:func:`to_markdown`) and ``leaderboard.csv`` (:func:`to_csv`) are made.
    Errors are µm, voltages kV, times s; every statistic is over every evaluation plant of every
    profile unless a field says otherwise. Non-finite numbers are ``null`` in the JSON."""

    spec: dict[str, Any]
    """The grid (:func:`spec_dict`): ``agents``, ``tasks``, ``profiles``, ``randomised_plants``,
    ``seeds`` (the evaluation seed of each plant index) and ``dt_ms``."""
    ranking: list[dict[str, Any]]
    """One row per agent and per RL algorithm (its seeds together), best first: ``rank``, ``agent``,
    ``seeds`` (null for an agent of one model), ``mean_e_rms`` (the mean over tasks of
    ``e_rms_mean``; of an algorithm, the IQM over its seeds of each seed's), ``mean_e_rms_ci`` (its
    95 % interval over seeds; null for one model), ``worst_e_rms``, ``vs_feedforward`` and
    ``vs_oracle`` (that mean over the reference's and the optimum's; ``vs_oracle`` null without a
    optimum) and ``vs_feedforward_ci``, ``p_better`` (the probability of improvement over the
    reference), ``tasks_better`` (tasks where it beats the reference), ``failures``, ``trials``,
    ``experiment_s`` and ``knowledge`` (its :class:`dea_gym.agents.Knowledge`: ``model``,
    ``identified``, ``simulator_family``, ``preview``)."""
    seed_ranking: list[dict[str, Any]]
    """The same rows for every agent of the grid, each training seed its own (``ppo@seed3``), best
    first, without the interval fields."""
    results: dict[str, dict[str, dict[str, Any]]]
    """Agent -> task -> the statistics of the module docstring (``plants``, ``e_rms_mean``, ...,
    ``failure_kinds``, ``vs_oracle``)."""
    oracle: dict[str, dict[str, float]] | None
    """Task -> the reference optimum's ``e_rms_mean`` and ``e_rms_worst`` over the same plants; null
    without an optimum."""
    profiles: dict[str, dict[str, Any]]
    """Profile -> ``results``, ``ranking``, ``seed_ranking`` and ``oracle`` as above, over that
    profile's plants alone."""
    agreement: dict[str, Any]
    """How far the profiles' rankings agree (:func:`agreement`): ``pairs`` (``profiles``,
    ``kendall_tau``), ``top`` (each profile's top :data:`TOP`) and ``same_top``."""
    seeded: dict[str, Any]
    """Agent family -> its statistics over training seeds (:func:`seeded_stats`)."""
    performance_profile: dict[str, Any]
    """The ranking's score distributions (rliable's performance profiles): ``taus`` (ratios to the
    feedforward's e_rms on the same cell) and, per ranking row, ``fraction``: the share of its
    episodes (every seed's, for an algorithm) whose ratio is at most each tau."""
    provenance: dict[str, Any]
    """The ``commits`` (``commit``, ``dirty``) and library ``versions`` the cells were computed with."""
    compute: dict[str, dict[str, float]]
    """Agent -> ``act_ms_mean`` and ``act_ms_max``: wall-clock ``act`` time per control period, ms."""
    command: str | None = None
    """The command that made the leaderboard."""

    def to_json(self) -> dict[str, Any]:
        """The fields as a JSON object, in their order."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_json(cls, data: Any, source: str = "leaderboard") -> Leaderboard:
        """The leaderboard of a JSON object :meth:`to_json` wrote; a ``ValueError`` naming ``source``
        if a field is missing."""
        names = [f.name for f in fields(cls)]
        missing = [n for n in names[:-1] if not isinstance(data, dict) or n not in data]
        if missing:
            raise ValueError(f"{source}: not a dea-gym leaderboard (no {missing}); rerun dea-gym benchmark")
        return cls(**{n: data.get(n) for n in names})


def aggregate(
    spec: BenchmarkSpec,
    payloads: dict[tuple[str, str, str, int, int], dict[str, Any]],
    optimum: dict[tuple[str, str, int], float] | None = None,
    command: str | None = None,
) -> Leaderboard:
    """The leaderboard of ``spec`` from its cells' payloads (keyed by agent, task, profile, plant
    index): statistics and ranking over every evaluation plant of every profile, the same per
    profile, and how far the profiles' rankings agree (:func:`agreement`). With ``optimum``, the
    reference optimum's e_rms (µm) keyed by task, profile and plant index
    (:func:`dea_gym.benchmark.oracle.optima`), also the optimum's statistics (``oracle``) and every
    agent's ratio to it (``vs_oracle``). ``command``: the command that made it."""
    knowledge = {agent: payloads[(agent, spec.tasks[0], *spec.episodes()[0])]["knowledge"] for agent in spec.agents}

    def board(profiles: Sequence[str]) -> dict[str, Any]:
        episodes = spec.episodes(profiles)
        results = {
            agent: {task: _task_stats([payloads[(agent, task, *ep)] for ep in episodes]) for task in spec.tasks}
            for agent in spec.agents
        }
        e = {agent: _cell_errors(spec, payloads, agent, episodes) for agent in spec.agents}
        f = None if optimum is None else _optimum_errors(spec.tasks, episodes, optimum)
        oracle = None if f is None else _oracle_stats(spec.tasks, f)
        for agent, tasks in results.items():
            for k, stats in enumerate(tasks.values()):
                stats["vs_oracle"] = (
                    None
                    if f is None
                    else vs_optimum(_task_part(e[agent], k, len(spec.tasks)), _task_part(f, k, len(spec.tasks)))
                )
        rows = _ranking(spec, results, knowledge, f, e)
        return {
            "results": results,
            "ranking": _headline(spec, rows, e, f),
            "seed_ranking": rows,
            "oracle": oracle,
            "errors": e,
        }

    overall = board(spec.profiles)
    per_profile = {profile: board([profile]) for profile in spec.profiles}
    errors = overall.pop("errors")
    for b in per_profile.values():
        del b["errors"]
    return Leaderboard(
        spec=spec_dict(spec),
        ranking=overall["ranking"],
        seed_ranking=overall["seed_ranking"],
        results=overall["results"],
        oracle=overall["oracle"],
        profiles=per_profile,
        agreement=agreement({p: b["ranking"] for p, b in per_profile.items()}),
        seeded=seeded_stats(spec, payloads),
        performance_profile=performance_profile(spec, overall["ranking"], errors),
        provenance=_provenance(payloads.values()),
        compute={agent: _compute([p for k, p in payloads.items() if k[0] == agent]) for agent in spec.agents},
        command=command,
    )


def _optimum_errors(
    tasks: Sequence[str], episodes: Sequence[tuple[str, int, int]], optimum: dict[tuple[str, str, int], float]
) -> np.ndarray:
    """The optimum's e_rms (µm) on every cell of ``episodes``, task by task (as :func:`_cell_errors`):
    a plant's, whatever its noise realisation; NaN where the store has none or its replay failed."""
    return np.array([optimum.get((task, p, i), math.nan) for task in tasks for p, i, _ in episodes], dtype=float)


def _task_part(e: np.ndarray, k: int, n_tasks: int) -> np.ndarray:
    """Task ``k``'s cells of ``e`` (``(..., cells)``, task by task)."""
    return e.reshape(*e.shape[:-1], n_tasks, -1)[..., k, :]


def vs_optimum(e: np.ndarray, f: np.ndarray, n_tasks: int = 1) -> Any:
    """e_rms ``e`` (``(..., cells)``, task by task) over the optimum's ``f`` (``(cells,)``) on the cells
    that have an optimum: the mean over the tasks that have one of the mean of ``e`` on those cells,
    over the same of ``f`` (a float, or an array over ``e``'s leading axes); ``None`` where no
    cell has an optimum. With an optimum on every cell: mean e_rms over the optimum's mean e_rms."""
    covered = ~np.isnan(f).reshape(n_tasks, -1)
    keep = covered.any(axis=1)
    if not keep.any():
        return None
    count = covered.sum(axis=1)[keep]
    mine = np.where(covered, e.reshape(*e.shape[:-1], n_tasks, -1), 0.0).sum(axis=-1)[..., keep] / count
    theirs = np.where(covered, f.reshape(n_tasks, -1), 0.0).sum(axis=-1)[keep] / count
    ratio = mine.mean(axis=-1) / theirs.mean()
    return float(ratio) if np.ndim(ratio) == 0 else ratio


def _oracle_stats(tasks: Sequence[str], f: np.ndarray) -> dict[str, dict[str, float]]:
    """Per task, the reference optimum's mean and worst e_rms (µm) over its cells that have one, and
    how many they are; NaN where none has."""
    stats = {}
    for k, task in enumerate(tasks):
        part = _task_part(f, k, len(tasks))
        covered = part[~np.isnan(part)]
        stats[task] = {
            "e_rms_mean": float(np.mean(covered)) if covered.size else math.nan,
            "e_rms_worst": float(np.max(covered)) if covered.size else math.nan,
            "cells": int(covered.size),
        }
    return stats


def _compute(cells: Sequence[dict[str, Any]]) -> dict[str, float]:
    """An agent's wall-clock ``act`` time per control period over its cells, ms: the mean of their
    means and the worst period (NaN for cells stored before it was measured)."""
    act = [c.get("act_ms", {"mean": math.nan, "max": math.nan}) for c in cells]
    return {"act_ms_mean": _mean(a["mean"] for a in act), "act_ms_max": max((a["max"] for a in act), default=math.nan)}


TOP = 3
"""The head of the ranking whose agreement between profiles the leaderboard reports."""


def agreement(rankings: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    """How far the rankings of several profiles agree: Kendall's tau (``scipy.stats.kendalltau``,
    tau-b) between the ranks each pair of profiles gives the agents, and whether their top
    :data:`TOP` are the same agents (in any order)."""
    from scipy.stats import kendalltau

    names = list(rankings)
    agents = sorted(r["agent"] for r in rankings[names[0]])
    ranks = {p: [next(r["rank"] for r in rankings[p] if r["agent"] == a) for a in agents] for p in names}
    pairs = []
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            tau = float(kendalltau(ranks[a], ranks[b]).statistic) if len(agents) > 1 else math.nan
            pairs.append({"profiles": [a, b], "kendall_tau": tau})
    tops = {p: sorted(r["agent"] for r in rankings[p][:TOP]) for p in names}
    return {"pairs": pairs, "top": tops, "same_top": all(t == tops[names[0]] for t in tops.values())}


def _task_stats(cells: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The statistics of one agent and task over its cells (module docstring)."""
    m = [c["metrics"] for c in cells]
    e = np.array([x["e_rms"] for x in m], dtype=float)
    failed = [x["failure"] for x in m if x["failure"] is not None]
    stats: dict[str, Any] = {
        "plants": len(cells),
        "e_rms_mean": float(np.mean(e)),
        "e_rms_std": float(np.std(e)),
        "e_rms_worst": float(np.max(e)),
        "e_rms_calibrated": float(e[0]),
        "e_rms_meas_mean": _mean(x["e_rms_meas"] for x in m),
        "max_abs_e_worst": float(np.max([x["max_abs_e"] for x in m])),
        "rel_e_rms_mean": _mean(x["rel_e_rms"] for x in m),
        "v_rms_mean": _mean(x["v_rms"] for x in m),
        "dv_rms_mean": _mean(x["dv_rms"] for x in m),
        "failures": len(failed),
        "failure_kinds": sorted(set(failed)),
        "trials": max(c["trials"] for c in cells),
        "experiment_s_mean": _mean(x["experiment_s"] for x in m),
    }
    for key in _extra_metrics(m):
        stats[f"{key}_mean"] = _mean(x.get(key, math.nan) for x in m)
    return stats


def _extra_metrics(metrics: Sequence[dict[str, Any]]) -> list[str]:
    """The numeric metrics, besides the common ones, that any of ``metrics`` holds (per-stair errors, agent stats)."""
    return sorted(
        {
            k
            for x in metrics
            for k, v in x.items()
            if k not in _SPECIAL and isinstance(v, (int, float)) and not isinstance(v, bool)
        }
    )


def _mean(values) -> float:
    return float(np.mean(np.asarray(list(values), dtype=float)))


def _cell_errors(
    spec: BenchmarkSpec,
    payloads: dict[tuple[str, str, str, int, int], dict[str, Any]],
    agent: str,
    episodes: Sequence[tuple[str, int, int]],
) -> np.ndarray:
    """``agent``'s e_rms (µm) on every cell of ``episodes``, task by task (tasks x episodes, flattened)."""
    return np.array(
        [payloads[(agent, task, *episode)]["metrics"]["e_rms"] for task in spec.tasks for episode in episodes],
        dtype=float,
    )


def _ranked(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """``rows`` best first (those with a failure last), each given its ``rank``."""
    rows.sort(key=lambda r: (r["failures"] > 0, r["mean_e_rms"], r["agent"]))
    for i, row in enumerate(rows, 1):
        row["rank"] = i
    return rows


def _ranking(
    spec: BenchmarkSpec,
    results: dict[str, dict[str, dict[str, Any]]],
    knowledge: dict[str, dict[str, Any]],
    f: np.ndarray | None,
    errors: dict[str, np.ndarray],
) -> list[dict[str, Any]]:
    """A row for every agent of ``results`` (:attr:`Leaderboard.seed_ranking`), best first; ``f``
    the optimum on each cell (:func:`_optimum_errors`) or ``None``."""
    ref = results.get(REFERENCE_AGENT)
    reference = errors.get(REFERENCE_AGENT)
    rows = [
        _ranking_row(agent, tasks, ref)
        | {
            "vs_oracle": None if f is None else vs_optimum(errors[agent], f, len(spec.tasks)),
            "p_better": probability_of_improvement(errors[agent][None, :], reference),
            "knowledge": knowledge[agent],
        }
        for agent, tasks in results.items()
    ]
    return _ranked(rows)


def _headline(
    spec: BenchmarkSpec,
    rows: list[dict[str, Any]],
    errors: dict[str, np.ndarray],
    f: np.ndarray | None,
) -> list[dict[str, Any]]:
    """The ranking (:attr:`Leaderboard.ranking`): the rows of the agents of one model as they are,
    and one row per algorithm trained with several seeds in place of its seeds' (:func:`_algorithm_row`)."""
    groups = seed_groups(spec.agents)
    seeded = {name for names in groups.values() for name in names.values()}
    by_agent = {r["agent"]: r for r in rows}
    single = {"seeds": None, "mean_e_rms_ci": None, "vs_feedforward_ci": None}
    headline = [single | {k: v for k, v in r.items() if k != "rank"} for r in rows if r["agent"] not in seeded]
    for algorithm, names in groups.items():
        seed_rows = [by_agent[name] for name in names.values()]
        e = np.array([errors[name] for name in names.values()])
        row = _algorithm_row(algorithm, seed_rows, e, errors.get(REFERENCE_AGENT), len(spec.tasks))
        row["vs_oracle"] = None if f is None else _vs_optimum_over_seeds(e, f, len(spec.tasks))
        headline.append(row)
    return _ranked(headline)


def _algorithm_row(
    algorithm: str,
    seed_rows: list[dict[str, Any]],
    e: np.ndarray,
    reference: np.ndarray | None,
    n_tasks: int,
) -> dict[str, Any]:
    """The ranking row of an algorithm (its ``vs_oracle`` aside) from its seeds' rows and their
    e_rms ``e`` (seeds x cells, task by task): the IQM over seeds of each seed's mean and its
    interval over whole seeds (:func:`over_seeds`), the worst case, failures and trials of any seed."""
    stats = over_seeds(e, least=0.0)
    ff = float(np.mean(reference)) if reference is not None else math.nan
    tasks_better = None
    if reference is not None:
        per_task = e.reshape(len(e), n_tasks, -1).mean(axis=2)  # seeds x tasks
        ref_task = reference.reshape(n_tasks, -1).mean(axis=1)
        tasks_better = int(sum(iqm(per_task[:, k]) < ref_task[k] for k in range(n_tasks)))
    return {
        "seeds": stats["seeds"],
        "mean_e_rms_ci": [stats["ci_low"], stats["ci_high"]],
        "vs_feedforward_ci": [stats["ci_low"] / ff, stats["ci_high"] / ff],
        "agent": algorithm,
        "mean_e_rms": stats["iqm"],
        "worst_e_rms": max(r["worst_e_rms"] for r in seed_rows),
        "vs_feedforward": stats["iqm"] / ff,
        "tasks_better": tasks_better,
        "failures": sum(r["failures"] for r in seed_rows),
        "trials": max(r["trials"] for r in seed_rows),
        "experiment_s": _mean(r["experiment_s"] for r in seed_rows),
        "p_better": probability_of_improvement(e, reference),
        "knowledge": seed_rows[0]["knowledge"],
    }


def _vs_optimum_over_seeds(e: np.ndarray, f: np.ndarray, n_tasks: int) -> float | None:
    """An algorithm's ratio to the optimum: the IQM over its seeds (rows of ``e``) of each seed's
    (:func:`vs_optimum`)."""
    ratios = vs_optimum(e, f, n_tasks)
    return None if ratios is None else iqm(ratios)


PROFILE_TAUS = tuple(float(t) for t in np.geomspace(0.05, 20.0, 53))
"""The ratios to the feedforward's e_rms at which :func:`performance_profile` is evaluated."""


def performance_profile(
    spec: BenchmarkSpec, ranking: list[dict[str, Any]], errors: dict[str, np.ndarray]
) -> dict[str, Any]:
    """rliable's score distributions of the ranking (:attr:`Leaderboard.performance_profile`): per
    row, the share of its episodes (an algorithm's: every seed's) whose e_rms over the feedforward's
    on the same cell is at most each of :data:`PROFILE_TAUS`; empty without the feedforward."""
    reference = errors.get(REFERENCE_AGENT)
    if reference is None:
        return {}
    groups = seed_groups(spec.agents)
    taus = np.array(PROFILE_TAUS)
    fraction = {}
    for row in ranking:
        names = list(groups[row["agent"]].values()) if row["seeds"] else [row["agent"]]
        ratios = np.concatenate([errors[name] / reference for name in names])
        fraction[row["agent"]] = [float(np.mean(ratios <= tau)) for tau in taus]
    return {"taus": list(PROFILE_TAUS), "fraction": fraction}


def _ranking_row(
    agent: str,
    tasks: dict[str, dict[str, Any]],
    ref: dict[str, dict[str, Any]] | None,
) -> dict[str, Any]:
    """One agent's ranking row (its ``vs_oracle``, ``knowledge`` and ``rank`` aside), against the
    reference's task statistics ``ref`` (if any)."""
    score = _mean(s["e_rms_mean"] for s in tasks.values())
    return {
        "agent": agent,
        "mean_e_rms": score,
        "worst_e_rms": max(s["e_rms_worst"] for s in tasks.values()),
        "vs_feedforward": score / _mean(r["e_rms_mean"] for r in ref.values()) if ref else math.nan,
        "tasks_better": sum(s["e_rms_mean"] < ref[t]["e_rms_mean"] for t, s in tasks.items()) if ref else None,
        "failures": sum(s["failures"] for s in tasks.values()),
        "trials": max(s["trials"] for s in tasks.values()),
        "experiment_s": _mean(s["experiment_s_mean"] for s in tasks.values()),
    }


def spec_dict(spec: BenchmarkSpec) -> dict[str, Any]:
    """The grid as recorded in the leaderboard and the manifest (dt in ms): its episodes per agent
    and the sha256 of their definition (:meth:`BenchmarkSpec.episodes_sha256`), from the seed set ``split``."""
    return {
        "agents": list(spec.agents),
        "tasks": list(spec.tasks),
        "profiles": list(spec.profiles),
        "randomised_plants": spec.plants,
        "realisations": spec.realisations,
        "split": spec.split,
        "episodes_per_agent": len(spec.tasks) * len(spec.episodes()),
        "episodes_sha256": spec.episodes_sha256(),
        "dt_ms": spec.dt * 1e3,
    }


def _provenance(payloads) -> dict[str, Any]:
    commits, versions = [], []
    for p in payloads:
        if p["commit"] not in commits:
            commits.append(p["commit"])
        if p["versions"] not in versions:
            versions.append(p["versions"])
    return {"commits": commits, "versions": versions}


def display_name(agent: str, trials: int) -> str:
    """The agent's name, marked with :data:`TRIALS_MARK` if it uses earlier trials."""
    return f"{agent}{TRIALS_MARK}" if trials > 0 else agent


def model_label(knowledge: dict[str, Any]) -> str:
    """The model an agent is built on, as the tables show it: ``+ identified`` where it identifies
    part of the plant on top of the paper's model, :data:`SIMULATOR_FAMILY_MARK` where the
    identified family is the simulator's own."""
    label = knowledge["model"]
    if knowledge["identified"] and label != "identified":
        label += " + identified"
    return label + (SIMULATOR_FAMILY_MARK if knowledge["simulator_family"] else "")


def preview_label(knowledge: dict[str, Any]) -> str:
    """Whether an agent reads the reference ahead: ``yes``, ``no`` or ``not declared``."""
    return {True: "yes", False: "no", None: NOT_DECLARED}[knowledge["preview"]]


Names = dict[str, str]
"""Agent -> the name the tables show (:func:`display_name`)."""


def to_markdown(board: Leaderboard) -> str:
    """The leaderboard as Markdown (µm and kV), with the command, commit and versions that made it:
    one section after another (:data:`SECTIONS`)."""
    name = {r["agent"]: display_name(r["agent"], r["trials"]) for r in [*board.ranking, *board.seed_ranking]}
    return "\n".join(line for section in SECTIONS for line in section(board, name)) + "\n"


def _header(board: Leaderboard, name: Names) -> list[str]:
    """The title, the grid in a sentence, and the command, commits and libraries that made it."""
    spec, prov = board.spec, board.provenance
    n, r = spec["randomised_plants"], spec["realisations"]
    calibrated = "its calibrated instance" + (f" {r} times, each with its own sensor noise" if r > 1 else "")
    randomised = "" if n == 0 else f", and {n} randomised instance{'s' if n > 1 else ''}, each a draw of its own"
    profiles = ", ".join(f"`{p}`" for p in spec["profiles"])
    lines = ["# dea-gym leaderboard", ""]
    lines.append(
        f"The {spec['split']} set (`dea_gym.seeds`): on each task of each plant profile ({profiles}), {calibrated}"
        f"{randomised}: {spec['episodes_per_agent']} episodes per agent, every episode its own seed; the set's "
        f"sha256 `{spec['episodes_sha256'][:16]}`. Control period {spec['dt_ms']:g} ms; errors in µm on the true "
        "displacement unless marked. "
        "Statistics are over every episode of every profile unless a section names one."
    )
    lines.append("")
    if board.command:
        lines.append(f"Made by `{board.command}`.")
    for c in prov["commits"]:
        sha = c.get("commit") or "unknown"
        lines.append(f"Commit `{sha}`" + (" with uncommitted changes" if c.get("dirty") else "") + ".")
    for v in prov["versions"]:
        lines.append("Libraries: " + ", ".join(f"{k} {val}" for k, val in v.items()) + ".")
    if len(prov["commits"]) > 1 or len(prov["versions"]) > 1:
        lines.append("")
        lines.append(
            "**Warning:** these cells were computed from more than one commit or library set "
            "(a resumed run on changed code); rerun with `--fresh` for a single-source leaderboard."
        )
    return lines


def _ranking_section(board: Leaderboard, name: Names) -> list[str]:
    """The ranking: one row per agent and per RL algorithm (its seeds together)."""
    return ["", "## Ranking", "", _rows_table(board, board.ranking, name)]


def _interval(value: float, ci: list[float] | None) -> str:
    """``value`` (3 decimals), with its interval where it has one."""
    if ci is None:
        return f"{value:.3f}"
    return f"{value:.3f} [{ci[0]:.3f}, {ci[1]:.3f}]"


def _rows_table(board: Leaderboard, rows: list[dict[str, Any]], name: Names) -> str:
    """The table of ranking ``rows`` (the ranking's, or the seeds' of :attr:`Leaderboard.seed_ranking`)."""
    n_tasks, oracle = len(board.spec["tasks"]), board.oracle
    headers = ["rank", "agent", "seeds", "mean e_rms µm", f"vs {REFERENCE_AGENT}", f"P(better than {REFERENCE_AGENT})"]
    headers += ["worst e_rms µm", *(["vs oracle"] if oracle else []), "tasks better", "failures", "trials"]
    headers += ["open-loop s", "model", "preview"]
    table = [
        [
            r["rank"],
            name[r["agent"]],
            r.get("seeds"),
            _interval(r["mean_e_rms"], r.get("mean_e_rms_ci")),
            _interval(r["vs_feedforward"], r.get("vs_feedforward_ci")),
            r["p_better"],
            r["worst_e_rms"],
            *([r["vs_oracle"]] if oracle else []),
            None if r["tasks_better"] is None else f"{r['tasks_better']}/{n_tasks}",
            r["failures"],
            r["trials"],
            r["experiment_s"],
            model_label(r["knowledge"]),
            preview_label(r["knowledge"]),
        ]
        for r in rows
    ]
    return markdown_table(headers, table, 3)


def _models(board: Leaderboard, agent: str) -> list[str]:
    """The registered agents of a ranking row: the agent, or an algorithm's seeds."""
    return _seed_names(board, agent) if agent in (board.seeded or {}) else [agent]


def _task_mean(board: Leaderboard, agent: str, task: str) -> float:
    """A ranking row's mean e_rms on ``task``: the agent's, or the IQM over an algorithm's seeds."""
    if agent in board.results:
        return board.results[agent][task]["e_rms_mean"]
    return board.seeded[agent]["tasks"][task]["iqm"]


def _partial(board: Leaderboard) -> bool:
    """Whether the reference optimum is known on some episodes of a task only."""
    episodes = board.spec["episodes_per_agent"] // len(board.spec["tasks"])
    return bool(board.oracle) and any(o["cells"] < episodes for o in board.oracle.values())


def _task_vs_oracle(board: Leaderboard, agent: str, task: str) -> float | None:
    """A ranking row's ratio to the reference optimum on ``task``: the agent's, or the IQM over an
    algorithm's seeds of each seed's (``None`` where no episode of the task has an optimum)."""
    ratios = [board.results[m][task]["vs_oracle"] for m in _models(board, agent)]
    return None if None in ratios else iqm(ratios)


def _knowledge_section(board: Leaderboard, name: Names) -> list[str]:
    """What each agent knows: trials, open-loop seconds, model, what it identifies, preview."""
    rows = []
    for r in board.ranking:
        cells = [board.results[m][t] for m in _models(board, r["agent"]) for t in board.spec["tasks"]]
        k, seconds = r["knowledge"], [c["experiment_s_mean"] for c in cells]
        spread = f"{min(seconds):.3f}" if min(seconds) == max(seconds) else f"{min(seconds):.3f}–{max(seconds):.3f}"
        rows.append([name[r["agent"]], r["trials"], spread, model_label(k), k["identified"] or "-", preview_label(k)])
    headers = ["agent", "trials", "open-loop s per episode", "model", "identified on the evaluation plant", "preview"]
    return ["", "## What each agent knows", "", markdown_table(headers, rows, 3)]


def _per_task_section(board: Leaderboard, name: Names) -> list[str]:
    """Each agent's mean e_rms per task, below the reference optimum's."""
    tasks, oracle = board.spec["tasks"], board.oracle
    optimum_row = [[ORACLE_ROW, *(oracle[t]["e_rms_mean"] for t in tasks)]] if oracle else []
    rows = optimum_row + [[name[r["agent"]], *(_task_mean(board, r["agent"], t) for t in tasks)] for r in board.ranking]
    return [
        "",
        "## Mean e_rms per task (µm)",
        "",
        "An RL algorithm's: the IQM over its seeds of each seed's mean."
        + (f" The `{ORACLE_ROW}` row: over the episodes whose plant has one alone." if _partial(board) else ""),
        "",
        markdown_table(["agent", *tasks], rows, 3),
    ]


def _oracle_ratio_section(board: Leaderboard, name: Names) -> list[str]:
    """Each agent's ratio to the reference optimum per task and over the tasks (none without an optimum)."""
    if not board.oracle:
        return []
    tasks = board.spec["tasks"]
    rows = [
        [
            name[r["agent"]],
            *(_task_vs_oracle(board, r["agent"], t) for t in tasks),
            r["vs_oracle"],
        ]
        for r in board.ranking
    ]
    episodes = board.spec["episodes_per_agent"] // len(tasks)
    covered = sorted({board.oracle[t]["cells"] for t in tasks})
    coverage = (
        f"The optimum is known on {'–'.join(map(str, covered))} of the {episodes} episodes of each task (the "
        "others' plants are not computed yet: `dea-gym oracle` names them); every ratio is over those alone. "
        if _partial(board)
        else ""
    )
    return [
        "",
        "## Ratio to the reference optimum",
        "",
        "Each agent's mean e_rms on a task divided by the reference optimum's on the same episodes (`reference "
        "optimum` above, `dea_gym.benchmark.oracle`; an RL algorithm's: the IQM over its seeds), and its mean over "
        "the tasks divided by the optimum's (`all tasks`). " + coverage + "The optimum is the best 0-10 kV voltage "
        "sequence found for each plant with full knowledge of it, an upper bound on the floor: 1 means the agent "
        "does as well as that sequence, and a ratio below 1 that it beat the optimiser where it stopped short.",
        "",
        markdown_table(["agent", *tasks, "all tasks"], rows, 2),
    ]


AGENT_TASK_COLUMNS = {
    "e_rms mean": "e_rms_mean",
    "std": "e_rms_std",
    "worst": "e_rms_worst",
    "e_rms meas": "e_rms_meas_mean",
    "max abs e": "max_abs_e_worst",
    "rel %": "rel_e_rms_mean",
    "V rms kV": "v_rms_mean",
    "ΔV rms kV": "dv_rms_mean",
    "failures": "failures",
}
"""The per agent and task table's columns after ``task`` and ``agent``: header -> statistic."""


def _agent_task_section(board: Leaderboard, name: Names) -> list[str]:
    """Every statistic per agent and task, each task's agents best first."""
    rows = []
    for task in board.spec["tasks"]:
        for a in sorted((r["agent"] for r in board.seed_ranking), key=lambda a: board.results[a][task]["e_rms_mean"]):
            rows.append([task, name[a], *(board.results[a][task][k] for k in AGENT_TASK_COLUMNS.values())])
    return ["", "## Per agent and task", "", markdown_table(["task", "agent", *AGENT_TASK_COLUMNS], rows, 3)]


STAIR_COLUMNS = {
    "stair 2 osc µm": "stair2_osc",
    "stair 2 steady µm": "stair2_steady",
    "stair 2 final x µm": "stair2_final",
    "stair 4 final x µm": "stair4_final",
}
"""The stair table's columns: header -> per-stair metric."""


def _stair_section(board: Leaderboard, name: Names) -> list[str]:
    """The paper's Fig. 5 numbers of the stair (none without the stair task)."""
    if "stair" not in board.spec["tasks"]:
        return []
    rows = [
        [name[r["agent"]], *(board.results[r["agent"]]["stair"].get(f"{k}_mean") for k in STAIR_COLUMNS.values())]
        for r in board.seed_ranking
    ]
    return [
        "",
        "## Stair (paper Fig. 5): stair 2 oscillation (first 0.4 s) and steady state, final x of stairs 2 and 4",
        "",
        markdown_table(["agent", *STAIR_COLUMNS], rows, 3),
    ]


def _plots_section(board: Leaderboard, name: Names) -> list[str]:
    """The plot of each task (``OUT/plots/<task>.png``) and the performance profile."""
    spec = board.spec
    lines = [
        "",
        f"## Plots (the calibrated `{spec['profiles'][0]}`)",
        "",
        *(f"![{t}](plots/{t}.png)" for t in spec["tasks"]),
    ]
    if board.performance_profile:
        lines += [
            "",
            "## Performance profile",
            "",
            f"The share of each ranking row's episodes (an RL algorithm's: every seed's) whose e_rms is at most tau "
            f"times the {REFERENCE_AGENT}'s on the same cell (rliable's score distributions; "
            "`OUT/plots/performance_profile.png`).",
            "",
            "![performance profile](plots/performance_profile.png)",
        ]
    return lines


def _notes_section(board: Leaderboard, name: Names) -> list[str]:
    """What the columns mean, and the marks."""
    lines = [
        "",
        "## Notes",
        "",
        "Mean, std (population) and worst case are over the episodes (every plant and noise realisation). "
        "`e_rms meas` is the error of the measured displacement; `rel %` is e_rms in % of the task's range; "
        "`V rms` and `ΔV rms` (rms voltage change per control period) are the control effort. Agents with a failure "
        "rank after those without.",
        "",
        "What each agent knows: `trials`, the earlier attempts of the same task on the same plant it uses (as it "
        "declares); `open-loop s`, the simulated seconds of open-loop experiments it ran on a copy of the evaluation "
        "plant before each episode (trials included; measured; the ranking shows the mean over tasks, the table the "
        "range); `model`, the plant model it is built on (`none`, `paper Eq. (1)` with the paper's identified "
        "parameters, or `identified` on the plant; `+ identified` where it identifies part of the plant on top of the "
        "paper's model); `preview`, whether it reads the reference ahead of the present. `not declared`: the agent "
        "does not say (`dea_gym.agents.Knowledge`).",
    ]
    if any(r["trials"] for r in board.ranking):
        lines.append(
            f"{TRIALS_MARK} uses earlier trials of the same task on the same plant (number in the `trials` column)."
        )
    if any(r["knowledge"]["simulator_family"] for r in board.ranking):
        lines.append(
            f"{SIMULATOR_FAMILY_MARK} identifies a model family that is the simulator's own: the evaluation plant is "
            "built from it, so the fit can recover the plant's own parameters, where on a real actuator the family "
            "would only approximate it."
        )
    return lines


COMPUTE_HEADING = "## Compute per control period"
"""The leaderboard's one machine-dependent section (the tests leave it out when they compare runs)."""


def _compute_section(board: Leaderboard, name: Names) -> list[str]:
    """Each agent's wall-clock ``act`` time per control period (:func:`_compute`), as measured."""
    compute = board.compute or {}
    rows = [
        [
            name[r["agent"]],
            compute.get(r["agent"], {}).get("act_ms_mean"),
            compute.get(r["agent"], {}).get("act_ms_max"),
        ]
        for r in board.seed_ranking
    ]
    return [
        "",
        COMPUTE_HEADING,
        "",
        "The wall-clock time of each agent's `act` per control period, in ms: its mean and its worst period over "
        "every cell, on the machine that ran them (so machine-dependent, and not in `leaderboard.csv`). A "
        "controller of the rig has the period to compute its output in. An agent that acts for a group of episodes "
        "in one call (an RL policy: one forward pass for all) is charged an equal share of each call.",
        "",
        markdown_table(["agent", "act ms mean", "act ms worst"], rows, 3),
    ]


def _ensemble_section(board: Leaderboard, name: Names) -> list[str]:
    """The ranking on each profile alone, and how far the profiles agree (none for one profile)."""
    per, profiles = board.profiles, board.spec["profiles"]
    if len(profiles) < 2:
        return []
    lines = ["", "## Ranking per profile", ""]
    lines.append(
        "Rank (mean e_rms µm over the profile's own plants) of each agent on each profile alone; "
        "`overall` is the ranking above."
    )
    lines.append("")
    rank = {p: {r["agent"]: r for r in per[p]["ranking"]} for p in profiles}
    rows = [
        [
            name[r["agent"]],
            r["rank"],
            *(f"{rank[p][r['agent']]['rank']} ({rank[p][r['agent']]['mean_e_rms']:.3f})" for p in profiles),
        ]
        for r in board.ranking
    ]
    lines.append(markdown_table(["agent", "overall", *profiles], rows, 3))
    agree = board.agreement
    lines += [
        "",
        "Agreement between the profiles' rankings (Kendall's tau-b over every agent's rank; 1: the same order):",
        "",
    ]
    lines.append(
        markdown_table(
            ["profiles", "Kendall's tau"], [[" vs ".join(p["profiles"]), p["kendall_tau"]] for p in agree["pairs"]], 3
        )
    )
    lines += [
        "",
        f"Top {TOP} on each profile: " + "; ".join(f"`{p}`: {', '.join(agree['top'][p])}" for p in profiles) + ".",
    ]
    lines.append(f"The top {TOP} are {'the same' if agree['same_top'] else 'not the same'} on every profile.")
    return lines


CSV_FIELDS = (
    "agent",
    "task",
    "rank",
    "trials",
    "plants",
    "e_rms_mean",
    "e_rms_std",
    "e_rms_worst",
    "e_rms_calibrated",
    "e_rms_meas_mean",
    "max_abs_e_worst",
    "rel_e_rms_mean",
    "v_rms_mean",
    "dv_rms_mean",
    "failures",
    "experiment_s_mean",
    "model",
    "identified",
    "simulator_family",
    "preview",
    "vs_oracle",
)


def to_csv(board: Leaderboard) -> str:
    """One row per agent and task (µm, kV, s), in ranking order, with what the agent knows."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_FIELDS)
    for r in board.seed_ranking:
        for task, s in board.results[r["agent"]].items():
            row = {"agent": r["agent"], "task": task, "rank": r["rank"]} | s | r["knowledge"]
            writer.writerow([repr(row[f]) if isinstance(row[f], float) else row[f] for f in CSV_FIELDS])
    return buf.getvalue()


EPISODE_FIELDS = (
    "agent",
    "task",
    "profile",
    "plant",
    "realisation",
    "seed",
    "randomize",
    "e_rms",
    "e_rms_meas",
    "max_abs_e",
    "v_rms",
    "failure",
)
"""The columns of ``episodes.csv``: which episode (:class:`dea_gym.benchmark.grid.Cell`) and its
main metrics (µm, kV)."""


def episodes_csv(payloads: Iterable[dict[str, Any]]) -> str:
    """One row per cell (``episodes.csv``, :data:`EPISODE_FIELDS`), in the order given: the
    per-episode numbers every statistic of the leaderboard is computed from."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(EPISODE_FIELDS)
    for payload in payloads:
        cell, m = payload["cell"], payload["metrics"]
        row = {"plant": cell["plant_index"], **cell, **m}
        writer.writerow(
            ["" if row[f] is None else repr(row[f]) if isinstance(row[f], float) else row[f] for f in EPISODE_FIELDS]
        )
    return buf.getvalue()


def seeded_stats(spec: BenchmarkSpec, payloads: dict[tuple[str, str, str, int, int], dict[str, Any]]) -> dict[str, Any]:
    """For each algorithm registered per training seed (``<agent>@seed<k>``,
    :mod:`dea_gym.benchmark.seed_stats`): per task, the IQM over seeds of each seed's mean e_rms over
    the episodes, with its 95 % interval over whole seeds (:func:`over_seeds`)."""
    episodes = spec.episodes()  # every episode of every profile
    out: dict[str, Any] = {}
    for agent, names in seed_groups(spec.agents).items():
        e = np.array(
            [
                [[payloads[(name, t, *episode)]["metrics"]["e_rms"] for episode in episodes] for t in spec.tasks]
                for name in names.values()
            ],
            dtype=float,
        )
        tasks = {t: over_seeds(e[:, k, :], least=0.0) for k, t in enumerate(spec.tasks)}
        out[agent] = {"seeds": list(names), "tasks": tasks}
    return out


def seeded_section(board: Leaderboard, name: Names) -> list[str]:
    """The leaderboard's section on algorithms trained with several seeds: per task, the IQM over
    seeds and its interval, and every seed's row of the ranking (empty if there is none)."""
    seeded = board.seeded or {}
    if not seeded:
        return []
    tasks = board.spec["tasks"]

    def ci(s: dict[str, float]) -> str:
        return f"{s['iqm']:.3f} [{s['ci_low']:.3f}, {s['ci_high']:.3f}]"

    lines = ["", "## RL agents over training seeds", ""]
    lines.append(
        "The unit of replication is the training seed. Per task: the IQM over seeds of each seed's mean e_rms (µm) "
        "over its episodes, and its 95 % interval over whole seeds: the hull of the expanded-percentile "
        "bootstrap that resamples seeds and, within each, its episodes, and Student's t interval of the seeds' means "
        "(`dea_gym.benchmark.seed_stats.over_seeds`)."
    )
    lines.append("")
    rows = [
        [agent, len(entry["seeds"]), *(ci(entry["tasks"][t]) for t in tasks)] for agent, entry in sorted(seeded.items())
    ]
    lines.append(markdown_table(["agent", "seeds", *tasks], rows, 3))
    seeded_names = {n for r in board.ranking if r["seeds"] for n in _seed_names(board, r["agent"])}
    lines += [
        "",
        "### Every training seed",
        "",
        "Each seed's model as its own agent; `rank` is its place among every agent and every seed.",
        "",
    ]
    lines.append(_rows_table(board, [r for r in board.seed_ranking if r["agent"] in seeded_names], name))
    return lines


def _seed_names(board: Leaderboard, algorithm: str) -> list[str]:
    """The registered names of ``algorithm``'s seeds (``ppo@seed0``, ...)."""
    return [f"{algorithm}{SEED_MARK}{seed}" for seed in board.seeded[algorithm]["seeds"]]


SECTIONS: tuple[Callable[[Leaderboard, Names], list[str]], ...] = (
    _header,
    _ranking_section,
    _knowledge_section,
    _compute_section,
    _per_task_section,
    _oracle_ratio_section,
    _ensemble_section,
    _agent_task_section,
    _stair_section,
    seeded_section,
    _plots_section,
    _notes_section,
)
"""The sections of ``leaderboard.md``, in order; each returns its lines (none where it does not apply)."""
