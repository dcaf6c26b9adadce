"""``pdm2 scan`` (a scan plan on a source: the rig, its emulator, the simulator, a
replay) and ``pdm2 emulate`` (the emulated rig on pseudo-terminals)."""

import signal
import sys
import threading
from pathlib import Path

from pdm2learn.cli._args import (
    UsageError,
    assignment,
    count,
    feedrate,
    json_object,
    nonnegative,
    number_list,
    output_file,
    plugin,
    positive,
)
from pdm2learn.cli._names import PLAN_NAMES, SCENE_NAMES
from pdm2learn.cli._progress import progress_bar

__all__ = ["add_parsers"]

# The scene a plan looks at on the emulated or virtual rig when --object is not given.
DEFAULT_SCENES = {"ranging": "ranging_target", "materials": "materials",
                  "calibration": "calibration_rig", "object": "steel_bottle",
                  "wire": "copper_wire", "angle": "angled_block",
                  "raster": "aluminium_block", "rotary": "steel_bottle"}  # fmt: skip


def _scene(args):
    return args.object or DEFAULT_SCENES[args.plan or "object"]


def _plan(args, source):
    import numpy as np

    from pdm2learn.hardware import ScanPlan

    if args.plan_file:
        with open(args.plan_file) as f:
            return ScanPlan.from_json(f.read())
    if args.replay and args.plan is None:
        return source.plan
    name = args.plan or "object"
    degrees = None if args.angles is None else np.radians(args.angles)
    if name == "ranging":
        return ScanPlan.ranging(args.distances)
    if name == "materials":
        labels = args.labels
        if labels is None and _scene(args) == "materials" and args.source != "serial":
            from pdm2learn.simulation import make_scene

            labels = make_scene("materials").truth["materials"]
        if not labels:
            raise UsageError("--plan materials needs --labels NAME,NAME,... (one "
                             "per target, in the order of their sectors)")  # fmt: skip
        return ScanPlan.materials(labels, args.records, distance=args.distance,
                                  angles=degrees)  # fmt: skip
    if name == "calibration":
        return ScanPlan.calibration(**({} if degrees is None else {"angles": degrees}))
    if name == "object":
        radius = args.radius
        if radius is None:
            from pdm2learn.workflow._job import nominal_radius

            radius = nominal_radius(_scene(args)) if args.source != "serial" else 35.0
        return ScanPlan.object(degrees, args.heights, radius=radius,
                               standoff=args.standoff)  # fmt: skip
    if name == "wire":
        return ScanPlan.wire(args.depths)
    if name == "angle":
        return ScanPlan.angle(degrees, args.distance)
    if name == "raster":
        return ScanPlan.raster(args.xs, args.heights, y=args.y)
    return ScanPlan.rotary(degrees if degrees is not None else np.radians(
        np.arange(0.0, 360.0, 30.0)), args.heights, x=args.x, y=args.y)  # fmt: skip


def _settings(args):
    return {"fs": args.fs, "n_samples": args.n_samples, "n_average": args.n_average,
            "shots_per_point": args.shots_per_point, "feedrate": args.feedrate,
            "home": not args.no_home}  # fmt: skip


def _source(args):
    from pdm2learn.plugins import load

    options = dict(args.source_option or [])
    if args.source == "serial":
        if not (args.motion and args.sensor):
            raise UsageError("the serial rig needs --motion PORT and --sensor PORT "
                             "(or --emulate for the emulated rig)")  # fmt: skip
        return load("sources", "serial")(
            args.motion, args.sensor, baudrate=args.baudrate,
            turntable=args.turntable, **options, **_settings(args),
        )  # fmt: skip
    if args.source == "replay":
        if not args.replay:
            raise UsageError("the replay source needs --replay FILE")
        return load("sources", "replay")(args.replay, **options)
    cls = load("sources", args.source)
    if "scene" in cls.capabilities:
        options.setdefault("scene", _scene(args))
        options.setdefault("seed", args.seed)
    if args.source == "emulated":
        options.update(flavour=args.flavour, time_scale=args.time_scale)
    return cls(**options, **_settings(args))


def _shots_in(output):
    """Shots a scan file holds (its intact ones), or None if it cannot be read."""
    import warnings

    from pdm2learn.datasets import load_scan

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # salvage's notice of dropped shots
            scan = load_scan(output, salvage=True)
    except (OSError, ValueError, RuntimeError):
        return None
    try:
        return len(scan.shots)
    finally:
        scan.file.close()


def _kept(output, total=None):
    """What a stopped scan left behind, truthfully (looked up in the file)."""
    if not Path(output).exists():
        return f"no shot was recorded; {output} was not created."
    n = _shots_in(output)
    if n is None:
        return (f"{output} exists but cannot be read as a scan file; check it with "
                "pdm2learn.datasets.load_scan before scanning into it again.")
    if n == 0:
        return f"{output} holds no shot; delete it and run the command again."
    of = f" of {total}" if total else ""
    return (f"{output} holds {n}{of} shots, every one completed; continue with "
            "the same command and --resume.")  # fmt: skip


def _exists(output):
    """Why a scan into an existing file was not started, and what to do."""
    n = _shots_in(output)
    held = f" ({n} shots)" if n else ""
    return (f"{output} exists{held}; add --resume to continue it with the same "
            "options, or choose another -o.")  # fmt: skip


def _scan(args):
    if args.emulate:
        args.source = "emulated"
    if args.source is None:
        if args.replay:
            args.source = "replay"
        elif args.motion or args.sensor:
            args.source = "serial"
        else:
            raise UsageError(
                "give --emulate, or both --motion PORT and --sensor PORT, or "
                "--source NAME (pdm2 plugins lists them)"
            )
    if args.plan is None and not (args.plan_file or args.replay):
        args.plan = "object"
    if args.salvage and not args.resume:
        raise UsageError("--salvage rewrites a damaged file to resume it: give "
                         "--resume too")  # fmt: skip
    if Path(args.output).exists() and not args.resume:
        # Before the ports are opened and the rig homed.
        print(f"scan not started: {_exists(args.output)}", file=sys.stderr)
        return 1
    from pdm2learn.datasets import ScanFileInUse
    from pdm2learn.hardware import RigError

    source = _source(args)
    total = None
    try:
        plan = _plan(args, source)
        total = source.scanner().n_shots(plan)
        if not args.quiet:
            print(f"{plan!r} on the {args.source} source: {total} shots -> "
                  f"{args.output}", file=sys.stderr)  # fmt: skip
        summary = source.acquire(plan, args.output, resume=args.resume,
                                 salvage=args.salvage,
                                 progress=progress_bar(args, plan.name))  # fmt: skip
    except KeyboardInterrupt:
        print(f"\ninterrupted; {_kept(args.output, total)}", file=sys.stderr)
        return 130
    except RigError as exc:
        print(f"\nscan stopped: {exc}\n{_kept(args.output, total)}", file=sys.stderr)
        return 1
    except FileExistsError:  # created by another program since the check above
        print(f"\nscan not started: {_exists(args.output)}", file=sys.stderr)
        return 1
    except (ScanFileInUse, ValueError) as exc:
        # The file was refused before anything was written to it: the message
        # says why and what to do; the file is as it was.
        print(f"\nscan not started: {exc}", file=sys.stderr)
        return 1
    finally:
        source.close()
    print(f"{summary.n_recorded}/{summary.n_shots} shots in {summary.path}; "
          f"{len(summary.lost_frames)} frame(s) lost and re-acquired")  # fmt: skip
    return 0


_CHATTY = ("sensor_frame", "sensor_pose")  # logged with --verbose only


def _emulate(args):
    from pdm2learn.hardware import Faults, RigEmulator

    fields = list(Faults.__dataclass_fields__)
    unknown = sorted(set(args.faults) - set(fields))
    if unknown:
        raise UsageError(f"--faults has no {', '.join(map(repr, unknown))}; the "
                         f"faults are {', '.join(fields)}")  # fmt: skip
    faults = Faults(**args.faults)
    rig = RigEmulator(args.flavour, scene=args.object, faults=faults,
                      time_scale=args.time_scale, resend_ok=args.resend_ok,
                      seed=args.seed)  # fmt: skip
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    with rig:
        print(f"motion: {rig.motion_port}\nsensor: {rig.sensor_port}\n"
              f"scene: {args.object}", flush=True)  # fmt: skip
        seen, stopped = 0, False
        while not stopped:
            stopped = stop.wait(0.2)
            new = rig.log[seen:]
            seen += len(new)
            for entry in new:
                if args.verbose or entry["event"] not in _CHATTY:
                    print(entry["event"], entry["text"], flush=True)
    return 0


def _add_scan(commands, parents):
    p = commands.add_parser(
        "scan", parents=parents,
        help="run a scan plan on the rig, its emulator or another source into an "
        "HDF5 file",
    )  # fmt: skip
    src = p.add_argument_group("source")
    src.add_argument("--source", type=plugin("sources"), metavar="NAME",
                     help="source plugin: serial (the default with ports), "
                     "emulated, virtual, replay or a third party's (pdm2 "
                     "plugins)")  # fmt: skip
    src.add_argument("--emulate", action="store_true", help="same as --source emulated")
    src.add_argument("--object", choices=SCENE_NAMES, metavar="NAME",
                     help="the scene of the emulated or virtual rig (default: the "
                     "plan's: ranging_target, materials, calibration_rig, "
                     "steel_bottle, copper_wire, angled_block); one of "
                     f"{', '.join(SCENE_NAMES)}")  # fmt: skip
    src.add_argument("--seed", type=int, default=0, help="seed of a simulated scene")
    src.add_argument("--flavour", choices=("stock", "marlin2"), default="stock",
                     help="firmware the emulated motion board speaks")  # fmt: skip
    src.add_argument("--time-scale", type=nonnegative(), default=0.0,
                     help="emulator time factor (0: instant, 1: real time)")
    src.add_argument("--motion", metavar="PORT", help="printer board serial port")
    src.add_argument("--sensor", metavar="PORT", help="sensor controller serial port")
    src.add_argument("--baudrate", type=count, default=250000,
                     help="baud rate of the printer board")  # fmt: skip
    src.add_argument("--turntable", type=json_object, default='{"wiring": "extruder"}',
                     help="turntable wiring, JSON (docs/hardware.md)")  # fmt: skip
    src.add_argument("--replay", metavar="FILE", help="scan file the replay plays")
    src.add_argument("--source-option", type=assignment, action="append",
                     metavar="KEY=VALUE",
                     help="an option of the source (repeatable)")  # fmt: skip
    plan = p.add_argument_group("plan (docs/shots.md; defaults follow the paper)")
    plan.add_argument("--plan", choices=PLAN_NAMES,
                      help="the experiment (default: object)")  # fmt: skip
    plan.add_argument("--plan-file", metavar="FILE",
                      help="a ScanPlan JSON file (overrides --plan)")  # fmt: skip
    plan.add_argument("--distances", type=number_list, default=None,
                      help="ranging: distances in mm (default 6:18.5:0.5)")  # fmt: skip
    plan.add_argument("--labels", type=lambda t: t.split(","), default=None,
                      metavar="NAME,NAME,...",
                      help="materials: target names, in sector order")  # fmt: skip
    plan.add_argument("--records", type=count, default=40,
                      help="materials: records per target")  # fmt: skip
    plan.add_argument("--distance", type=positive("mm"), default=10.0,
                      help="materials, angle: target distance in mm")  # fmt: skip
    plan.add_argument("--angles", type=number_list, default=None,
                      help="degrees, a:b:step or list (object: 0:360:3; "
                      "calibration edge frames: 0,180; angle: -30:32.5:2.5; "
                      "materials: one per target)")  # fmt: skip
    plan.add_argument("--heights", "--z", type=number_list, default="20",
                      metavar="MM",
                      help="object, raster, rotary: heights in mm")  # fmt: skip
    plan.add_argument("--radius", type=positive("mm"), default=None,
                      help="object: nominal radius in mm (default: the scene's, "
                      "or 35 on the real rig)")  # fmt: skip
    plan.add_argument("--standoff", type=positive("mm"), default=10.0,
                      help="object: sensor standoff in mm")  # fmt: skip
    plan.add_argument("--depths", type=number_list, default="8,10,12",
                      help="wire: depths of the line scans in mm")  # fmt: skip
    plan.add_argument("--xs", type=number_list, default="180:220:10",
                      help="raster: x in mm")  # fmt: skip
    plan.add_argument("--x", type=float, default=200.0, help="rotary: stage x in mm")
    plan.add_argument("--y", type=float, default=140.0,
                      help="raster, rotary: stage y in mm")  # fmt: skip
    acq = p.add_argument_group("acquisition")
    acq.add_argument("--fs", type=positive("Hz"), default=10e6,
                     help="sample rate in Hz")  # fmt: skip
    acq.add_argument("--n-samples", type=count, default=3200,
                     help="samples per waveform")  # fmt: skip
    acq.add_argument("--n-average", type=count, default=1,
                     help="shots the digitiser averages per waveform")  # fmt: skip
    acq.add_argument("--shots-per-point", type=count, default=1,
                     help="waveforms recorded at each plan point")  # fmt: skip
    acq.add_argument("--feedrate", type=feedrate, default=50.0,
                     help="stage speed in mm/s")  # fmt: skip
    acq.add_argument("--no-home", action="store_true",
                     help="do not home the stage (G28) before the scan")  # fmt: skip
    p.add_argument("-o", "--output", required=True, type=output_file(".h5", ".hdf5"),
                   help="scan file to write (.h5)")  # fmt: skip
    p.add_argument("--resume", action="store_true",
                   help="continue an existing file with the options it was "
                   "started with")  # fmt: skip
    p.add_argument("--salvage", action="store_true",
                   help="with --resume: rewrite a damaged file with its intact "
                   "shots and record the lost ones again")  # fmt: skip
    p.set_defaults(run=_scan)


def _add_emulate(commands, parents):
    p = commands.add_parser(
        "emulate",
        parents=parents,
        help="serve an emulated rig on pseudo-terminals until stopped",
    )
    p.add_argument("--object", choices=SCENE_NAMES, default="steel_bottle",
                   metavar="NAME", help="what stands on the emulated turntable: "
                   f"{', '.join(SCENE_NAMES)}")  # fmt: skip
    p.add_argument("--flavour", choices=("stock", "marlin2"), default="stock",
                   help="firmware the emulated motion board speaks")  # fmt: skip
    p.add_argument("--resend-ok", choices=("always", "never"), default=None,
                   help="whether the board sends ok after a resend request "
                   "(default: as the flavour does)")  # fmt: skip
    p.add_argument("--time-scale", type=nonnegative(), default=1.0,
                   help="emulator time factor (0: instant, 1: real time)")  # fmt: skip
    p.add_argument("--faults", type=json_object, default="{}",
                   help='faults as JSON, e.g. \'{"corrupt_rx": 0.01}\' '
                   "(docs/hardware.md)")  # fmt: skip
    p.add_argument("--seed", type=int, default=0,
                   help="seeds the scene's noise and the faults")  # fmt: skip
    p.add_argument("-v", "--verbose", action="store_true", help="log frames too")
    p.set_defaults(run=_emulate)


def add_parsers(commands, parents):
    """Add ``scan`` and ``emulate`` to the ``pdm2`` subcommands.

    Parameters
    ----------
    commands : argparse._SubParsersAction
        From ``parser.add_subparsers()``.
    parents : list of argparse.ArgumentParser
        Options every subcommand takes (``--debug``).
    """
    _add_scan(commands, parents)
    _add_emulate(commands, parents)
