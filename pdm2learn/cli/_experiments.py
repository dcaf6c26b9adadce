"""``pdm2 beam-profile`` and ``pdm2 surface-angle``: the paper's §V-B wire scans
and angled-block ranging on the virtual sensor, written as CSV tables and PNGs.
"""

from pathlib import Path

from pdm2learn.cli._args import angle, count, positive
from pdm2learn.cli._progress import step

__all__ = ["add_parsers"]

_DISTANCES = (6.0, 18.0)  # mm, the paper's span for both experiments


def _distances(step):
    import numpy as np

    return np.arange(_DISTANCES[0], _DISTANCES[1] + 1e-9, step)


def _add_common(parser, output_dir):
    parser.add_argument(
        "--output-dir",
        default=output_dir,
        help="where the CSV tables and the PNG figure go (default: %(default)s)",
    )
    parser.add_argument(
        "--distance-step",
        type=positive("mm"),
        metavar="MM",
        default=1.0,
        help="step of the distances from 6 to 18 mm (the paper: "
        "0.5; default: %(default)s)",
    )
    parser.add_argument(
        "--n-average",
        type=count,
        default=1,
        help="shots the digitiser averages per waveform (default: %(default)s)",
    )
    parser.add_argument(
        "--fs",
        type=positive("Hz"),
        default=10e6,
        help="sampling rate in Hz (default: %(default)g)",
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="random seed (default: %(default)s)"
    )


def _save(fig, table_files, out, name):
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    for stem, table in table_files.items():
        table.to_csv(out / f"{stem}.csv", index=False)
    fig.savefig(out / f"{name}.png", dpi=120)
    plt.close(fig)
    written = [f"{stem}.csv" for stem in table_files] + [f"{name}.png"]
    print(f"wrote {', '.join(written)} to {out}")


def _beam_profile(args):
    import matplotlib

    matplotlib.use("Agg")
    import numpy as np

    from pdm2learn.experiments import beam_profile_experiment, plot_beam_profile

    modalities = ["us", "oa"] if args.modality == "both" else [args.modality]
    offsets = np.arange(-args.span, args.span + 1e-9, args.offset_step)
    distances = _distances(args.distance_step)
    with step(args, f"scanning the wires at {distances.size} distances × "
              f"{offsets.size} offsets"):  # fmt: skip
        result = beam_profile_experiment(
            distances,
            offsets,
            modalities,
            n_repeats=args.n_repeats,
            random_state=args.seed,
            fs=args.fs,
            n_average=args.n_average,
        )
    print("Wire scans on the virtual sensor (mm): ours | the paper's")
    print(
        f"  {'':3s} {'wire':>13s} {'focus':>11s} {'FWHM at focus':>15s} "
        f"{'depth of focus':>26s}"
    )
    for m, row in result.summary.iterrows():
        wire = f"{row.wire_diameter:g} {row.wire}"
        print(
            f"  {m.upper():3s} {wire:>13s} {row.focus:5.1f} |{row.paper_focus:5.1f}"
            f" {row.fwhm:6.3f} |{row.paper_fwhm:6.3f}  {row.dof_near:5.2f}–"
            f"{row.dof_far:5.2f} ({row.dof:4.2f}) | {row.paper_dof_near:4.1f}–"
            f"{row.paper_dof_far:4.1f} ({row.paper_dof:3.1f})"
        )
    tables = {
        "beam_scans": result.scans,
        "beam_profiles": result.profiles,
        "beam_summary": result.summary.reset_index(),
    }
    _save(plot_beam_profile(result), tables, Path(args.output_dir), "beam_profile")
    return 0


def _add_beam_profile(commands, parents):
    parser = commands.add_parser(
        "beam-profile",
        parents=parents,
        help="lateral resolution and depth of focus from wire scans (paper §V-B)",
        description="Scan the paper's wires (0.7 mm copper for US, 0.4 mm "
        "tungsten for OA) across the beam of the virtual sensor's aperture model "
        "at distances from 6 to 18 mm; report the FWHM of the lateral echo "
        "profile at the focus and the depth of focus beside the paper's, and "
        "write beam_scans.csv (per shot), beam_profiles.csv (per distance), "
        "beam_summary.csv and beam_profile.png.",
    )
    parser.add_argument(
        "--modality",
        choices=["us", "oa", "both"],
        default="both",
        help="which modality's wire to scan (default: %(default)s)",
    )
    parser.add_argument(
        "--offset-step",
        type=positive("mm"),
        metavar="MM",
        default=0.05,
        help="lateral step of the wire (default: %(default)s mm)",
    )
    parser.add_argument(
        "--span",
        type=positive("mm"),
        metavar="MM",
        default=1.2,
        help="half-width of the lateral scan: the wire moves from -span to "
        "+span across the beam (default: %(default)s mm)",
    )
    parser.add_argument(
        "--n-repeats",
        type=count,
        default=1,
        help="shots per wire position (default: %(default)s)",
    )
    _add_common(parser, "beam-profile-output")
    parser.set_defaults(run=_beam_profile)


def _surface_angle(args):
    import matplotlib

    matplotlib.use("Agg")
    import numpy as np

    from pdm2learn.experiments import (
        PAPER_MAX_TILT_DEVIATION,
        plot_surface_angle,
        surface_angle_experiment,
    )

    angles = np.deg2rad(sorted(set(args.angles)))
    with step(args, f"ranging the block at {angles.size} surface angles"):
        result = surface_angle_experiment(
            angles,
            _distances(args.distance_step),
            list(dict.fromkeys(args.axes)),
            n_repeats=args.n_repeats,
            random_state=args.seed,
            fs=args.fs,
            n_average=args.n_average,
        )
    summary = result.summary
    n_shots = summary.n_shots.iloc[0]
    bound = PAPER_MAX_TILT_DEVIATION
    for value, title, number in [
        (
            "max_abs_dev",
            f"max |deviation| (mm) over the distances; the paper: < {bound}",
            "{:6.3f}",
        ),
        ("missing", f"shots without an echo (of {n_shots})", "{:6.0f}"),
    ]:
        table = summary.pivot_table(
            index=["modality", "axis"], columns="tilt_deg", values=value, sort=False
        )
        print(f"\n{title}, per surface angle (°)")
        print(table.to_string(float_format=number.format))
    tables = {"surface_angle_shots": result.shots, "surface_angle_summary": summary}
    _save(plot_surface_angle(result), tables, Path(args.output_dir), "surface_angle")
    return 0


def _add_surface_angle(commands, parents):
    parser = commands.add_parser(
        "surface-angle",
        parents=parents,
        help="ranging deviation against the surface angle (paper §V-B)",
        description="Fit the ranging pipeline on an untilted aluminium block, "
        "then range the block tilted about X and about Y at each angle from 6 "
        "to 18 mm; report the largest |deviation| and the lost echoes per "
        "modality, axis and angle beside the paper's 0.2 mm, and write "
        "surface_angle_shots.csv, surface_angle_summary.csv and "
        "surface_angle.png.",
    )
    parser.add_argument(
        "--angles",
        type=angle,
        metavar="DEG",
        nargs="+",
        default=[-9.0, -6.0, -3.0, 0.0, 3.0, 6.0, 9.0],
        help="surface angles in degrees (default: the paper's 0, ±3, ±6, ±9)",
    )
    parser.add_argument(
        "--axes",
        choices=["x", "y"],
        nargs="+",
        default=["x", "y"],
        help="tilt axes (default: x y)",
    )
    parser.add_argument(
        "--n-repeats",
        type=count,
        default=3,
        help="shots per distance (default: %(default)s, the paper's)",
    )
    _add_common(parser, "surface-angle-output")
    parser.set_defaults(run=_surface_angle)


def add_parsers(commands, parents):
    """Add ``beam-profile`` and ``surface-angle`` (see ``_scan.add_parsers``)."""
    _add_beam_profile(commands, parents)
    _add_surface_angle(commands, parents)
