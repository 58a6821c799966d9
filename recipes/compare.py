"""PRO-RL against the baselines, and the paper's ablations, over seeds: runs, tables, plots.

    python recipes/compare.py                      # the methods study, 3 seeds, both tasks
    python recipes/compare.py --study ablations    # the ablation sweeps
    python recipes/compare.py --launcher joblib --override hydra.launcher.n_jobs=2 --threads 1
    python recipes/compare.py --launcher submitit_slurm --override hydra.launcher.partition=cpu
    python recipes/compare.py --collect            # tables and plots of the runs already there
    python recipes/compare.py --policies mlp history   # every method with both policy classes

The studies are configs, ``recipes/conf/studies/<study>.yaml``: their rows and tasks. Each row
of a study is one Hydra multirun of its recipe (``prorl.py``, ``baseline.py``) over the
seeds, ``-m seed=0,1,2``, through the launcher ``--launcher`` names (Hydra's basic one runs the
seeds one after the other; ``joblib`` runs them in parallel, ``submitit_slurm`` on a cluster);
``--override hydra.launcher.<key>=<value>`` sets the launcher. Every run writes its own
directory, ``<root>/runs/<task>/<row>/seed<k>`` (the studies share PRO-RL's default runs); a
run whose ``metrics.json`` exists is collected, not rerun, so an interrupted study continues
where it stopped, and ``--collect`` launches nothing. The study writes ``<study>.md`` and
``<study>.rst`` (the table), ``<study>.json`` (every run's metrics and the mean ± spread over
seeds) and its plots into ``--root``. ``--override`` adds a Hydra override to every run that has
the setting (the tests use tiny budgets).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import yaml  # noqa: E402
from prorl_recipes import config  # noqa: E402

RECIPES = Path(__file__).resolve().parent
STUDIES = {p.stem: yaml.safe_load(p.read_text()) for p in (RECIPES / "conf" / "studies").glob("*.yaml")}


@dataclass(frozen=True)
class Run:
    """One run of a study: a row's recipe for one seed (one job of the row's multirun)."""

    row: str
    task: str
    script: str
    overrides: tuple[str, ...] = ()
    seed: int = 0
    group: str = ""  # the sweep a row belongs to (ablations)
    label: str = ""  # the row's name in its table, if not ``row``
    real_frames: bool = False  # its eval history counts real-simulator transitions (baselines)


@dataclass
class Row:
    name: str
    task: str
    group: str
    runs: list[dict] = field(default_factory=list)


METHODS = tuple(r["name"] for r in STUDIES["methods"]["rows"])
POLICIES = config.POLICIES


def _methods(task: str) -> list[tuple[str, str, tuple[str, ...], bool]]:
    """The methods study's rows on ``task``: (name, script, overrides, counts real frames)."""
    return [(r["name"], f"{r['recipe']}.py", (f"task={task}", *r.get("overrides", [])), r.get("real_frames", False))
            for r in STUDIES["methods"]["rows"]]


def default_policy(task: str) -> str:
    """The policy class the task's PPO recipes train by default (``conf/tasks/ppo/<task>.yaml``,
    else the schema's)."""
    path = RECIPES / "conf" / "tasks" / "ppo" / f"{task}.yaml"
    own = yaml.safe_load(path.read_text()) if path.is_file() else {}
    return own.get("policy", {}).get("kind", config.PolicyConfig.kind)


def _with_policy(name: str, policy: str) -> str:
    """A method's row name with its policy class (the memoryless MLP keeps the plain name)."""
    return name if policy == "mlp" else f"{name} ({policy})"


def _references(task: str) -> list[tuple[str, tuple[str, ...]]]:
    """The classical controllers the task supports (``torchrl_prorl.controllers``), nominal and
    oracle: a swing-up where the task defines an energy pump, else an LQR where it defines a
    state estimate and LQR costs, else none."""
    from torchrl_prorl.tasks import make_task

    spec = make_task(task)
    if spec.provides("pump_control"):
        name, controller = "swing-up + LQR", "swing_up"
    elif spec.provides("estimate_state") and spec.lqr_state_costs is not None:
        name, controller = "LQR", "lqr"
    else:
        return []
    return [(f"{name} (nominal)", (f"controller={controller}",)),
            (f"{name} (oracle)", (f"controller={controller}", "oracle=true"))]


def methods_study(tasks, seeds, methods, policies=("mlp",)) -> list[Run]:
    runs = []
    for task in tasks:
        for name, script, overrides, real in _methods(task):
            if name not in methods:
                continue
            for policy in policies:
                row, kind = _with_policy(name, policy), (f"policy={policy}",)
                runs += [Run(row, task, script, overrides + kind, s, real_frames=real) for s in seeds]
        if "references" in methods:
            for name, overrides in _references(task):
                runs.append(Run(name, task, "reference.py", (f"task={task}", *overrides), 0))
    return runs


# (group, row, task, overrides of the PRO-RL recipe, run with the task's default policy class);
# every group includes its default row
#: (group, row, task, overrides of the PRO-RL recipe; none: the task's default run)
ABLATIONS = [(r["group"], r["row"], r["task"], tuple(r["overrides"])) for r in STUDIES["ablations"]["rows"]]

def ablations_study(tasks, seeds, groups=None) -> list[Run]:
    runs = []
    for group, row, task, overrides in ABLATIONS:
        if task in tasks and (groups is None or group in groups):
            # a default row is the methods study's PRO-RL run with the task's default policy
            # class, shared by every group that holds it
            if not overrides:
                policy = default_policy(task)
                name, overrides = _with_policy("PRO-RL", policy), (f"policy={policy}",)
            else:
                name = f"{group}: {row}"
            runs += [
                Run(name, task, "prorl.py", (f"task={task}", *overrides), s, group=group, label=row)
                for s in seeds
            ]
    return runs


def _slug(text: str) -> str:
    return "".join(c if (c.isascii() and c.isalnum()) or c in "-_." else "_" for c in text)  # Hydra-safe


# the settings of the PRO-RL recipe that the other recipes lack: an --override of one is not theirs
PRORL_ONLY = (
    "data.", "surrogate.", "reliability.", "env.num_realizations", "env.hold_realizations",
    "env.realization_spread", "env.simulator",
)


def _applies(run: Run, override: str) -> bool:
    if override.startswith("hydra") or run.script == "prorl.py":
        return True
    if run.script.endswith("reference.py"):
        return override.startswith("evaluation.")
    return not override.startswith(PRORL_ONLY)


def row_dir(root: Path, run: Run) -> Path:
    """The sweep directory of ``run``'s row; each seed's run is its ``seed<k>`` subdirectory."""
    return root / "runs" / run.task / _slug(run.row)


def launch(runs: list[Run], root: Path, threads: int, extra: list[str], launcher: str) -> str:
    """Runs the seeds of one row whose ``metrics.json`` is missing as one Hydra multirun;
    returns the end of its error output if it failed, else ``""``."""
    first, directory = runs[0], row_dir(root, runs[0])
    seeds = [r.seed for r in runs if not (directory / f"seed{r.seed}" / "metrics.json").is_file()]
    if not seeds:
        return ""
    directory.mkdir(parents=True, exist_ok=True)
    command = [
        sys.executable, str(RECIPES / first.script), "-m", f"seed={','.join(map(str, seeds))}",
        f"hydra.sweep.dir={directory}", "hydra.sweep.subdir=seed${seed}", f"threads={threads}",
        "overwrite=true", *([] if launcher == "basic" else [f"hydra/launcher={launcher}"]),
        *first.overrides, *(o for o in extra if _applies(first, o)),
    ]
    env = {**os.environ, "PYTHONWARNINGS": "ignore", "OMP_NUM_THREADS": str(threads)}
    proc = subprocess.run(command, capture_output=True, text=True, env=env)
    (directory / "multirun.log").write_text(proc.stdout + proc.stderr)
    return proc.stderr[-2000:] if proc.returncode != 0 else ""


def collect(run: Run, root: Path) -> dict | None:
    """The metrics and evaluation history of a finished run, or None if it has no metrics."""
    directory = row_dir(root, run) / f"seed{run.seed}"
    if not (directory / "metrics.json").is_file():
        return None
    history_path = directory / "eval_history.json"
    history = json.loads(history_path.read_text()) if history_path.is_file() else []
    return {"metrics": json.loads((directory / "metrics.json").read_text()), "history": history,
            "real_frames": run.real_frames}


# -- the table ------------------------------------------------------------------------------

COLUMNS = [  # (header, metric key, decimals)
    ("real-sim transitions (training)", "transitions/training", 0),
    ("wall time, s", "time/total_s", 0),
    ("success, static", "static_{n}/success_rate", 3),
    ("return mean", "static_{n}/return_mean", 1),
    ("return p5", "static_{n}/return_p5", 1),
    ("map cells passing", "map/fraction_passing", 3),
    ("success, drift", "drift_{n}/success_rate", 3),
    ("success, abrupt", "abrupt_{n}/success_rate", 3),
    ("certificate lower bound", "certificate/reliability_lower", 3),
    ("grid success, worst point", "grid/worst_success", 3),
    ("grid success, average", "grid/average_success", 3),
    ("grid return, worst point", "grid/worst_return", 1),
    ("grid return, average", "grid/average_return", 1),
    ("grid points", "grid/points", 0),
]


# the drift curve (evaluation.drift_curve, evaluation.curve_episodes a point: 200 by default):
# success and return p5 against the drift rate, and at abrupt changes early and late
DRIFT_COLUMNS = [
    ("success, static", "static_{n}/success_rate", 3),
    *[(f"success, drift {s:g}σ", f"drift_std_{s:g}/success_rate", 3) for s in config.DRIFT_STDS],
    ("success, abrupt early", "abrupt_at_{early}/success_rate", 3),
    ("success, abrupt late", "abrupt_at_{late}/success_rate", 3),
    *[(f"return p5, drift {s:g}σ", f"drift_std_{s:g}/return_p5", 1) for s in config.DRIFT_STDS],
    ("return p5, abrupt early", "abrupt_at_{early}/return_p5", 1),
    ("return p5, abrupt late", "abrupt_at_{late}/return_p5", 1),
]
#: The column sets ``--columns`` picks from.
COLUMN_SETS = {"main": COLUMNS, "drift": DRIFT_COLUMNS}


def _value(metrics: dict, key: str) -> float:
    """A metric; ``{n}`` in ``key`` is the run's final episode count (1,000 by default),
    ``{early}`` and ``{late}`` the first and last step of its drift curve's abrupt changes."""
    changes = sorted(int(k[len("abrupt_at_"):-len("/episodes")]) for k in metrics
                     if k.startswith("abrupt_at_") and k.endswith("/episodes")) or [-1]
    key = key.format(n=int(metrics.get("certificate/episodes", 0)), early=changes[0], late=changes[-1])
    if key == "map/fraction_passing":  # the mean over the task's maps
        maps = [v for k, v in metrics.items() if k.startswith("map_") and k.endswith("/fraction_passing")]
        return sum(maps) / len(maps) if maps else math.nan
    return float(metrics.get(key, math.nan))


def _mean_std(values: list[float]) -> tuple[float, float]:
    values = [v for v in values if not math.isnan(v)] or [math.nan]
    return statistics.fmean(values), statistics.stdev(values) if len(values) > 1 else 0.0


def _cell(values: list[float], decimals: int) -> str:
    values = [v for v in values if not math.isnan(v)]
    if not values:
        return "—"
    mean = statistics.fmean(values)
    if len(values) == 1:
        return f"{mean:,.{decimals}f}"
    return f"{mean:,.{decimals}f} ± {statistics.stdev(values):,.{decimals}f}"


def summarize_rows(rows: list[Row], columns=COLUMNS) -> list[dict]:
    out = []
    for row in rows:
        entry = {"row": row.name, "task": row.task, "group": row.group, "seeds": len(row.runs)}
        for _, key, _ in columns:
            values = [_value(r["metrics"], key) for r in row.runs]
            finite = [v for v in values if not math.isnan(v)]
            entry[key] = {
                "mean": statistics.fmean(finite) if finite else None,
                "std": statistics.stdev(finite) if len(finite) > 1 else 0.0 if finite else None,
                "values": values,
            }
        out.append(entry)
    return out


NOTE = ("Mean ± standard deviation over seeds; success and returns over evaluation.final_episodes "
        "static realizations of Φ on the exact simulator (1,000; 100 on the MuJoCo locomotion tasks). "
        "Real-simulator transitions count training only (validation spends "
        "the same for every method of a task). The grid columns are RRLS's and M2TD3's protocol: each "
        "point of a grid spanning Φ's physics parameters (10 values a parameter, fewer where 10^d "
        "exceeds evaluation.grid_points, 100 by default; a Gaussian's axis spans ±2σ) scored by its "
        "mean over evaluation.grid_episodes episodes (30; 1 on the locomotion tasks); the worst "
        "point and the average over points.")


def _table(rows: list[Row], columns=COLUMNS) -> dict[str, list[list[str]]]:
    """Per task, the table's lines of cells, header first."""
    tables: dict[str, list[list[str]]] = {}
    for row in rows:
        lines = tables.setdefault(row.task, [["method", "seeds"] + [c[0] for c in columns]])
        label = f"{row.group}: {row.name}" if row.group else row.name
        cells = [_cell([_value(r["metrics"], key) for r in row.runs], d) for _, key, d in columns]
        lines.append([label, str(len(row.runs))] + cells)
    return tables


def markdown(rows: list[Row], title: str, columns=COLUMNS) -> str:
    out = [f"## {title}", ""]
    for task, lines in _table(rows, columns).items():
        out += [f"### {task}", "", "| " + " | ".join(lines[0]) + " |", "|" + "---|" * len(lines[0])]
        out += ["| " + " | ".join(cells) + " |" for cells in lines[1:]]
        out.append("")
    return "\n".join(out + [NOTE]) + "\n"


def restructuredtext(rows: list[Row], title: str, columns=COLUMNS) -> str:
    """The same tables as ``list-table`` directives, for the Sphinx docs."""
    out = [title, "=" * len(title), ""]
    for task, lines in _table(rows, columns).items():
        out += [f".. list-table:: {task}", "   :header-rows: 1", ""]
        for cells in lines:
            cells = [c.replace("-", "\N{MINUS SIGN}") if c.startswith("-") else c for c in cells]  # not a bullet
            out += [f"   * - {cells[0]}"] + [f"     - {c}" for c in cells[1:]]
        out.append("")
    return "\n".join(out + [NOTE]) + "\n"


# -- the plots ------------------------------------------------------------------------------


def _data_curve(task: str, root: Path, seeds) -> list[tuple[int, float, float]]:
    """PRO-RL's success against its real-simulator transitions N: (N, mean, std) of each row of
    the ablations' ``data`` sweep (its default row included) that has finished runs."""
    points = {}
    for run in ablations_study([task], seeds, ["data"]):
        result = collect(run, root)
        if result is not None:
            n = int(result["metrics"]["transitions/training"])
            points.setdefault(n, []).append(_value(result["metrics"], "static_{n}/success_rate"))
    return [(n, *_mean_std(v)) for n, v in sorted(points.items())]


def plot_methods(rows: list[Row], root: Path, seeds=(0, 1, 2)) -> list[Path]:
    """Per task: success under Φ for every row, and success against the real-simulator
    transitions used for training (the baselines' periodic evaluations over their frames,
    PRO-RL's final success at its N, and its curve over N where the data sweep has run)."""
    paths = []
    for task in sorted({r.task for r in rows}):
        task_rows = [r for r in rows if r.task == task]
        key = "static_{n}/success_rate"
        fig, (ax_bar, ax_curve) = plt.subplots(1, 2, figsize=(12, 4.2))
        names = [r.name for r in task_rows]
        for i, (metric, label, color) in enumerate(
            ((key, "success, static", "tab:blue"), ("drift_{n}/success_rate", "drift", "tab:orange"),
             ("abrupt_{n}/success_rate", "abrupt", "tab:green"))
        ):
            values = [[_value(run["metrics"], metric) for run in r.runs] for r in task_rows]
            means, spread = zip(*(_mean_std(v) for v in values))
            ax_bar.bar([j + 0.27 * (i - 1) for j in range(len(names))], means, 0.27, yerr=spread,
                       label=label, color=color, capsize=2)
        ax_bar.set_xticks(range(len(names)), names, rotation=25, ha="right", fontsize=8)
        ax_bar.set_ylabel("success rate (static realizations)")
        ax_bar.set_ylim(0, 1.05)
        ax_bar.legend(fontsize=8)
        ax_bar.set_title(f"{task}: success under Φ")
        for r in task_rows:
            real = r.runs[0]["real_frames"]
            if not r.runs[0]["history"] and r.runs[0]["metrics"].get("transitions/training", 0) == 0:
                level = _mean_std([_value(run["metrics"], key) for run in r.runs])[0]
                ax_curve.axhline(level, ls=":", lw=1, color="gray")
                ax_curve.annotate(r.name, (0.01, level), xycoords=("axes fraction", "data"), fontsize=7,
                                  color="gray", va="bottom")
                continue
            if real:
                for k, run in enumerate(r.runs):
                    xs = [h["frames"] for h in run["history"]]
                    ys = [h["success_rate"] for h in run["history"]]
                    ax_curve.plot(xs, ys, lw=1, alpha=0.8, label=r.name if k == 0 else None,
                                  color=f"C{task_rows.index(r)}")
            else:  # PRO-RL spends its transitions up front: its final success (1,000 episodes) at N
                xs = [run["metrics"]["transitions/training"] for run in r.runs]
                ys = [_value(run["metrics"], key) for run in r.runs]
                ax_curve.scatter(xs, ys, marker="*", s=90, zorder=3, label=r.name, color=f"C{task_rows.index(r)}")
        curve = _data_curve(task, root, seeds)
        if len(curve) > 1:
            n, mean, std = zip(*curve)
            label = f"{_with_policy('PRO-RL', default_policy(task))}, N swept (ablations)"
            ax_curve.errorbar(n, mean, yerr=std, marker="o", ms=4, lw=1.5, capsize=2, color="black", label=label)
        ax_curve.set_xscale("log")
        ax_curve.set_xlabel("real-simulator transitions used for training")
        ax_curve.set_ylabel("success (exact env under Φ)")
        ax_curve.set_ylim(0, 1.05)
        ax_curve.set_title(f"{task}: data efficiency")
        ax_curve.legend(fontsize=7, loc="lower left")
        fig.tight_layout()
        path = root / f"methods_{task}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def plot_ablations(rows: list[Row], root: Path) -> list[Path]:
    groups = [(g, t) for g, _, t, _ in ABLATIONS]
    groups = [g for i, g in enumerate(groups) if g not in groups[:i] and any((r.group, r.task) == g for r in rows)]
    if not groups:
        return []
    columns = min(4, len(groups))
    rows_of_plots = math.ceil(len(groups) / columns)
    fig, axes = plt.subplots(rows_of_plots, columns, figsize=(3.4 * columns, 3.6 * rows_of_plots), squeeze=False)
    for ax in axes.flat[len(groups):]:
        ax.axis("off")
    for ax, (group, task) in zip(axes.flat, groups):
        members = [r for r in rows if r.group == group and r.task == task]
        metric = "static_{n}/success_rate"
        values = [[_value(run["metrics"], metric) for run in r.runs] for r in members]
        means, spread = zip(*(_mean_std(v) for v in values))
        ax.bar(range(len(members)), means, yerr=spread, capsize=2)
        labels = [r.name.split(": ", 1)[-1] for r in members]
        ax.set_xticks(range(len(members)), labels, rotation=30, ha="right", fontsize=7)
        ax.set_ylim(0, 1.05)
        ax.set_title(f"{group} ({task})", fontsize=9)
    for ax in axes[:, 0]:
        ax.set_ylabel("success, static")
    fig.tight_layout()
    path = root / "ablations.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


# -- the driver -----------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--study", choices=("methods", "ablations"), default="methods")
    parser.add_argument("--tasks", nargs="+", choices=config.TASKS, help="default: the study's own")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--methods", nargs="+", default=[*METHODS, "references"])
    parser.add_argument("--groups", nargs="+", help="only these ablation groups (ablations study)")
    parser.add_argument("--policies", nargs="+", default=["mlp"], choices=POLICIES,
                        help="the policy classes every method is trained with (methods study)")
    parser.add_argument("--root", type=Path, default=Path("outputs/compare"))
    parser.add_argument("--launcher", default="basic",
                        help="Hydra's launcher of each row's seeds: basic, joblib, submitit_local, submitit_slurm, ...")
    parser.add_argument("--collect", action="store_true", help="launch nothing: tabulate the runs under --root")
    parser.add_argument("--threads", type=int, default=2, help="torch threads of each run")
    parser.add_argument("--override", action="append", default=[], help="a Hydra override for every run")
    parser.add_argument("--columns", choices=sorted(COLUMN_SETS), default="main",
                        help="the table's columns: main, or drift (success and return p5 against the "
                             "drift rate, written to <study>_drift.md/.rst/.json)")
    args = parser.parse_args(argv)
    if args.threads < 1:
        parser.error("--threads must be >= 1")
    known = {*METHODS, "references"}
    if unknown := set(args.methods) - known:
        parser.error(f"unknown methods {sorted(unknown)}; choose from {sorted(known)}")
    root = args.root
    args.tasks = args.tasks or STUDIES[args.study]["tasks"]
    if args.study == "methods":
        runs = methods_study(args.tasks, args.seeds, args.methods, args.policies)
    else:
        groups = {g for g, *_ in ABLATIONS}
        if args.groups and (unknown := set(args.groups) - groups):
            parser.error(f"unknown ablation groups {sorted(unknown)}; choose from {sorted(groups)}")
        runs = ablations_study(args.tasks, args.seeds, args.groups)
    jobs: dict[tuple, dict[int, Run]] = {}  # each row's seeds; a run shared by several rows runs once
    for run in runs:
        jobs.setdefault((run.row, run.task), {}).setdefault(run.seed, run)
    t0 = time.perf_counter()
    failures = []
    for (row, task), seeds in jobs.items():
        if not args.collect:
            error = launch(list(seeds.values()), root, args.threads, args.override, args.launcher)
            print(f"[{time.perf_counter() - t0:7.0f} s] {task} {row} seeds {sorted(seeds)}: "
                  f"{'failed' if error else 'done'}", flush=True)
            if error:
                failures.append(f"{task} {row}:\n{error}")
    results: dict[tuple, dict] = {}
    for (row, task), seeds in jobs.items():
        for seed, run in seeds.items():
            result = collect(run, root)
            if result is None:
                failures.append(f"{task} {row} seed {seed}: no metrics.json in {row_dir(root, run) / f'seed{seed}'}")
            else:
                results[(row, task, seed)] = result
    rows: dict[tuple, Row] = {}
    for run in runs:
        label = run.label or run.row
        row = rows.setdefault((run.group, label, run.task), Row(label, run.task, run.group))
        if (run.row, run.task, run.seed) in results:
            row.runs.append(results[(run.row, run.task, run.seed)])
    rows_list = [r for r in rows.values() if r.runs]
    root.mkdir(parents=True, exist_ok=True)
    title = "PRO-RL against the baselines" if args.study == "methods" else "Ablations of PRO-RL"
    columns, stem = COLUMN_SETS[args.columns], args.study if args.columns == "main" else f"{args.study}_{args.columns}"
    table = markdown(rows_list, title, columns)
    (root / f"{stem}.md").write_text(table)
    (root / f"{stem}.rst").write_text(restructuredtext(rows_list, title, columns))
    from torchrl_prorl._io import write_json  # here only: the study itself imports no torch

    write_json(  # a metric a run lacks is null, never NaN
        {"rows": summarize_rows(rows_list, columns),
         "runs": [{"row": k[0], "task": k[1], "seed": k[2], "metrics": v["metrics"], "eval_history": v["history"]}
                  for k, v in results.items()]},
        root / f"{stem}.json", indent=1)
    plots = plot_methods(rows_list, root, args.seeds) if args.study == "methods" else plot_ablations(rows_list, root)
    print(table)
    print("wrote", *(root / f"{stem}.{ext}" for ext in ("md", "rst", "json")), *plots)
    for failure in failures:
        print("FAILED", failure, file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
