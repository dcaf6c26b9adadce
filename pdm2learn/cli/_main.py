"""The ``pdm2`` parser and entry point: the subcommands, and errors as one line."""

import argparse
import os
import sys

from pdm2learn import __version__
from pdm2learn.cli import (
    _calibrate,
    _classify,
    _demo,
    _experiments,
    _export,
    _fit,
    _live,
    _plugins,
    _reconstruct,
    _scan,
    _simulate,
)
from pdm2learn.cli._args import UsageError

__all__ = ["build_parser", "main"]

# In the order `pdm2 --help` lists them.
_COMMANDS = (
    _demo,
    _scan,
    _fit,
    _calibrate,
    _reconstruct,
    _classify,
    _export,
    _live,
    _plugins,
    _simulate,
    _experiments,
)

_DEBUG_HELP = "show the traceback of an error (also PDM2_DEBUG=1)"


def build_parser():
    """The argument parser of ``pdm2`` (exposed for documentation and tests).

    Building it imports no stage: each subcommand imports what it needs when
    it runs.
    """
    parser = argparse.ArgumentParser(
        prog="pdm2", description="PDM² fingertip sensing: ranging, materials, scanning."
    )
    parser.add_argument(
        "--version", action="version", version=f"%(prog)s {__version__}"
    )
    parser.add_argument("--debug", action="store_true", help=_DEBUG_HELP)
    # `pdm2 COMMAND ... --debug` works too; SUPPRESS keeps a subcommand from
    # resetting a `pdm2 --debug COMMAND` given before it.
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help=_DEBUG_HELP
    )
    commands = parser.add_subparsers(dest="command", required=True)
    for module in _COMMANDS:
        module.add_parsers(commands, [common])
    for command in commands.choices.values():
        command.set_defaults(command_parser=command)
    return parser


def _expected(exc):
    """Whether ``exc`` is an error the library raises for bad input or devices."""
    # ScanFileDamaged is a ValueError and ScanFileInUse an OSError.
    if isinstance(exc, ValueError | TypeError | OSError):
        return True
    # A RigError can only come from a command that imported the hardware
    # package; looking it up rather than importing it keeps this cheap.
    errors = sys.modules.get("pdm2learn.exceptions")
    return isinstance(exc, getattr(errors, "RigError", ()))


def _one_line(exc):
    if isinstance(exc, OSError) and exc.strerror and exc.filename is not None:
        text = f"{exc.strerror}: {exc.filename}"  # without str()'s "[Errno 2]"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


def _debugging(args):
    return args.debug or os.environ.get("PDM2_DEBUG", "") not in ("", "0")


def main(argv=None):
    """Entry point of the ``pdm2`` console script.

    Parameters
    ----------
    argv : list of str, default=None
        The arguments; ``sys.argv[1:]`` when None.

    Returns
    -------
    status : int
        0 on success, 1 on an error, 2 on a usage error, 130 when interrupted.
        Errors are printed as one line ``pdm2 COMMAND: error: ...`` on stderr;
        with ``--debug`` (or ``PDM2_DEBUG=1``) they are raised instead.
    """
    args = build_parser().parse_args(argv)
    prog = args.command_parser.prog
    try:
        return args.run(args)
    except UsageError as exc:
        if _debugging(args):
            raise
        args.command_parser.print_usage(sys.stderr)
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        if _debugging(args):
            raise
        print(f"\n{prog}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if _debugging(args):
            raise
        if _expected(exc):
            print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        else:
            print(f"{prog}: internal error: {type(exc).__name__}: {_one_line(exc)}\n"
                  "This is a bug in pdm2learn: please report it with the traceback "
                  f"that `pdm2 --debug {args.command} ...` prints.",
                  file=sys.stderr)  # fmt: skip
        return 1
