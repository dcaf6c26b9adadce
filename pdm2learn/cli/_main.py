"""The ``pdm2`` parser and entry point: the subcommands, and errors as one line."""

import argparse
import contextlib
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

# The subcommand modules, in the order `pdm2 --help` lists them; each adds its
# parsers with `add_parsers(commands, parents)`.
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

# The exit statuses other than 0 (success), as the epilog explains them.
FAILED, USAGE, INTERRUPTED, BROKEN_PIPE = 1, 2, 130, 141

_EPILOG = """\
exit status:
  0    success
  1    the command failed (a bad file, a device error, a failed step)
  2    usage error: a bad option or value, refused before any work
  130  interrupted (Ctrl-C); a scan keeps every shot it completed
  141  the reader of the output went away (e.g. pdm2 plugins | head)

Results go to stdout. Progress goes to stderr: a bar redrawn in place on a
terminal, one line per tenth of the work in a log or pipe; --quiet hides it.
Errors are one line on stderr naming the bad value and the fix; --debug (or
PDM2_DEBUG=1) shows the traceback instead.
"""
_COMMAND_EPILOG = ("exit status: 0 success, 1 failed, 2 usage error, 130 interrupted "
                   "(pdm2 --help says more)")  # fmt: skip


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows each option's default, where there is one worth showing.

    ``None`` and ``False`` (an option not given, a flag off) say nothing, and a
    help text that states its default itself (``%(default)s``, or in words) is
    left alone.
    """

    def _get_help_string(self, action):
        if action.default is None or action.default is False:  # 0 is a default
            return action.help
        if "default" in action.help:
            return action.help
        if isinstance(action.default, float):
            # 1e+07 rather than 10000000.0
            return f"{action.help} (default: {action.default:g})"
        return super()._get_help_string(action)


class _EpilogFormatter(HelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Keeps the line breaks of ``pdm2 --help``'s epilog."""


def build_parser():
    """The argument parser of ``pdm2`` (exposed for documentation and tests).

    Building it imports no stage: each subcommand imports what it needs when
    it runs.
    """
    parser = argparse.ArgumentParser(
        prog="pdm2",
        description="PDM² fingertip sensing: ranging, materials, scanning.",
        epilog=_EPILOG, formatter_class=_EpilogFormatter,
    )  # fmt: skip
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
    common.add_argument("-q", "--quiet", action="store_true",
                        help="no progress on stderr (results and errors still)")
    commands = parser.add_subparsers(dest="command", required=True,
                                     metavar="COMMAND")  # fmt: skip
    for module in _COMMANDS:
        module.add_parsers(commands, [common])
    for command in commands.choices.values():
        command.formatter_class = HelpFormatter
        command.epilog = _COMMAND_EPILOG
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
        0 on success, 1 on an error, 2 on a usage error, 130 when interrupted
        (Ctrl-C), 141 when the reader of stdout went away (a closed pipe).
        Errors are printed as one line ``pdm2 COMMAND: error: ...`` on stderr;
        with ``--debug`` (or ``PDM2_DEBUG=1``) they are raised instead.
    """
    args, extra = build_parser().parse_known_args(argv)
    parser = args.command_parser
    if extra:
        # Reported by the subcommand, whose usage lists the options it has.
        parser.error(f"unrecognized arguments: {' '.join(extra)} (pdm2 "
                     f"{args.command} --help lists its options)")  # fmt: skip
    try:
        return args.run(args)
    except UsageError as exc:
        if _debugging(args):
            raise
        parser.print_usage(sys.stderr)
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return USAGE
    except KeyboardInterrupt:
        if _debugging(args):
            raise
        print(f"\n{parser.prog}: interrupted", file=sys.stderr)
        return INTERRUPTED
    except BrokenPipeError:
        # The reader (`| head`) has all it wanted: stop quietly. Python would
        # report the pipe again when it flushes stdout at exit; point stdout
        # at /dev/null so that flush has nowhere to fail.
        with contextlib.suppress(OSError, ValueError):  # stdout without a file
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return BROKEN_PIPE
    except Exception as exc:
        if _debugging(args):
            raise
        if _expected(exc):
            print(f"{parser.prog}: error: {_one_line(exc)}", file=sys.stderr)
        else:
            print(f"{parser.prog}: internal error: {type(exc).__name__}: "
                  f"{_one_line(exc)}\nThis is a bug in pdm2learn: please report it "
                  f"with the traceback that `pdm2 --debug {args.command} ...` "
                  "prints.", file=sys.stderr)  # fmt: skip
        return FAILED
