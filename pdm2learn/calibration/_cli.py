"""``pdm2 calibrate`` and ``pdm2 reconstruct`` on the virtual rig and scanner."""

import numpy as np

__all__ = ["add_calibrate_parser", "add_reconstruct_parser"]


def _ranging(fs, seed):
    from pdm2learn.datasets import make_ranging
    from pdm2learn.pipeline import make_ranging_pipeline

    train = make_ranging(distances=np.arange(6.0, 18.01, 0.5), fs=fs, random_state=seed)
    return make_ranging_pipeline(fs).fit(train.waveforms, train.distance)


def _calibrate_run(fs, seed):
    from pdm2learn.calibration import TurntableCalibrator, center_points, raw_points
    from pdm2learn.datasets import make_calibration

    ranging = _ranging(fs, seed)
    data = make_calibration(fs=fs, random_state=seed + 1)
    points = center_points(raw_points(data.shots, data.waveforms, ranging))
    return ranging, TurntableCalibrator().fit(points), data


def _calibrate(args):
    _, cal, data = _calibrate_run(args.fs, args.seed)
    print("Calibration of the virtual rig (estimate / hidden truth)")
    for name, est, true in (
        ("v", cal.v_, data.truth["v"]),
        ("n", cal.n_, data.truth["n"]),
        ("X_R (mm)", cal.center_, data.truth["center"]),
    ):
        print(f"  {name:9s} {np.round(est, 4)}  {np.round(true, 4)}")
    return 0


def _reconstruct(args):
    from pdm2learn.datasets import make_object_scan
    from pdm2learn.reconstruction import Reconstructor, contour_error

    ranging, cal, _ = _calibrate_run(args.fs, args.seed)
    scan = make_object_scan(args.object, fs=args.fs, random_state=args.seed + 2)
    d = ranging.transform(scan.waveforms)
    shots = scan.shots.assign(d_oa=d[:, 0], d_us=d[:, 1])
    reconstructor = Reconstructor(cal).fit(shots)
    points = reconstructor.transform(shots)
    for m, group in points.groupby("modality"):
        error = contour_error(group[["x", "y"]].to_numpy(), scan.contour)
        print(f"  {m.upper()}: {len(group)} points, error "
              f"{error.mean():.3f} ± {error.std():.3f} mm")  # fmt: skip
    if args.output:
        print(f"points: {reconstructor.export(points, args.output)}")
    return 0


def add_calibrate_parser(subparsers):
    """Add ``calibrate``: calibrate v, n, X_R from a simulated rig run."""
    parser = subparsers.add_parser(
        "calibrate", help="calibrate beam and turntable on the virtual rig"
    )
    parser.add_argument("--fs", type=float, default=10e6, help="sampling rate in Hz")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.set_defaults(run=_calibrate)
    return parser


def add_reconstruct_parser(subparsers):
    """Add ``reconstruct``: calibrate, scan an object, reconstruct its contour."""
    from pdm2learn.datasets._objects import OBJECTS

    parser = subparsers.add_parser(
        "reconstruct", help="reconstruct an object's contour on the virtual scanner"
    )
    parser.add_argument("--object", default="aluminium_block", choices=list(OBJECTS))
    parser.add_argument("--fs", type=float, default=10e6, help="sampling rate in Hz")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--output", default=None, help="write points (.ply or .csv)")
    parser.set_defaults(run=_reconstruct)
    return parser
