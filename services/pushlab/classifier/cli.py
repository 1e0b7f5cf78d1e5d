"""``pushlab dataset generate|export-csv``, ``pushlab train`` and ``pushlab serve classifier``."""

from __future__ import annotations

import argparse
import json
import sys

from pushlab.analysis.options import RANKINGS, TASKS
from pushlab.config import every_core
from pushlab.vocabulary import SensorProfile


def register(sub: argparse._SubParsersAction, serve_sub: argparse._SubParsersAction) -> None:
    _register_dataset(sub)
    _register_training(sub)
    _register_serve(serve_sub)


def _register_dataset(sub: argparse._SubParsersAction) -> None:
    ds = sub.add_parser("dataset", help="generate episode datasets (Parquet) and export CSV")
    ds_sub = ds.add_subparsers(dest="dataset_command", metavar="ACTION", required=True)
    g = ds_sub.add_parser("generate", help="run episodes in parallel into Parquet rows (resumes)")
    g.add_argument("--kind", choices=("gait", "push"), required=True)
    g.add_argument("--out", required=True, help="dataset folder")
    g.add_argument("--trials", type=int, default=100)
    g.add_argument("--seed", type=int, default=0, help="draws every condition of every trial")
    g.add_argument("--workers", type=int, default=every_core(),
                   help=f"local processes (default: every core, {every_core()} here)")
    g.add_argument("--dask-scheduler", metavar="tcp://HOST:PORT", help="run on a dask.distributed cluster")
    g.add_argument("--sensors", choices=[str(s) for s in SensorProfile], default=SensorProfile.REALISTIC.value,
                   help="sensor profile of every episode: realistic (default) or ideal")
    g.add_argument("--protocol", choices=("paper", "contiguous"), default="paper",
                   help="paper: the four ball presets (default); contiguous: ball speeds over the whole span in "
                   "four abutting bins, pushes anywhere in the gait cycle within +-45 deg (gait: varied speeds)")
    g.add_argument("--no-progress", action="store_true")
    g.add_argument("--json", action="store_true", help="print the manifest as one JSON object")
    g.set_defaults(func=_generate)
    e = ds_sub.add_parser("export-csv", help="write the paper's CSV layout (one line per tick)")
    e.add_argument("--dataset", required=True)
    e.add_argument("--out", required=True, help="CSV file")
    e.add_argument("--json", action="store_true")
    e.set_defaults(func=_export)


def _register_training(sub: argparse._SubParsersAction) -> None:
    t = sub.add_parser("train", help="train and evaluate a K-means classifier")
    t.add_argument("--task", choices=TASKS, required=True)
    t.add_argument("--dataset", required=True)
    t.add_argument("--test-dataset", help="held-out dataset (other seeds); default: split by seed")
    t.add_argument("--models", default="models", help="model store folder")
    t.add_argument("--ranking", choices=RANKINGS, default=RANKINGS[0])
    t.add_argument("--features", default=None, metavar="NAME[,NAME...]",
                   help="use exactly these features, no selection (e.g. impact_dv: what the controller "
                        "senses in the loop)")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--no-record", action="store_true", help="skip the Rerun figures")
    t.add_argument("--learning-curve", metavar="PNG", help="also write the learning curve here (it is always "
                   "saved beside the model)")
    t.add_argument("--no-promote", action="store_true",
                   help="keep the task's current default (by default the new model is promoted to it)")
    t.add_argument("--json", action="store_true")
    t.set_defaults(func=_train)

    pr = sub.add_parser("promote", help="make a model of the store its task's default")
    pr.add_argument("model_id")
    pr.add_argument("--models", default="models", help="model store folder")
    pr.set_defaults(func=_promote)


def _register_serve(serve_sub: argparse._SubParsersAction) -> None:
    s = serve_sub.add_parser(
        "classifier", help="the classifier service (FastAPI + Zenoh queryable)",
        description="Flags override the environment (PUSHLAB_CLASSIFIER_HOST, _PORT, _MODELS, _MAX_BODY, "
        "_ZENOH, _ZENOH_MODE, _ZENOH_LISTEN, ...); see docs/classifier.md.",
    )
    # No argparse defaults: a flag left out falls back to the environment, then to Settings' default.
    # The help repeats those defaults (importing pydantic-settings here would slow every pushlab
    # command); tests/unit/test_classifier_settings.py keeps the two in step.
    s.add_argument("--host", help="default 127.0.0.1")
    s.add_argument("--port", type=int, help="default 8000")
    s.add_argument("--models", help="model store folder (default: models)")
    s.add_argument("--max-body", type=int, help="bytes (413 past it; default 16 MiB)")
    s.add_argument("--no-zenoh", action="store_true", help="REST only")
    from pushlab.transport.zenoh_config import add_zenoh_args

    add_zenoh_args(s)
    s.set_defaults(func=_serve)


def _generate(args) -> int:
    from pushlab.analysis.dataset.conditions import TrialSpace
    from pushlab.analysis.dataset.generate import generate

    m = generate(
        args.kind, args.out, args.trials, args.seed, args.workers, args.dask_scheduler,
        space=TrialSpace.for_protocol(args.protocol, args.sensors), progress=False if args.no_progress else None,
    )
    if args.json:
        print(json.dumps(m))
    else:
        print(f"{args.out}: {m['protocol']} protocol, {m['rows']} rows ({m['written']} written, "
              f"{m['skipped']} skipped), {m['trials_per_s']} trials/s; labels {m['labels']}")
        if m["rerun"] or m["ignored_files"]:
            print(f"  re-ran damaged trials {m['rerun']}; ignored files not of this dataset: {m['ignored_files']}")
    return 0


def _export(args) -> int:
    from pushlab.analysis.dataset.store import export_csv

    n = export_csv(args.dataset, args.out)
    print(json.dumps({"csv": args.out, "lines": n}) if args.json else f"{args.out}: {n} lines")
    return 0


def _train(args) -> int:
    from pushlab.analysis.training import train

    figures = None
    if not args.no_record:
        from pushlab.classifier.figures import record_figures as figures
    features = None if args.features is None else [f.strip() for f in args.features.split(",") if f.strip()]
    try:
        model, path = train(args.task, args.dataset, args.models, args.test_dataset, args.ranking, args.seed,
                            figures, curve_png=args.learning_curve, features=features)
    except ValueError as e:
        if not str(e).startswith("unknown features"):
            raise
        print(f"pushlab train: {e}", file=sys.stderr)
        return 2
    if not args.no_promote:
        from pushlab.analysis.model_store import ModelStore

        ModelStore(args.models).promote(model)
    m = model.metrics
    if args.json:
        print(json.dumps({"id": model.id, "path": str(path), "features": model.features, "metrics": m}))
        return 0
    refs = m["references"]
    print(f"{model.id} -> {path}")
    print(f"  features ({len(model.features)}, {m['selection']}): {', '.join(model.features)}")
    print(f"  held-out n={m['n_test']} (train n={m['n_train']}; {m['split']})")
    rows = [("K-means, the model's features", m["held_out"])]
    rows += [(name.replace("_", " "), refs[name]) for name in (
        "kmeans_laplacian_selected", "kmeans_all_features", "kmeans_joint_features", "kmeans_raw_trajectories",
        "kmeans_with_com_height", "kmeans_com_height_alone", "logistic_regression", "hist_gradient_boosting",
        "majority_class",
    ) if name in refs]
    for name, r in rows:
        print(f"  {name:<48} accuracy {_f(r.get('accuracy'))}  ARI {_f(r.get('ari'))}  NMI {_f(r.get('nmi'))}")
    curve = ", ".join(f"{p['n_train']}: {_f(p['kmeans'])}" for p in m["learning_curve"])
    print(f"  learning curve (training episodes: K-means accuracy) {curve}")
    print(f"  paper K-means {refs['paper_kmeans']:.3f}, Semwal et al. 2017 {refs['semwal_2017_deep']:.3f}")
    ignored = {k: v for k, v in model.meta.get("ignored_files", {}).items() if v}
    if ignored:
        print(f"  ignored files not of the dataset: {ignored}")
    return 0


def _f(x) -> str:
    return "  -  " if x is None else f"{x:.3f}"


def _promote(args) -> int:
    from pushlab.analysis.model_store import InvalidModel, ModelStore

    store = ModelStore(args.models)
    try:
        model = store.load(args.model_id)
    except KeyError:
        print(f"no model {args.model_id!r} in {args.models}")
        return 2
    except InvalidModel as exc:
        print(f"model {args.model_id} is invalid: {exc}")
        return 2
    print(json.dumps(store.promote(model)))
    return 0


def _serve(args) -> int:
    from pushlab.classifier.api import serve
    from pushlab.classifier.settings import Settings

    serve(Settings.from_args(args))
    return 0
