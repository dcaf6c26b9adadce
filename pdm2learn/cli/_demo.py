"""``pdm2 demo``: the whole job on the emulated rig; ``pdm2 ranging-demo``: the
paper's ranging experiment (§V-B) on the virtual sensor."""

import warnings
from pathlib import Path

from pdm2learn.cli._args import count, nonnegative, plugin, positive
from pdm2learn.cli._names import SCENE_NAMES
from pdm2learn.cli._progress import progress_bar, step

__all__ = ["add_parsers"]

_DEPTH_OF_FOCUS = (8.0, 12.5)  # mm, paper §V-B
_PAPER = {"oa": 0.16, "us": 0.20}  # mm, max rectified deviation over 6–18 mm


def _job(args):
    from pdm2learn.workflow import run_job

    print(f"The whole job on the {args.source} rig: ranging sweep, calibration rig, "
          f"{args.object}, material carousel -> {args.output_dir}/")  # fmt: skip
    summary = run_job(
        args.output_dir, source=args.source, object=args.object,
        records=args.records, classifier=args.classifier,
        calibrator=args.calibrator, reconstructor=args.reconstructor,
        seed=args.seed, log=print,
        progress=lambda name, unit: progress_bar(args, f"{name:11s}", unit),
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
        with step(args, f"{modality.upper()} ranging: simulating, fitting, scoring"):
            train = make_ranging(**draw, random_state=args.seed)
            test = make_ranging(**draw, random_state=args.seed + 1)
            with warnings.catch_warnings():
                # Glass gives no OA: the rectifier's notice of that is expected.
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
                      help="the report folder (its earlier files are replaced)")
    demo.add_argument("--source", type=plugin("sources"), default="emulated",
                      metavar="NAME", help="a source that renders scenes: emulated "
                      "(through the serial code) or virtual")  # fmt: skip
    demo.add_argument("--object", default="steel_bottle", choices=SCENE_NAMES,
                      metavar="NAME", help="the object whose contour is scanned: "
                      f"{', '.join(SCENE_NAMES)}")  # fmt: skip
    demo.add_argument("--records", type=count, default=20,
                      help="material records per carousel sample")  # fmt: skip
    demo.add_argument("--classifier", type=plugin("classifiers"), default="boss",
                      metavar="NAME", help="classifier plugin of the material "
                      "step (pdm2 plugins)")  # fmt: skip
    demo.add_argument("--calibrator", type=plugin("calibrators"),
                      default="turntable", metavar="NAME",
                      help="calibrator plugin of the calibration step; it must "
                      "fit the turntable (pdm2 plugins)")  # fmt: skip
    demo.add_argument("--reconstructor", type=plugin("reconstructors"),
                      default="default", metavar="NAME",
                      help="reconstructor plugin of the contour step "
                      "(pdm2 plugins)")  # fmt: skip
    demo.add_argument("--time-scale", type=nonnegative(), default=0.0,
                      help="emulator time factor (0: instant, 1: real time)")
    demo.add_argument("--seed", type=int, default=0,
                      help="seeds the scenes' noise and the classifier")  # fmt: skip
    demo.set_defaults(run=_job)
    ranging = commands.add_parser(
        "ranging-demo", parents=parents,
        help="the paper's ranging experiment on the virtual sensor",
    )  # fmt: skip
    ranging.add_argument("--output-dir", default="demo-output", help="where figures go")
    ranging.add_argument("--fs", type=positive("Hz"), default=10e6,
                         help="sampling rate in Hz")  # fmt: skip
    ranging.add_argument("--seed", type=int, default=0,
                         help="seed of the training draw (the test draw: seed + 1)")
    ranging.set_defaults(run=_ranging_demo)
