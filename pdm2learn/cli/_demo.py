"""``pdm2 demo``: the whole job on the emulated rig; ``pdm2 ranging-demo``: the
paper's ranging experiment (§V-B) on the virtual sensor."""

import warnings
from pathlib import Path

from pdm2learn.cli._names import SCENE_NAMES
from pdm2learn.cli._progress import Progress

__all__ = ["add_parsers"]

_DEPTH_OF_FOCUS = (8.0, 12.5)  # mm, paper §V-B
_PAPER = {"oa": 0.16, "us": 0.20}  # mm, max rectified deviation over 6–18 mm


def _job(args):
    from pdm2learn.workflow import run_job

    print(f"The whole job on the {args.source} rig: ranging sweep, calibration rig, "
          f"{args.object}, material carousel -> {args.output_dir}/")  # fmt: skip
    summary = run_job(
        args.output_dir, source=args.source, object=args.object,
        records=args.records, classifier=args.classifier, seed=args.seed,
        progress=lambda name: Progress(label=f"{name:11s}"), log=print,
        **({"time_scale": args.time_scale} if args.source == "emulated" else {}),
    )  # fmt: skip
    print((Path(args.output_dir) / "summary.md").read_text())
    return 0 if summary["materials"]["accuracy"] > 0 else 1


def _ranging_demo(args):
    import matplotlib

    matplotlib.use("Agg")
    import numpy as np

    from pdm2learn.datasets import make_ranging
    from pdm2learn.exceptions import MissingModalityWarning
    from pdm2learn.experiments import plot_ranging, ranging_experiment

    out = Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    grid = np.arange(6.0, 18.0 + 1e-9, 0.5)
    experiments = {
        # §V-B OA ranging: aluminium block; US ranging: 1 mm glass slide, 18 → 6 mm.
        "oa": ("aluminium_block", grid),
        "us": ("glass_slide", grid[::-1]),
    }
    print("PDM² ranging on the virtual sensor: fit on one draw, scored on another.")
    summary = []
    for modality, (target, distances) in experiments.items():
        draw = {"target": target, "distances": distances, "fs": args.fs}
        train = make_ranging(**draw, random_state=args.seed)
        test = make_ranging(**draw, random_state=args.seed + 1)
        with warnings.catch_warnings():
            # Glass gives no OA: the rectifier's notice of that is expected here.
            warnings.simplefilter("ignore", MissingModalityWarning)
            results = ranging_experiment(train, test)
        table = results.groupby("distance").agg(
            tof_error_us=(f"tof_error_{modality}", lambda e: np.max(np.abs(e)) * 1e6),
            raw_dev_mm=(f"raw_dev_{modality}", lambda e: np.max(np.abs(e))),
            dev_mm=(f"dev_{modality}", lambda e: np.max(np.abs(e))),
        )
        print(f"\n{modality.upper()} ranging, {target}: max |error| at each distance")
        print(table.to_string(float_format=lambda v: f"{v:8.4f}"))
        inside = results.distance.between(*_DEPTH_OF_FOCUS)
        dev = results[f"dev_{modality}"].abs()
        tof_error = results[f"tof_error_{modality}"].abs().max() * 1e6
        raw = results[f"raw_dev_{modality}"].abs().max()
        summary.append(
            (modality.upper(), target, tof_error, raw, dev.max(), dev[inside].max(),
             _PAPER[modality])
        )  # fmt: skip
        fig = plot_ranging(
            results, modality, title=f"{modality.upper()} ranging ({target})"
        )
        path = out / f"ranging_{modality}.png"
        fig.savefig(path, dpi=120)
        print(f"figure: {path}")
    print("\nSummary (mm unless stated)", " " * 7, "max|ToF err| µs  raw dev", end="")
    print("  rectified  in DOF  paper")
    for row in summary:
        print("  {:3s} {:16s}  {:15.3f} {:8.3f} {:10.3f} {:7.3f} {:6.2f}".format(*row))
    return 0


def add_parsers(commands, parents):
    """Add ``demo`` and ``ranging-demo`` to the ``pdm2`` subcommands."""
    demo = commands.add_parser(
        "demo", parents=parents,
        help="the whole job on the emulated rig: record and fit the ranging, "
        "calibrate, reconstruct an object, classify materials; a report folder",
    )  # fmt: skip
    demo.add_argument("--output-dir", default="demo-output",
                      help="the report folder")  # fmt: skip
    demo.add_argument("--source", default="emulated",
                      help="a source that renders scenes: emulated (through the "
                      "serial code) or virtual")  # fmt: skip
    demo.add_argument("--object", default="steel_bottle", choices=SCENE_NAMES,
                      help="the object whose contour is scanned")  # fmt: skip
    demo.add_argument("--records", type=int, default=20,
                      help="material records per carousel sample")  # fmt: skip
    demo.add_argument("--classifier", default="boss", help="classifier plugin name")
    demo.add_argument("--time-scale", type=float, default=0.0,
                      help="emulator time factor (0: instant)")  # fmt: skip
    demo.add_argument("--seed", type=int, default=0)
    demo.set_defaults(run=_job)
    ranging = commands.add_parser(
        "ranging-demo", parents=parents,
        help="the paper's ranging experiment on the virtual sensor",
    )  # fmt: skip
    ranging.add_argument("--output-dir", default="demo-output", help="where figures go")
    ranging.add_argument("--fs", type=float, default=10e6, help="sampling rate in Hz")
    ranging.add_argument("--seed", type=int, default=0,
                         help="seed of the training draw")  # fmt: skip
    ranging.set_defaults(run=_ranging_demo)
