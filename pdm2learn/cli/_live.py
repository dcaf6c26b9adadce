"""``pdm2 live``: a scan file served to Foxglove while it is being recorded."""

import sys
import time

from pdm2learn.cli._args import positive, tcp_port
from pdm2learn.cli._export import add_model_options

__all__ = ["add_parsers"]


def _live(args):
    try:
        return _serve(args)
    except ImportError as exc:  # the live extra is not installed: say so, no trace
        print(f"{args.command_parser.prog}: error: {exc}", file=sys.stderr)
        return 1


def _serve(args):
    from pdm2learn.interop import LiveView, follow_scan

    with LiveView(port=args.port, host=args.host, ranging=args.ranging,
                  calibration=args.calibration,
                  classifier=args.classifier) as live:  # fmt: skip
        print(f"serving {args.scan} at {live.url} (Foxglove: Open connection → "
              "Foxglove WebSocket)", file=sys.stderr, flush=True)  # fmt: skip
        if not args.no_wait:
            # The file keeps every shot: nothing is lost while nobody watches.
            print("waiting for a client to subscribe …", file=sys.stderr, flush=True)
            while not live.has_clients():
                time.sleep(0.1)
        for record, attrs in follow_scan(args.scan, interval=args.interval):
            live.publish(record, attrs)
        print(f"{live.n_shots} shots of {args.scan} published; serving until the "
              "last client leaves (Ctrl-C stops)", file=sys.stderr, flush=True)
        # Stopping now could drop messages still queued for a client.
        while live.has_clients():
            time.sleep(0.2)
    print(f"{live.n_shots} shots of {args.scan} published")
    return 0


def add_parsers(commands, parents):
    """Add ``live`` to the ``pdm2`` subcommands (see ``_scan.add_parsers``)."""
    p = commands.add_parser(
        "live", parents=parents,
        help="serve a scan file to Foxglove as it is recorded (WebSocket)",
        description="Follows SCAN while pdm2 scan (or any writer) appends to it "
        "and sends every shot's ROS 2 messages (docs/interop.md) over the "
        "Foxglove WebSocket protocol; ends when the writer has finished, every "
        "shot was sent and the last client has left. Needs the live extra: pip install "
        "'pdm2learn[live]'.",
    )  # fmt: skip
    p.add_argument("scan", help="scan file (.h5), being recorded or finished")
    p.add_argument("--port", type=tcp_port, default=8765, help="TCP port")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (0.0.0.0: other machines too)")
    add_model_options(p)
    p.add_argument("--interval", type=positive("s"), default=0.2,
                   help="seconds between looks at the file")  # fmt: skip
    p.add_argument("--no-wait", action="store_true",
                   help="start sending at once instead of at the first subscriber")
    p.set_defaults(run=_live)
