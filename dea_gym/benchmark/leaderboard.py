"""The leaderboard: per agent and task statistics over the evaluation plants, and the ranking.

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

The ranking orders agents by the mean over tasks of ``e_rms_mean``; agents with a failure on any
plant come after all agents without one. The statistics and ranking are over every evaluation plant
of every profile of the grid (the ensemble of twins, by default); ``profiles`` holds the same for
each profile alone, and ``agreement`` Kendall's tau between the profiles' rankings and whether their
top three agree. ``vs_feedforward`` is that mean divided by the paper's
feedforward's, and ``tasks_better`` counts the tasks where the agent's ``e_rms_mean`` is lower.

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
from collections.abc import Sequence
from typing import Any

import numpy as np

from dea_gym.agents.base import NOT_DECLARED
from dea_gym.benchmark.grid import BenchmarkSpec
from dea_gym.benchmark.seed_stats import seed_groups, summarize
from dea_gym.tables import markdown_table

REFERENCE_AGENT = "feedforward"
"""The agent every other is compared with: the paper's Eq. (2) feedforward."""

TRIALS_MARK = "†"
"""Appended to the names of agents that use earlier trials of the task on the same plant."""

ORACLE_ROW = "oracle (floor)"
"""The reference row of the oracle floor in the per-task table."""

SIMULATOR_FAMILY_MARK = "‡"
"""Appended to the model of agents that identify a model family that is the simulator's own."""

_SPECIAL = {"e_rms", "e_rms_meas", "max_abs_e", "rel_e_rms", "v_rms", "dv_rms", "steps", "failure", "experiment_s"}


def aggregate(
    spec: BenchmarkSpec,
    payloads: dict[tuple[str, str, str, int], dict[str, Any]],
    floor: dict[tuple[str, str, int], float] | None = None,
) -> dict[str, Any]:
    """The leaderboard of ``spec`` from its cells' payloads (keyed by agent, task, profile, plant
    index): statistics and ranking over every evaluation plant of every profile, the same per
    profile, and how far the profiles' rankings agree (:func:`agreement`). With ``floor``, the
    oracle floor's e_rms (µm) keyed by task, profile and plant index
    (:func:`dea_gym.benchmark.oracle.floors`), also the floor's statistics (``oracle``) and every
    agent's ratio to it (``vs_oracle``)."""
    knowledge = {agent: payloads[(agent, spec.tasks[0], spec.profiles[0], 0)]["knowledge"] for agent in spec.agents}

    def board(profiles: Sequence[str]) -> dict[str, Any]:
        plants = [(p, i) for p in profiles for i in range(spec.plants + 1)]
        results = {
            agent: {task: _task_stats([payloads[(agent, task, p, i)] for p, i in plants]) for task in spec.tasks}
            for agent in spec.agents
        }
        oracle = None if floor is None else _oracle_stats(spec.tasks, plants, floor)
        for tasks in results.values():
            for task, stats in tasks.items():
                stats["vs_oracle"] = stats["e_rms_mean"] / oracle[task]["e_rms_mean"] if oracle else None
        return {"results": results, "ranking": _ranking(spec, results, knowledge, oracle), "oracle": oracle}

    overall = board(spec.profiles)
    per_profile = {profile: board([profile]) for profile in spec.profiles}
    return {
        "spec": spec_dict(spec),
        "ranking": overall["ranking"],
        "results": overall["results"],
        "oracle": overall["oracle"],
        "profiles": per_profile,
        "agreement": agreement({p: b["ranking"] for p, b in per_profile.items()}),
        "seeded": seeded_stats(spec, payloads),
        "provenance": _provenance(payloads.values()),
        "compute": {agent: _compute([p for k, p in payloads.items() if k[0] == agent]) for agent in spec.agents},
    }


def _oracle_stats(
    tasks: Sequence[str], plants: Sequence[tuple[str, int]], floor: dict[tuple[str, str, int], float]
) -> dict[str, dict[str, float]]:
    """Per task, the oracle floor's mean and worst e_rms (µm) over ``plants``; NaN where a plant has
    no floor."""
    stats = {}
    for task in tasks:
        e = np.array([floor.get((task, p, i), math.nan) for p, i in plants], dtype=float)
        stats[task] = {"e_rms_mean": float(np.mean(e)), "e_rms_worst": float(np.max(e))}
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
    m = [c["metrics"] for c in cells]
    e = np.array([x["e_rms"] for x in m], dtype=float)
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
        "failures": sum(x["failure"] is not None for x in m),
        "failure_kinds": sorted({x["failure"] for x in m if x["failure"] is not None}),
        "trials": max(c["trials"] for c in cells),
        "experiment_s_mean": _mean(x["experiment_s"] for x in m),
    }
    extra = sorted(
        {
            k
            for x in m
            for k, v in x.items()
            if k not in _SPECIAL and isinstance(v, (int, float)) and not isinstance(v, bool)
        }
    )
    for key in extra:
        stats[f"{key}_mean"] = _mean(x.get(key, math.nan) for x in m)
    return stats


def _mean(values) -> float:
    return float(np.mean(np.asarray(list(values), dtype=float)))


def _ranking(
    spec: BenchmarkSpec,
    results: dict[str, dict[str, dict[str, Any]]],
    knowledge: dict[str, dict[str, Any]],
    oracle: dict[str, dict[str, float]] | None,
) -> list[dict[str, Any]]:
    ref = results.get(REFERENCE_AGENT)
    ref_score = _mean(ref[t]["e_rms_mean"] for t in spec.tasks) if ref else math.nan
    oracle_score = _mean(oracle[t]["e_rms_mean"] for t in spec.tasks) if oracle else None
    rows = []
    for agent, tasks in results.items():
        score = _mean(s["e_rms_mean"] for s in tasks.values())
        rows.append(
            {
                "agent": agent,
                "mean_e_rms": score,
                "worst_e_rms": max(s["e_rms_worst"] for s in tasks.values()),
                "vs_feedforward": score / ref_score if ref else math.nan,
                "vs_oracle": score / oracle_score if oracle_score else None,
                "tasks_better": sum(s["e_rms_mean"] < ref[t]["e_rms_mean"] for t, s in tasks.items()) if ref else None,
                "failures": sum(s["failures"] for s in tasks.values()),
                "trials": max(s["trials"] for s in tasks.values()),
                "experiment_s": _mean(s["experiment_s_mean"] for s in tasks.values()),
                "knowledge": knowledge[agent],
            }
        )
    rows.sort(key=lambda r: (r["failures"] > 0, r["mean_e_rms"], r["agent"]))
    for i, row in enumerate(rows, 1):
        row["rank"] = i
    return rows


def spec_dict(spec: BenchmarkSpec) -> dict[str, Any]:
    """The grid as recorded in the leaderboard and the manifest (dt in ms)."""
    from dea_gym.benchmark.seeds import evaluation_seed

    return {
        "agents": list(spec.agents),
        "tasks": list(spec.tasks),
        "profiles": list(spec.profiles),
        "randomised_plants": spec.plants,
        "seeds": [evaluation_seed(i) for i in range(spec.plants + 1)],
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


def to_markdown(board: dict[str, Any], command: str | None = None) -> str:
    """The leaderboard as Markdown (µm and kV), with the command, commit and versions that made it."""
    spec, results, ranking = board["spec"], board["results"], board["ranking"]
    trials = {r["agent"]: r["trials"] for r in ranking}
    name = {a: display_name(a, trials[a]) for a in trials}
    prov = board["provenance"]
    lines = ["# dea-gym leaderboard", ""]
    seeds = spec["seeds"]
    n = spec["randomised_plants"]
    held_out = (
        "no randomised instances"
        if n == 0
        else f"{n} held-out randomised instance{'s' if n > 1 else ''} "
        f"(seed{'s' if n > 1 else ''} {seeds[1]}{f'–{seeds[-1]}' if n > 1 else ''})"
    )
    profiles = ", ".join(f"`{p}`" for p in spec["profiles"])
    lines.append(
        f"Plant profile{'s' if len(spec['profiles']) > 1 else ''} {profiles}: of each, the calibrated instance "
        f"(seed {seeds[0]}) and {held_out}; control period {spec['dt_ms']:g} ms; errors in µm on the true displacement "
        "unless marked. "
        "Statistics are over every evaluation plant of every profile unless a section names one."
    )
    lines.append("")
    if command:
        lines.append(f"Made by `{command}`.")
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
    oracle = board.get("oracle")
    lines += ["", "## Ranking", ""]
    lines.append(
        markdown_table(
            [
                "rank",
                "agent",
                "mean e_rms µm",
                "worst e_rms µm",
                f"vs {REFERENCE_AGENT}",
                *(["vs oracle"] if oracle else []),
                "tasks better",
                "failures",
                "trials",
                "open-loop s",
                "model",
                "preview",
            ],
            [
                [
                    r["rank"],
                    name[r["agent"]],
                    r["mean_e_rms"],
                    r["worst_e_rms"],
                    r["vs_feedforward"],
                    *([r["vs_oracle"]] if oracle else []),
                    None if r["tasks_better"] is None else f"{r['tasks_better']}/{len(spec['tasks'])}",
                    r["failures"],
                    r["trials"],
                    r["experiment_s"],
                    model_label(r["knowledge"]),
                    preview_label(r["knowledge"]),
                ]
                for r in ranking
            ],
            3,
        )
    )
    lines += ["", "## What each agent knows", ""]
    rows = []
    for r in ranking:
        k, seconds = r["knowledge"], [results[r["agent"]][t]["experiment_s_mean"] for t in spec["tasks"]]
        spread = f"{min(seconds):.3f}" if min(seconds) == max(seconds) else f"{min(seconds):.3f}–{max(seconds):.3f}"
        rows.append([name[r["agent"]], r["trials"], spread, model_label(k), k["identified"] or "-", preview_label(k)])
    lines.append(
        markdown_table(
            ["agent", "trials", "open-loop s per episode", "model", "identified on the evaluation plant", "preview"],
            rows,
            3,
        )
    )
    lines += _compute_section(board, name)
    lines += ["", "## Mean e_rms per task (µm)", ""]
    order = [r["agent"] for r in ranking]
    by_agent = {r["agent"]: r["vs_oracle"] for r in ranking}
    floor_row = [[ORACLE_ROW, *(oracle[t]["e_rms_mean"] for t in spec["tasks"])]] if oracle else []
    lines.append(
        markdown_table(
            ["agent", *spec["tasks"]],
            floor_row + [[name[a], *(results[a][t]["e_rms_mean"] for t in spec["tasks"])] for a in order],
            3,
        )
    )
    if oracle:
        lines += ["", "## Ratio to the oracle floor", ""]
        lines.append(
            "Each agent's mean e_rms on a task divided by the oracle floor's on the same plants (`oracle (floor)` "
            "above, `dea_gym.benchmark.oracle`), and its mean over the tasks divided by the floor's (`all tasks`). "
            "The floor is the lowest e_rms that any 0-10 kV voltage sequence was found to reach on each plant with "
            "full knowledge of it: 1 means nothing left to gain, and since the floor is an achievable value, a ratio "
            "below 1 means the agent beat the optimiser where it stopped short."
        )
        lines.append("")
        lines.append(
            markdown_table(
                ["agent", *spec["tasks"], "all tasks"],
                [[name[a], *(results[a][t]["vs_oracle"] for t in spec["tasks"]), by_agent[a]] for a in order],
                2,
            )
        )
    if len(spec["profiles"]) > 1:
        lines += _ensemble_section(board, name)
    lines += ["", "## Per agent and task", ""]
    rows = []
    for task in spec["tasks"]:
        for a in sorted(order, key=lambda a: results[a][task]["e_rms_mean"]):
            s = results[a][task]
            rows.append(
                [
                    task,
                    name[a],
                    s["e_rms_mean"],
                    s["e_rms_std"],
                    s["e_rms_worst"],
                    s["e_rms_meas_mean"],
                    s["max_abs_e_worst"],
                    s["rel_e_rms_mean"],
                    s["v_rms_mean"],
                    s["dv_rms_mean"],
                    s["failures"],
                ]
            )
    lines.append(
        markdown_table(
            [
                "task",
                "agent",
                "e_rms mean",
                "std",
                "worst",
                "e_rms meas",
                "max abs e",
                "rel %",
                "V rms kV",
                "ΔV rms kV",
                "failures",
            ],
            rows,
            3,
        )
    )
    if "stair" in spec["tasks"]:
        lines += [
            "",
            "## Stair (paper Fig. 5): stair 2 oscillation (first 0.4 s) and steady state, final x of stairs 2 and 4",
            "",
        ]
        lines.append(
            markdown_table(
                ["agent", "stair 2 osc µm", "stair 2 steady µm", "stair 2 final x µm", "stair 4 final x µm"],
                [
                    [
                        name[a],
                        *(
                            results[a]["stair"].get(f"{k}_mean")
                            for k in ("stair2_osc", "stair2_steady", "stair2_final", "stair4_final")
                        ),
                    ]
                    for a in order
                ],
                3,
            )
        )
    lines += seeded_markdown(board)
    lines += ["", f"## Plots (the calibrated `{spec['profiles'][0]}`)", ""]
    lines += [f"![{t}](plots/{t}.png)" for t in spec["tasks"]]
    lines += [
        "",
        "## Notes",
        "",
        "Mean, std (population) and worst case are over the evaluation plants. `e_rms meas` is the error of the "
        "measured displacement; `rel %` is e_rms in % of the task's range; `V rms` and `ΔV rms` (rms voltage change "
        "per control period) are the control effort. Agents with a failure rank after those without.",
        "",
        "What each agent knows: `trials`, the earlier attempts of the same task on the same plant it uses (as it "
        "declares); `open-loop s`, the simulated seconds of open-loop experiments it ran on a copy of the evaluation "
        "plant before each episode (trials included; measured; the ranking shows the mean over tasks, the table the "
        "range); `model`, the plant model it is built on (`none`, `paper Eq. (1)` with the paper's identified "
        "parameters, or `identified` on the plant; `+ identified` where it identifies part of the plant on top of the "
        "paper's model); `preview`, whether it reads the reference ahead of the present. `not declared`: the agent "
        "does not say (`dea_gym.agents.Knowledge`).",
    ]
    if any(trials.values()):
        lines.append(
            f"{TRIALS_MARK} uses earlier trials of the same task on the same plant (number in the `trials` column)."
        )
    if any(r["knowledge"]["simulator_family"] for r in ranking):
        lines.append(
            f"{SIMULATOR_FAMILY_MARK} identifies a model family that is the simulator's own: the evaluation plant is "
            "built from it, so the fit can recover the plant's own parameters, where on a real actuator the family "
            "would only approximate it."
        )
    return "\n".join(lines) + "\n"


COMPUTE_HEADING = "## Compute per control period"
"""The leaderboard's one machine-dependent section (the tests leave it out when they compare runs)."""


def _compute_section(board: dict[str, Any], name: dict[str, str]) -> list[str]:
    """Each agent's wall-clock ``act`` time per control period (:func:`_compute`), as measured."""
    compute = board.get("compute", {})
    rows = [
        [
            name[r["agent"]],
            compute.get(r["agent"], {}).get("act_ms_mean"),
            compute.get(r["agent"], {}).get("act_ms_max"),
        ]
        for r in board["ranking"]
    ]
    return [
        "",
        COMPUTE_HEADING,
        "",
        "The wall-clock time of each agent's `act` per control period, in ms: its mean and its worst period over "
        "every cell, on the machine that ran them (so machine-dependent, and not in `leaderboard.csv`). A "
        "controller of the rig has the period to compute its output in.",
        "",
        markdown_table(["agent", "act ms mean", "act ms worst"], rows, 3),
    ]


def _ensemble_section(board: dict[str, Any], name: dict[str, str]) -> list[str]:
    """The ranking on each profile alone, and how far the profiles agree."""
    spec, per = board["spec"], board["profiles"]
    profiles = spec["profiles"]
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
        for r in board["ranking"]
    ]
    lines.append(markdown_table(["agent", "overall", *profiles], rows, 3))
    agree = board["agreement"]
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


def to_csv(board: dict[str, Any]) -> str:
    """One row per agent and task (µm, kV, s), in ranking order, with what the agent knows."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_FIELDS)
    for r in board["ranking"]:
        for task, s in board["results"][r["agent"]].items():
            row = {"agent": r["agent"], "task": task, "rank": r["rank"]} | s | r["knowledge"]
            writer.writerow([repr(row[f]) if isinstance(row[f], float) else row[f] for f in CSV_FIELDS])
    return buf.getvalue()


def seeded_stats(spec: BenchmarkSpec, payloads: dict[tuple[str, str, str, int], dict[str, Any]]) -> dict[str, Any]:
    """For each agent registered per training seed (``<agent>@seed<k>``,
    :mod:`dea_gym.benchmark.seed_stats`): per task, the IQM of e_rms over seeds x plants with its
    95 % stratified bootstrap interval (plants as strata) and the best and worst seed; with the
    reference agent in the grid, ``vs_feedforward``: the same over seeds x (task, plant) of each
    e_rms divided by the feedforward's on that task and plant."""
    plants = [(p, i) for p in spec.profiles for i in range(spec.plants + 1)]  # every evaluation plant of every profile
    out: dict[str, Any] = {}
    for agent, names in seed_groups(spec.agents).items():
        seeds = list(names)
        e = np.array(
            [
                [[payloads[(names[s], t, *plant)]["metrics"]["e_rms"] for plant in plants] for t in spec.tasks]
                for s in seeds
            ],
            dtype=float,
        )
        entry: dict[str, Any] = {"tasks": {t: summarize(e[:, k, :], seeds) for k, t in enumerate(spec.tasks)}}
        if REFERENCE_AGENT in spec.agents:
            ref = np.array(
                [[payloads[(REFERENCE_AGENT, t, *plant)]["metrics"]["e_rms"] for plant in plants] for t in spec.tasks],
                dtype=float,
            )
            entry["vs_feedforward"] = summarize((e / ref).reshape(len(seeds), -1), seeds)
        out[agent] = entry
    return out


def seeded_markdown(board: dict[str, Any]) -> list[str]:
    """The leaderboard's section on agents trained with several seeds (empty if there is none)."""
    seeded = board.get("seeded") or {}
    if not seeded:
        return []
    tasks = board["spec"]["tasks"]

    def ci(s: dict[str, float]) -> str:
        return f"{s['iqm']:.3f} [{s['ci_low']:.3f}, {s['ci_high']:.3f}]"

    lines = ["", "## RL agents over training seeds", ""]
    lines.append(
        "Each seed's model is evaluated as its own agent (`<agent>@seed<k>` above); here they are gathered: the "
        "interquartile mean (IQM) of e_rms (µm) over seeds x evaluation plants with its 95 % stratified bootstrap "
        "interval (plants as strata; `dea_gym.benchmark.seed_stats`), and the best and worst seed by mean e_rms over "
        "tasks and plants. `vs feedforward` is the IQM of each e_rms divided by the feedforward's on the same task "
        "and plant."
    )
    lines.append("")
    rows = []
    for agent, entry in sorted(seeded.items()):
        per_task = [entry["tasks"][t] for t in tasks]
        overall = entry.get("vs_feedforward")
        rows.append(
            [
                agent,
                len(per_task[0]["seeds"]),
                *(ci(p) for p in per_task),
                ci(overall) if overall else "–",
                _seed_extreme(entry, tasks, best=True),
                _seed_extreme(entry, tasks, best=False),
            ]
        )
    lines.append(markdown_table(["agent", "seeds", *tasks, "vs feedforward", "best seed", "worst seed"], rows, 3))
    return lines


def _seed_extreme(entry: dict[str, Any], tasks: Sequence[str], best: bool) -> str:
    """The seed with the lowest (``best``) or highest mean e_rms over tasks and plants, and that mean."""
    seeds = entry["tasks"][tasks[0]]["seeds"]
    per_seed = {s: float(np.mean([entry["tasks"][t]["seed_means"][i] for t in tasks])) for i, s in enumerate(seeds)}
    seed = min(per_seed, key=per_seed.get) if best else max(per_seed, key=per_seed.get)
    return f"{seed} ({per_seed[seed]:.3f})"
