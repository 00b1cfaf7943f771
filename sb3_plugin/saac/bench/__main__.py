"""``python -m saac.bench {run,report,status,export,sweep,forest,demo,models,presets}``: the paper's protocol from the command line."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from saac import validation
from saac.bench.config import PRESETS, ProtocolConfig, from_preset, preset_list, preset_table, validate
from saac.bench.config.schema import FAMILY_NAMES, FAMILY_SETTINGS
from saac.bench.models import MODELS
from saac.bench.protocol import RunOptions, run
from saac.bench.provenance import OtherCodeWarning, OtherMachineWarning
from saac.bench.report import report
from saac.cli import add_dataclass_arguments
from saac.eval.aggregate import BOOTSTRAP_REPS

ALIASES = {"envs": ["--env"], "models": ["--model"]}


def _read_by(families: tuple[str, ...]) -> Callable[[dataclasses.Field[Any]], bool]:
    """The fields exactly ``families`` read (one argument group of ``run``'s help)."""
    return lambda f: f.metadata.get("families") == families


def _run_arguments(p: argparse.ArgumentParser, preset: str) -> None:
    p.add_argument(
        "--preset", default=preset, choices=sorted(PRESETS), help=f"starting settings; flags override them (default: {preset})"
    )
    p.add_argument("--results", default=None, help="results folder (default: results/<preset>)")
    add_dataclass_arguments(
        p.add_argument_group("protocol (stored in the results folder)"), ProtocolConfig, suppress=True, aliases=ALIASES,
        only=lambda f: "families" not in f.metadata,
    )  # fmt: skip
    for families in dict.fromkeys(FAMILY_SETTINGS.values()):  # the algorithm settings, grouped by the families that read them
        names = ", ".join(FAMILY_NAMES[f] for f in families)
        add_dataclass_arguments(
            p.add_argument_group(f"algorithm settings of the {names} models (stored with the folder's runs of those)"),
            ProtocolConfig, suppress=True, aliases=ALIASES, only=_read_by(families),
        )  # fmt: skip
    add_dataclass_arguments(p.add_argument_group("execution"), RunOptions)


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="python -m saac.bench", description=__doc__.splitlines()[0])
    sub = top.add_subparsers(dest="command", required=True)
    _run_arguments(
        sub.add_parser("run", help="train, validate and test every model x env x run; resumes and skips what is done"), "short"
    )
    rep = sub.add_parser("report", help="Tables 2-3 (Markdown, CSV) and Fig. 2-5 (PNG) from a results folder")
    rep.add_argument("results", help="results folder written by `run`")
    rep.add_argument("--out", default=None, help="output folder (default: <results>/report)")
    rep.add_argument("--plots", action=argparse.BooleanOptionalAction, default=True, help="write the figures (default: yes)")
    rep.add_argument("--baseline", default=None, help="model compared with by P(X > Y) (default: A3C-LSTM, else the first)")
    rep.add_argument("--score-bounds", default=None, type=_score_bounds,
                     help='per-env [low, high] normalisation, JSON or a .json file: \'{"env": [random, human]}\' (default: min-max, random policy / best run)')  # fmt: skip
    rep.add_argument("--models", default=None, type=lambda v: [m for m in v.split(",") if m],
                     help="report only these models of the folder, in this order (comma-separated; default: all)")  # fmt: skip
    rep.add_argument("--envs", default=None, type=lambda v: [e for e in v.split(",") if e],
                     help="report only the runs on these envs of the folder (comma-separated; default: all)")  # fmt: skip
    rep.add_argument("--reps", type=int, default=BOOTSTRAP_REPS,
                     help=f"bootstrap resamples of the rliable CIs (default: {BOOTSTRAP_REPS})")  # fmt: skip
    rep.add_argument("--bootstrap-seed", type=int, default=0, help="np.random seed of the bootstrap (default: 0)")
    rep.add_argument("--skip-unreadable", action="store_true",
                     help="report without the runs whose state.json cannot be read (named in the output and the files); default: fail naming them")  # fmt: skip
    st = sub.add_parser("status", help="how far a results folder is: runs done, training and not started, and the time left")
    st.add_argument("results", help="results folder written by `run`")
    st.add_argument(
        "--parallel",
        type=int,
        default=2,
        help="tasks at once (a run, or a group of --group runs), for the time left (default: 2)",
    )
    ex = sub.add_parser(
        "export", help="copy the finished runs' small files (no checkpoints, no TensorBoard) and the config to a folder to commit"
    )
    ex.add_argument("results", help="results folder written by `run`")
    ex.add_argument("dest", help="folder to copy into (its finished runs of the same config stay)")
    sw = sub.add_parser(
        "sweep", help="a noise sweep: one results folder per --neg-log-var, the model at each s beside the baseline"
    )
    sw.add_argument("folders", nargs="+", help="results folders, one per neg_log_var (the baseline's runs in one of them)")
    sw.add_argument("--out", required=True, help="output folder for sweep.md, sweep.csv and sweep.png")
    sw.add_argument("--model", default="SA3C", help="the stochastic-activation model swept (default: SA3C)")
    sw.add_argument("--baseline", default="A3C-LSTM", help="the deterministic model at sigma = 0 (default: A3C-LSTM)")
    sw.add_argument("--reps", type=int, default=BOOTSTRAP_REPS, help=f"bootstrap resamples (default: {BOOTSTRAP_REPS})")
    sw.add_argument("--bootstrap-seed", type=int, default=0, help="np.random seed of the bootstrap (default: 0)")
    sw.add_argument("--plots", action=argparse.BooleanOptionalAction, default=True, help="write sweep.png (default: yes)")
    fo = sub.add_parser(
        "forest", help="every study's P(variant > rival) with its CI: forest.png, .md, .csv from the committed folders"
    )
    fo.add_argument("results", nargs="?", default="docs/results", help="the folder of committed studies (default: docs/results)")
    fo.add_argument("--out", default=None, help="output folder (default: the results folder)")
    _run_arguments(
        sub.add_parser("demo", help="the short protocol with 2 runs per model (`run --preset demo`), then its report"), "demo"
    )
    sub.add_parser("models", help="list the model names")
    pre = sub.add_parser("presets", help="the presets, one line each; with names, each named preset's settings and their sources")
    pre.add_argument(
        "names", nargs="*", metavar="preset",
        help=f"presets whose every setting to show, with its source (paper text, paper code, ours), of {', '.join(sorted(PRESETS))} (default: list them all)",
    )  # fmt: skip
    return top


def _protocol(ns: argparse.Namespace) -> tuple[ProtocolConfig, RunOptions, Path]:
    names = {f.name for f in dataclasses.fields(ProtocolConfig)}
    given = {k: v for k, v in vars(ns).items() if k in names}
    cfg = from_preset(ns.preset, **given)
    opts = RunOptions(**{f.name: getattr(ns, f.name) for f in dataclasses.fields(RunOptions)})
    return cfg, opts, Path(ns.results or f"results/{ns.preset}")


def _score_bounds(text: str) -> dict[str, list[float]]:
    """A JSON object, or the path of a .json file holding one."""
    try:
        value = json.loads(Path(text).read_text() if text.endswith(".json") else text)
    except (OSError, json.JSONDecodeError) as e:
        raise argparse.ArgumentTypeError(f"--score-bounds needs a JSON object or a .json file ({e})") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"--score-bounds needs a JSON object env -> [low, high], got {value!r}")
    return value


def _report(results: Path, out: str | None = None, plots: bool = True, **aggregate: Any) -> None:
    rep = report(results, out, plots, **aggregate)
    for line in rep.unreadable:
        print(f"warning: left out of the report, its state.json cannot be read: {line}", file=sys.stderr)
    print("\nTable 2\n\n" + rep.table2)
    print("Table 3\n\n" + rep.table3)
    if rep.table4:
        print("Table 4\n\n" + rep.table4)
    if rep.exploration:
        print("Behaviour-action std\n\n" + rep.exploration)
    if rep.aggregate:
        print("Aggregate over runs and envs (rliable)\n\n" + rep.aggregate)
    print(rep.code)
    print("Written:")
    for f in rep.files:
        print(f"  {f}")


def main(argv: list[str] | None = None) -> int:
    ns = parser().parse_args(argv)
    with warnings.catch_warnings():
        shown = warnings.showwarning

        def one_line(message: Warning | str, category: type[Warning], *args: Any, **kwargs: Any) -> None:
            if issubclass(category, (OtherCodeWarning, OtherMachineWarning)):  # one line, as the errors
                print(f"warning: {message}", file=sys.stderr, flush=True)
            else:
                shown(message, category, *args, **kwargs)

        warnings.simplefilter("always", OtherCodeWarning)
        warnings.simplefilter("always", OtherMachineWarning)
        warnings.showwarning = one_line
        return _main(ns)


def _main(ns: argparse.Namespace) -> int:
    try:
        if ns.command == "models":
            for name, spec in MODELS.items():
                noise = ("stochastic activations" if spec.stochastic_activation else "noisy weights (NoisyNet)" if name.startswith("NN-")
                         else "parameter noise" if name.startswith("PN-") else "deterministic")  # fmt: skip
                print(f"{name:<10} saac.{spec.algo:<13} {noise}")
            return 0
        if ns.command == "presets":
            if not ns.names:
                rows = preset_list()
                width = max(len(name) for name, *_ in rows)
                for name, family, summary, envs in rows:
                    print(f"{name:<{width}}  {family:<4}  {summary}; envs: {', '.join(envs)}")
                print(f"\nEvery setting of one, with its source: python -m saac.bench presets {rows[0][0]}")
                return 0
            for name in ns.names:
                validation.choice("preset", name, sorted(PRESETS))
                print(f"preset {name!r}")
                for setting, value, source in preset_table(name):
                    print(f"  {setting:<20} {json.dumps(value):<34} {source}")
                print()
            return 0
        if ns.command == "status":
            from saac.bench.protocol import folder_status

            print(folder_status(ns.results, ns.parallel).text)
            return 0
        if ns.command == "export":
            from saac.bench.protocol import export_finished

            ex = export_finished(ns.results, ns.dest)
            print(
                f"{len(ex.runs)} finished run(s) copied to {ns.dest} ({len(ex.files)} files); {len(ex.left)} not finished, left out"
            )
            return 0
        if ns.command == "sweep":
            from saac.bench.sweep import sweep_report

            sweep = sweep_report(ns.folders, ns.out, ns.model, ns.baseline, reps=ns.reps, seed=ns.bootstrap_seed, plots=ns.plots)
            print(sweep.markdown)
            print("Written:\n" + "\n".join(f"  {f}" for f in sweep.files))
            return 0
        if ns.command == "forest":
            from saac.bench.forest import forest

            print(forest(ns.results, ns.out))
            return 0
        if ns.command == "report":
            agg = dict(baseline=ns.baseline, score_bounds=ns.score_bounds, reps=ns.reps, seed=ns.bootstrap_seed,
                       skip_unreadable=ns.skip_unreadable, models=ns.models, envs=ns.envs)  # fmt: skip
            _report(Path(ns.results), ns.out, ns.plots, **agg)
            return 0
        cfg, opts, results = _protocol(ns)
        validate(cfg, make_envs=False)  # the cheap checks before the summary line; run() makes the envs
        n = len(cfg.envs) * len(cfg.models) * cfg.runs
        print(f"Protocol: {', '.join(cfg.models)} on {', '.join(cfg.envs)}; {cfg.runs} run(s) each ({n} in all); "
              + "; ".join(f"{e}: {c.total_updates:,} updates of {c.n_envs} envs x {c.n_steps} steps = {c.total_frames:,} frames"
                          for e, c in ((e, cfg.for_env(e)) for e in cfg.envs))
              + f" per run; results in {results}", flush=True)  # fmt: skip
        t0 = time.monotonic()
        summaries = run(cfg, results, opts)
        worked = sum(not s.get("skipped") for s in summaries)
        print(f"{worked} run(s) worked on, {len(summaries) - worked} found done; {time.monotonic() - t0:.0f} s", flush=True)
        if ns.command == "demo":
            _report(results)
        else:
            print(f"Tables and plots: python -m saac.bench report {results}")
        return 0
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
