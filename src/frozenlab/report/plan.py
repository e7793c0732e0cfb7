"""Planning the report's figures (:func:`plan_figures`, :func:`sensitivity_figures`): what each
figure shows, where its file goes and the drawing job that makes it, handed to ``submit`` as
soon as the runs it needs are read, so the drawing starts while the reading goes on."""

from __future__ import annotations

from concurrent.futures import Future
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..planning import value_iteration
from ..rollout import policy_path
from .columns import file_stem, ordered
from .reference import ALGORITHMS, ENVIRONMENTS, LAKES
from .runs import FIG11_COLUMNS, RUN_COLUMNS, RunReader, representative, study_gamma
from .sensitivity import SECTION as SENSITIVITY_SECTION
from .sensitivity import plan as sensitivity_plan
from .source import ResultsSource
from .style import algorithm_label

__all__ = ["PlannedFigure", "COST", "FIG11_PER_JOB", "plan_figures", "sensitivity_figures"]


@dataclass
class PlannedFigure:
    """A figure of the report: where it goes, and the job (with its place in the job's output)
    that draws it."""

    section: str
    title: str
    path: str  # relative to the report directory, with forward slashes
    mime: str = "image/png"
    caption: str = ""
    job: Future | None = None
    index: int = 0


#: A rough guess at each job's drawing time (seconds on one core, for the built-in study),
#: used only to start the long ones first.
COST = {"figure11": 0.12, "curves": 0.2, "values": 0.04, "paths": 0.05, "episodes": 0.1,
        "gif": 0.01, "sensitivity": 0.2, "heatmap": 0.13}


def sensitivity_figures(results: pd.DataFrame, submit) -> list[PlannedFigure]:
    """The sensitivity figures and heatmaps of a grid study, handed to the workers."""
    figures = []
    for job in sensitivity_plan(results):
        fig = PlannedFigure(SENSITIVITY_SECTION, job.title, f"figures/{job.file}",
                            caption=job.caption)
        fig.job = submit(job.kind, job.args)
        figures.append(fig)
    return figures


#: Figure 11s drawn by one job: the first costs about twice the others (it makes the axes and
#: ticks), and a study with many cells still spreads them over the workers.
FIG11_PER_JOB = 9


def plan_figures(results: pd.DataFrame, source: ResultsSource, dir, submit,
             recompute_workers: int = 1):
    """Read what every figure shows and hand the drawing jobs to ``submit(kind, args)``.
    Returns the figures in the report's order, every run's final greedy path, the lakes and an
    optimal path per lake (for the claims).

    The runs' arrays are read in three passes over the store's files (where the source can:
    ``load_arrays``), each followed by the jobs it allows, so the workers draw from the start
    while this process reads: the Q tables (small) for the paths, value functions and GIFs;
    then what the Figure 11s need, the longest jobs, which show only each cell's
    representative run (trained again on ``recompute_workers`` processes where the store
    keeps only binned curves, see :meth:`RunReader.recompute`); then what the learning curves
    need. Within a pass the lake with the longest runs goes first, and its longest jobs."""
    runs = RunReader(source, dir, results)
    grouped = results.groupby(["lake", "environment", "algorithm"], sort=False)
    cells = {key: rows for key, rows in grouped}
    positions = grouped.indices  # each cell's rows, as positions in results
    representatives = {key: representative(rows) for key, rows in cells.items()}
    algorithms = ordered(results["algorithm"], ALGORITHMS)
    lakes = ordered(results["lake"], LAKES)
    episodes = (pd.to_numeric(results["episodes"], errors="coerce").fillna(0)
                if "episodes" in results.columns else pd.Series(0, index=results.index))
    work = episodes.groupby(results["lake"].astype(str)).sum()
    by_work = sorted(lakes, key=lambda lk: -float(work.get(lk, 0)))
    envs_of = {lake: ordered(results.loc[results["lake"] == lake, "environment"], ENVIRONMENTS)
               for lake in lakes}
    records = results.to_dict("records")
    paths: dict[str, list[int]] = {}
    lake_maps, optimal_paths = {}, {}
    shown: dict[tuple, PlannedFigure] = {}  # (kind, lake, env[, algorithm]) -> figure

    def cell_algorithms(lake, env) -> list:
        return [a for a in algorithms if (lake, env, a) in cells]

    def where(lake, env, algorithm) -> str:
        return f"{algorithm_label(algorithm)}, {lake} lake, {env} environment"

    def hand_out(jobs: list[tuple[float, str, dict, list[PlannedFigure]]]) -> None:
        for _cost, kind, args, drawn in sorted(jobs, key=lambda job: -job[0]):
            handle = submit(kind, args)
            for fig in drawn:
                fig.job = handle

    def add(jobs, key, section, name, kind, args, title, caption="") -> None:
        fig = shown[key] = PlannedFigure(section, title, f"figures/{name}", caption=caption)
        jobs.append((COST[kind], kind, args, [fig]))

    # 1. the Q tables: every run's final greedy path (the path claims read them), the paths,
    # value functions and GIFs
    runs.prefetch(results["run_id"], ("q",))
    for lake in by_work:
        jobs: list[tuple[float, str, dict, list[PlannedFigure]]] = []
        for env in envs_of[lake]:
            algs = cell_algorithms(lake, env)
            model = runs.model(cells[lake, env, algs[0]].iloc[0])
            lake_map = model.lake
            lake_maps.setdefault(lake, lake_map)
            gamma = study_gamma(results[(results["lake"] == lake)
                                        & (results["environment"] == env)])
            solution = value_iteration(model, gamma)
            optimal_path = policy_path(model, solution.policy)
            optimal_paths.setdefault(lake, optimal_path)
            path_panels, value_panels = {}, {"optimal V* (value iteration)":
                                             (solution.v, solution.policy)}
            for algorithm in algs:
                for i in positions[lake, env, algorithm]:
                    row = records[i]
                    paths[row["run_id"]] = policy_path(runs.model(row), runs.policy(row))
                rep = representatives[lake, env, algorithm]
                seed = int(rep["seed"])
                label = algorithm_label(algorithm)
                rep_model = runs.model(rep)
                q = runs.q(rep)
                learned_v = rep_model.offered_q(q).max(axis=1)
                learned_v[rep_model.terminal] = 0.0
                value_panels[f"{label}, seed {seed}: max_a Q"] = (learned_v, runs.policy(rep))
                path_panels[f"{label} (seed {seed})"] = paths[rep["run_id"]]
                # the GIF of the final policy
                size = 48 if max(lake_map.shape) <= 8 else 32
                gif = shown["gif", lake, env, algorithm] = PlannedFigure(
                    "GIFs of the final policies", f"{where(lake, env, algorithm)}, seed {seed}",
                    f"gifs/{file_stem(algorithm, lake, env)}.gif", mime="image/gif")
                jobs.append((COST["gif"], "gif", {"lake": lake_map,
                                                   "states": paths[rep["run_id"]],
                                                   "cell": size}, [gif]))
            path_panels["optimal (value iteration)"] = optimal_path
            add(jobs, ("paths", lake, env), "Paths of the final greedy policies",
                f"paths_{file_stem(lake, env)}.png", "paths",
                {"lake": lake_map, "paths": path_panels,
                 "title": f"Final greedy paths, {lake} lake, {env} environment (median seed of "
                          "each method)"},
                f"Paths, {lake} lake, {env} environment")
            add(jobs, ("values", lake, env), "Value functions",
                f"values_{file_stem(lake, env)}.png", "values",
                {"lake": lake_map, "panels": value_panels,
                 "title": f"State values and greedy actions, {lake} lake, {env} environment "
                          f"(γ = {gamma:g})"},
                f"Values, {lake} lake, {env} environment",
                "optimal arrows break ties to the lowest action (left, down, right, up)")
        hand_out(jobs)

    # 2. Figure 11 of each cell's representative seed (every run's outcomes, which the curves
    # need too, come in the same pass): a job draws up to FIG11_PER_JOB of a lake's, in turn on
    # one figure
    runs.prefetch(results["run_id"], FIG11_COLUMNS[:1],
                  extra={rep["run_id"]: FIG11_COLUMNS[1:] for rep in representatives.values()})
    runs.recompute([representatives[lake, env, algorithm] for lake in by_work
                    for env in envs_of[lake] for algorithm in cell_algorithms(lake, env)],
                   recompute_workers)
    try:
        for lake in by_work:
            batch = []
            for env in envs_of[lake]:
                for algorithm in cell_algorithms(lake, env):
                    rep = representatives[lake, env, algorithm]
                    seed = int(rep["seed"])
                    text = where(lake, env, algorithm)
                    fig = shown["fig11", lake, env, algorithm] = PlannedFigure(
                        "Figure 11 (one run per cell)", f"{text}, seed {seed}",
                        f"figures/fig11_{file_stem(algorithm, lake, env)}.png")
                    batch.append((fig, {"trace": runs.figure11_trace(rep),
                                        "title": f"{text}: seed {seed} (median ratio of reaching "
                                                 f"of {len(cells[lake, env, algorithm])} seeds)"}))
            for start in range(0, len(batch), FIG11_PER_JOB):
                chunk = batch[start:start + FIG11_PER_JOB]
                handle = submit("figure11", {"runs": [run for _fig, run in chunk]})
                for i, (fig, _run) in enumerate(chunk):
                    fig.job, fig.index = handle, i
    finally:
        runs.close()  # after an error: stop the recomputation

    # 3. every seed's learning curves, and the distributions of episodes to a correct policy
    runs.prefetch(results["run_id"], [c for c in RUN_COLUMNS if c not in FIG11_COLUMNS
                                      and c != "q"])
    for lake in by_work:
        jobs = []
        for env in envs_of[lake]:
            curves = {}
            for algorithm in cell_algorithms(lake, env):
                reached, correct = [], []
                for i in positions[lake, env, algorithm]:
                    r, c = runs.curves(records[i])
                    reached.append(r)
                    correct.append(c)
                n = min(len(r) for r in reached)
                curves[algorithm] = {"reached": np.array([r[:n] for r in reached]),
                                     "correct": np.array([c[:n] for c in correct])}
            shortest = min(len(c["reached"][0]) for c in curves.values())
            window = max(10, shortest // 50)
            add(jobs, ("curves", lake, env), "Learning curves",
                f"curves_{file_stem(lake, env)}.png", "curves",
                {"curves": curves, "title": f"{lake} lake, {env} environment",
                 "window": window},
                f"Learning curves, {lake} lake, {env} environment")
        groups = []
        for algorithm in algorithms:
            for env in envs_of[lake]:
                rows = cells.get((lake, env, algorithm))
                if rows is None or rows.empty:
                    continue
                values = pd.to_numeric(rows["episodes_to_correct"], errors="coerce")
                groups.append((algorithm, env, values.to_numpy(dtype=float), len(rows)))
        add(jobs, ("episodes", lake), "Episodes to a correct policy",
            f"episodes_to_correct_{file_stem(lake)}.png", "episodes",
            {"groups": groups, "title": f"Episodes to a correct policy, {lake} lake"},
            f"Episodes to a correct policy, {lake} lake")
        hand_out(jobs)

    # the report's order: per lake and environment Figure 11 of each algorithm, the paths, the
    # curves and the values; per lake the distributions; then every GIF
    ordered_figures = []
    for lake in lakes:
        for env in envs_of[lake]:
            ordered_figures += [shown["fig11", lake, env, a] for a in cell_algorithms(lake, env)]
            ordered_figures += [shown[kind, lake, env] for kind in ("paths", "curves", "values")]
        ordered_figures.append(shown["episodes", lake])
    ordered_figures += [shown["gif", lake, env, a] for lake in lakes for env in envs_of[lake]
                        for a in cell_algorithms(lake, env)]
    return ordered_figures, paths, lake_maps, optimal_paths
