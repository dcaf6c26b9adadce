"""``pdm2 scan`` (a scan plan on the rig or its emulator) and ``pdm2 emulate``."""

import signal
import sys
import threading
from pathlib import Path

from pdm2learn.cli._args import UsageError, feedrate, json_object, number_list
from pdm2learn.cli._progress import Progress

__all__ = ["add_parsers"]


def _plan(args):
    import numpy as np

    from pdm2learn.hardware import ScanPlan

    if args.plan_file:
        with open(args.plan_file) as f:
            return ScanPlan.from_json(f.read())
    if args.plan == "rotary":
        return ScanPlan.rotary(np.radians(args.angles), args.z, x=args.x, y=args.y)
    if args.plan == "raster":
        return ScanPlan.raster(args.xs, args.z, y=args.y)
    return ScanPlan.calibration(angles=np.radians(args.angles))


def _kept(output):
    """What an interrupted scan left behind, truthfully."""
    if Path(output).exists():
        return (f"{output} holds every shot completed; continue with the same "
                "command and --resume.")  # fmt: skip
    return f"no shot was recorded; {output} was not created."


def _scan(args):
    if not (args.emulate or (args.motion and args.sensor)):
        raise UsageError("give --emulate, or both --motion PORT and --sensor PORT")
    from pdm2learn.datasets import ScanFileInUse
    from pdm2learn.hardware import (
        GcodeMotion,
        RigEmulator,
        RigError,
        Scanner,
        SensorLink,
        Turntable,
    )

    plan = _plan(args)
    rig = None
    if args.emulate:
        rig = RigEmulator(args.flavour, time_scale=args.time_scale).start()
        motion_port, sensor_port = rig.motion_port, rig.sensor_port
    else:
        motion_port, sensor_port = args.motion, args.sensor
    motion = sensor = None
    try:
        motion = GcodeMotion(motion_port, baudrate=args.baudrate)
        sensor = SensorLink(sensor_port)
        table = Turntable.from_config(args.turntable, motion=motion)
        scanner = Scanner(
            motion, sensor, table, fs=args.fs, n_samples=args.n_samples,
            n_average=args.n_average, shots_per_point=args.shots_per_point,
            feedrate=args.feedrate, home=not args.no_home,
        )  # fmt: skip
        print(f"{plan!r}: {scanner.n_shots(plan)} shots -> {args.output}",
              file=sys.stderr)  # fmt: skip
        summary = scanner.acquire(plan, args.output, resume=args.resume,
                                  progress=Progress())  # fmt: skip
    except KeyboardInterrupt:
        print(f"\ninterrupted; {_kept(args.output)}", file=sys.stderr)
        return 130
    except RigError as exc:
        print(f"\nscan stopped: {exc}\n{_kept(args.output)}", file=sys.stderr)
        return 1
    except (FileExistsError, ScanFileInUse, ValueError) as exc:
        # The file was refused before anything was written to it: the message
        # says why and what to do; the file is as it was.
        print(f"\nscan not started: {exc}", file=sys.stderr)
        return 1
    finally:
        for link in (motion, sensor):
            if link is not None:
                link.close()
        if rig is not None:
            rig.stop()
    print(f"{summary.n_recorded}/{summary.n_shots} shots in {summary.path}; "
          f"{len(summary.lost_frames)} frame(s) lost and re-acquired")  # fmt: skip
    return 0


def _emulate(args):
    from pdm2learn.hardware import Faults, RigEmulator

    faults = Faults(**args.faults)
    rig = RigEmulator(args.flavour, faults=faults, time_scale=args.time_scale,
                      resend_ok=args.resend_ok, seed=args.seed)  # fmt: skip
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    with rig:
        print(f"motion: {rig.motion_port}\nsensor: {rig.sensor_port}", flush=True)
        seen, stopped = 0, False
        while not stopped:
            stopped = stop.wait(0.2)
            new = rig.log[seen:]
            seen += len(new)
            for entry in new:
                if args.verbose or entry["event"] != "sensor_frame":
                    print(entry["event"], entry["text"], flush=True)
    return 0


def _add_scan(commands, parents):
    p = commands.add_parser(
        "scan",
        parents=parents,
        help="run a scan plan on the rig (or its emulator) into an HDF5 file",
    )
    src = p.add_argument_group("rig")
    src.add_argument("--emulate", action="store_true", help="use the built-in emulator")
    src.add_argument("--flavour", choices=("stock", "marlin2"), default="stock")
    src.add_argument("--time-scale", type=float, default=0.0,
                     help="emulator time factor (1 = real time)")  # fmt: skip
    src.add_argument("--motion", metavar="PORT", help="printer board serial port")
    src.add_argument("--sensor", metavar="PORT", help="sensor controller serial port")
    src.add_argument("--baudrate", type=int, default=250000)
    src.add_argument("--turntable", type=json_object, default='{"wiring": "extruder"}',
                     help="turntable wiring, JSON (docs/hardware.md)")  # fmt: skip
    plan = p.add_argument_group("plan")
    plan.add_argument("--plan", choices=("rotary", "raster", "calibration"),
                      default="rotary", help="calibration: the calibration-rig "
                      "protocol on the default layout, its edge frames at each "
                      "of --angles (docs/hardware.md)")  # fmt: skip
    plan.add_argument("--plan-file", help="a ScanPlan JSON file (overrides --plan)")
    plan.add_argument("--angles", type=number_list, default="0:360:30",
                      help="degrees, a:b:step or list")  # fmt: skip
    plan.add_argument("--z", type=number_list, default="40",
                      help="heights in mm, a:b:step or list")  # fmt: skip
    plan.add_argument("--xs", type=number_list, default="180:220:10",
                      help="x in mm (raster)")  # fmt: skip
    plan.add_argument("--x", type=float, default=200.0)
    plan.add_argument("--y", type=float, default=140.0)
    acq = p.add_argument_group("acquisition")
    acq.add_argument("--fs", type=float, default=10e6, help="sample rate in Hz")
    acq.add_argument("--n-samples", type=int, default=3200)
    acq.add_argument("--n-average", type=int, default=1)
    acq.add_argument("--shots-per-point", type=int, default=1)
    acq.add_argument("--feedrate", type=feedrate, default=50.0, help="mm/s")
    acq.add_argument("--no-home", action="store_true")
    p.add_argument("-o", "--output", required=True, help="scan file (.h5)")
    p.add_argument("--resume", action="store_true", help="continue an existing file")
    p.set_defaults(run=_scan)


def _add_emulate(commands, parents):
    p = commands.add_parser(
        "emulate",
        parents=parents,
        help="serve an emulated rig on pseudo-terminals until stopped",
    )
    p.add_argument("--flavour", choices=("stock", "marlin2"), default="stock")
    p.add_argument("--resend-ok", choices=("always", "never"), default=None)
    p.add_argument("--time-scale", type=float, default=1.0)
    p.add_argument("--faults", type=json_object, default="{}",
                   help='faults as JSON, e.g. \'{"corrupt_rx": 0.01}\'')  # fmt: skip
    p.add_argument("--seed", type=int, default=0)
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
